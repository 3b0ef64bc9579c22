// cdprkit._core._testing: hooks into the interval core that only the tests call (single
// operations, midpoint-radius products, one contractor or Krawczyk step, the equations).
// Production code does not import this submodule (tests/test_bindings.py checks it).
#include <nanobind/stl/optional.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "bindings_common.hpp"
#include "cdprkit/contractors.hpp"
#include "cdprkit/minimax.hpp"
#include "cdprkit/pose_solver.hpp"
#include "cdprkit/solver.hpp"

namespace cdprkit::bindings {

namespace {

Problem make_problem(const FKModel& md, const Vector& lengths, double tolerance) {
    check_lengths(md, lengths);
    const double slack = SolverParams().min_tolerance;
    return Problem(md, make_targets(md, lengths.data(), tolerance, slack, 0.0),
                   make_targets(md, lengths.data(), 0.0, 0.0, 0.0));
}

Owned interval_op(const std::string& op, Matrix a, Matrix b) {
    if (a.shape(1) != 2 || b.shape(1) != 2 || a.shape(0) != b.shape(0))
        throw std::invalid_argument("operands must both be (N, 2) arrays of [lo, hi]");
    const std::size_t n = a.shape(0);
    std::vector<double> out(2 * n);
    for (std::size_t i = 0; i < n; ++i) {
        Interval x(a.data()[2 * i], a.data()[2 * i + 1]), y(b.data()[2 * i], b.data()[2 * i + 1]), z;
        if (op == "add") z = x + y;
        else if (op == "sub") z = x - y;
        else if (op == "mul") z = x * y;
        else if (op == "div") z = x / y;
        else if (op == "scale") z = y.lo * x;  // the point y.lo times x
        else if (op == "neg") z = -x;
        else if (op == "sqr") z = sqr(x);
        else if (op == "sqrt") z = cdprkit::sqrt(x);
        else if (op == "sin") z = cdprkit::sin(x);
        else if (op == "cos") z = cdprkit::cos(x);
        else if (op == "sqr_backward") z = sqr_backward(y, x);  // part of x with x^2 in y
        else if (op == "outward") z = Interval::outward(x.lo, x.hi);  // one ulp out on each side
        else if (op == "intersect") z = intersect(x, y);
        else if (op == "hull") z = hull(x, y);
        else if (op == "ball_add") z = (midrad::Ball(x) + midrad::Ball(y)).interval();  // balls around x and y
        else if (op == "ball_sub") z = (midrad::Ball(x) - midrad::Ball(y)).interval();
        else if (op == "ball_mul") z = (midrad::Ball(x) * midrad::Ball(y)).interval();
        else if (op == "ball_sqr") z = midrad::sqr(midrad::Ball(x)).interval();
        else throw std::invalid_argument("unknown interval operation '" + op + "'");
        out[2 * i] = z.lo;
        out[2 * i + 1] = z.hi;
    }
    return make_array(out, {n, 2});
}

// The kernels compiled for one target each, so that a test can run both clones on one machine.
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define CDPRKIT_HAS_AVX2_KERNELS 1
__attribute__((target("avx2"))) void point_times_avx2(int n, int k, int p, const double* Y, const double* Mm,
                                                      const double* Mr, double* Om, double* Or, double* W) {
    midrad::point_times_body(n, k, p, Y, Mm, Mr, Om, Or, W);
}
__attribute__((target("avx2"))) void times_vector_avx2(int n, int k, const double* Am, const double* Ar,
                                                       const double* vm, const double* vr, double* om, double* orad) {
    midrad::times_vector_body(n, k, Am, Ar, vm, vr, om, orad);
}
#endif

bool kernel_avx2(const std::string& kernel) {
    if (kernel == "auto" || kernel == "default") return false;
#ifdef CDPRKIT_HAS_AVX2_KERNELS
    if (kernel == "avx2") {
        if (!__builtin_cpu_supports("avx2")) throw std::invalid_argument("this CPU has no AVX2");
        return true;
    }
#endif
    throw std::invalid_argument("kernel must be 'auto', 'default' or 'avx2' (on x86-64)");
}

// Midpoint-radius products: intervals given as (..., 2) arrays of [lo, hi].
// kernel: "auto" (the clone the loader picked), "default" or "avx2" (that body, compiled for it).
Owned midrad_product(Matrix Y, Tensor3 M, const std::string& kernel) {
    const bool avx2 = kernel_avx2(kernel);
    const std::size_t n = Y.shape(0), k = Y.shape(1), p = M.shape(1);
    if (M.shape(0) != k || M.shape(2) != 2 || p > std::size_t(midrad::max_vector))
        throw std::invalid_argument("need Y (n, k) and M (k, p, 2) with p <= 64");
    std::vector<double> Mm(k * p), Mr(k * p), Om(n * p), Or(n * p), W(k * p), out(2 * n * p);
    for (std::size_t i = 0; i < k * p; ++i) midrad::split(Interval(M.data()[2 * i], M.data()[2 * i + 1]), Mm[i], Mr[i]);
    if (kernel == "default")
        midrad::point_times_body(int(n), int(k), int(p), Y.data(), Mm.data(), Mr.data(), Om.data(), Or.data(), W.data());
#ifdef CDPRKIT_HAS_AVX2_KERNELS
    else if (avx2)
        point_times_avx2(int(n), int(k), int(p), Y.data(), Mm.data(), Mr.data(), Om.data(), Or.data(), W.data());
#endif
    else
        midrad::point_times(int(n), int(k), int(p), Y.data(), Mm.data(), Mr.data(), Om.data(), Or.data(), W.data());
    for (std::size_t i = 0; i < n * p; ++i) {
        Interval v = midrad::join(Om[i], Or[i]);
        out[2 * i] = v.lo;
        out[2 * i + 1] = v.hi;
    }
    return make_array(out, {n, p, 2});
}

Owned midrad_times_vector(Tensor3 A, Matrix v, const std::string& kernel) {
    const bool avx2 = kernel_avx2(kernel);
    const std::size_t n = A.shape(0), k = A.shape(1);
    if (A.shape(2) != 2 || v.shape(0) != k || v.shape(1) != 2 || k > std::size_t(midrad::max_vector))
        throw std::invalid_argument("need A (n, k, 2) and v (k, 2) with k <= 64");
    std::vector<double> Am(n * k), Ar(n * k), vm(k), vr(k), om(n), orad(n), out(2 * n);
    for (std::size_t i = 0; i < n * k; ++i) midrad::split(Interval(A.data()[2 * i], A.data()[2 * i + 1]), Am[i], Ar[i]);
    for (std::size_t j = 0; j < k; ++j) midrad::split(Interval(v.data()[2 * j], v.data()[2 * j + 1]), vm[j], vr[j]);
    if (kernel == "default")
        midrad::times_vector_body(int(n), int(k), Am.data(), Ar.data(), vm.data(), vr.data(), om.data(), orad.data());
#ifdef CDPRKIT_HAS_AVX2_KERNELS
    else if (avx2)
        times_vector_avx2(int(n), int(k), Am.data(), Ar.data(), vm.data(), vr.data(), om.data(), orad.data());
#endif
    else
        midrad::times_vector(int(n), int(k), Am.data(), Ar.data(), vm.data(), vr.data(), om.data(), orad.data());
    for (std::size_t i = 0; i < n; ++i) {
        Interval w = midrad::join(om[i], orad[i]);
        out[2 * i] = w.lo;
        out[2 * i + 1] = w.hi;
    }
    return make_array(out, {n, 2});
}

// One-row midpoint-radius forms (interval.hpp): affine, scale and sum_squares, as [lo, hi].
Owned midrad_form(const std::string& form, Vector c, Matrix x, double offset) {
    const std::size_t k = x.shape(0);
    if (x.shape(1) != 2 || (form == "affine" && c.shape(0) != k) || k + 1 > std::size_t(midrad::max_sum_bound))
        throw std::invalid_argument("need x (k, 2) with k < 16, and c (k,) for affine");
    std::vector<double> xm(k), xr(k);
    for (std::size_t j = 0; j < k; ++j) midrad::split(Interval(x.data()[2 * j], x.data()[2 * j + 1]), xm[j], xr[j]);
    const midrad::SumBound& b = midrad::sum_bound(int(k) + 1);
    double m = 0.0, r = 0.0;
    if (form == "affine") midrad::affine(int(k), c.data(), xm.data(), xr.data(), offset, b, m, r);
    else if (form == "scale" && k == 1) midrad::scale(offset, xm[0], xr[0], m, r);  // offset times x
    else if (form == "sum_squares") midrad::sum_squares(int(k), xm.data(), xr.data(), b, m, r);
    else throw std::invalid_argument("form must be 'affine', 'scale' (one interval) or 'sum_squares'");
    const Interval v = midrad::join(m, r);
    return make_array(std::vector<double>{v.lo, v.hi}, {2});
}

}  // namespace

void bind_testing(nb::module_& m) {
    m.doc() = "Test-only hooks into the interval core; not part of any API.";
    m.def("interval_op", &interval_op, nb::arg("op"), nb::arg("a"), nb::arg("b"),
          "Elementwise interval operation on (N, 2) arrays: add, sub, mul, div, scale, neg, sqr, sqrt, "
          "sin, cos, sqr_backward, outward (of a, one ulp each way), intersect, hull; ball_add, ball_sub, ball_mul, ball_sqr (midrad::Ball "
          "around each operand, the result as an interval). Empty results are [inf, -inf].");
    m.def(
        "inverse",
        [](Matrix a) -> std::optional<std::pair<Owned, double>> {
            const std::size_t n = a.shape(0);
            if (a.shape(1) != n) throw std::invalid_argument("the matrix must be square");
            std::vector<double> inv(n * n);
            double ratio = 0.0;
            if (!linalg::inverse(int(n), a.data(), inv.data(), 1e-13, &ratio)) return std::nullopt;
            return std::make_pair(make_array(inv, {n, n}), ratio);
        },
        nb::arg("a"),
        "linalg::inverse (Gauss-Jordan with partial pivoting) of a square matrix: (inverse, min / max "
        "|pivot|), or None when a pivot is negligible or something is not finite.");
    m.def("midrad_form", &midrad_form, nb::arg("form"), nb::arg("c"), nb::arg("x"), nb::arg("offset"),
          "One-row midpoint-radius enclosure [lo, hi]: 'affine' offset + c . x, 'scale' offset * x[0], "
          "'sum_squares' sum x_j^2, over intervals x (k, 2).");
    m.def("midrad_product", &midrad_product, nb::arg("Y"), nb::arg("M"), nb::arg("kernel") = "auto",
          "Enclosure (n, p, 2) of Y M for a point matrix Y (n, k) and an interval matrix M (k, p, 2), "
          "computed in midpoint-radius form.");
    m.def("midrad_times_vector", &midrad_times_vector, nb::arg("A"), nb::arg("v"), nb::arg("kernel") = "auto",
          "Enclosure (n, 2) of A v for an interval matrix A (n, k, 2) and interval vector v (k, 2), "
          "computed in midpoint-radius form.");

m.def(
        "equations",
        [](const FKModel& md, Matrix box) {
            Box x = box_argument(box, md.n, "box");
            std::vector<Interval> out(md.M);
            for (int e = 0; e < md.M; ++e) out[e] = equation_value(md, e, x.data());
            return box_array(out);
        },
        nb::arg("model"), nb::arg("box"), "Enclosures (M, 2) of the M equation values g_e over a box (3f, 2).");
    m.def(
        "equations_at",
        [](const FKModel& md, Vector x) {
            if (x.shape(0) != static_cast<std::size_t>(md.n)) throw std::invalid_argument("point must have 3f values");
            std::vector<double> out(md.M);
            for (int e = 0; e < md.M; ++e) out[e] = equation_value(md, e, x.data());
            return make_array(out, {out.size()});
        },
        nb::arg("model"), nb::arg("x"), "Equation values g_e (M,) at a point in double precision.");
    m.def(
        "jacobian",
        [](const FKModel& md, Matrix box) {
            Box x = box_argument(box, md.n, "box");
            std::vector<Interval> J(std::size_t(md.M) * md.n);
            for (int e = 0; e < md.M; ++e) equation_gradient(md, e, x.data(), J.data() + std::size_t(e) * md.n);
            return interval_matrix_array(J, md.M, md.n);
        },
        nb::arg("model"), nb::arg("box"), "Interval Jacobian (M, 3f, 2) over a box.");
    m.def(
        "jacobian_midrad",
        [](const FKModel& md, Matrix box) {
            Box x = box_argument(box, md.n, "box");
            double xm[max_unknowns], xr[max_unknowns], gm[max_unknowns], gr[max_unknowns];
            for (int j = 0; j < md.n; ++j) midrad::split(x[j], xm[j], xr[j]);
            std::vector<Interval> J(std::size_t(md.M) * md.n);
            for (int e = 0; e < md.M; ++e) {
                equation_gradient_midrad(md, e, xm, xr, equation_sum_bound(md), gm, gr);
                for (int j = 0; j < md.n; ++j) J[std::size_t(e) * md.n + j] = midrad::join(gm[j], gr[j]);
            }
            return interval_matrix_array(J, md.M, md.n);
        },
        nb::arg("model"), nb::arg("box"),
        "Interval Jacobian (M, 3f, 2) over a box, as the Krawczyk test computes it (midpoint-radius form).");
    m.def(
        "equations_midrad",
        [](const FKModel& md, Matrix box) {
            Box x = box_argument(box, md.n, "box");
            double xm[max_unknowns], xr[max_unknowns];
            for (int j = 0; j < md.n; ++j) midrad::split(x[j], xm[j], xr[j]);
            std::vector<Interval> out(md.M);
            for (int e = 0; e < md.M; ++e) {
                double gm, gr;
                equation_value_midrad(md, e, xm, xr, equation_sum_bound(md), gm, gr);
                out[e] = midrad::join(gm, gr);
            }
            return box_array(out);
        },
        nb::arg("model"), nb::arg("box"),
        "Enclosures (M, 2) of the equation values over a box in midpoint-radius form (the existence "
        "check's point test).");
    m.def(
        "pose_equations",
        [](const FKModel& md, Matrix box, const std::string& scalar) {
            Box u = box_argument(box, 6, "pose box");
            const PoseCables pc = pose_cables(md);
            std::vector<Interval> g(md.m), J(md.m * 6);
            if (scalar == "interval") {
                pose_equations<Interval>(md, pc, u.data(), g.data(), J.data());
            } else if (scalar == "ball" || scalar == "ball_one_by_one") {
                midrad::Ball ub[6];
                std::vector<midrad::Ball> gb(md.m), Jb(md.m * 6);
                for (int a = 0; a < 6; ++a) ub[a] = midrad::Ball(u[a]);
                if (scalar == "ball") pose_equations<midrad::Ball>(md, pc, ub, gb.data(), Jb.data());
                else pose_equations<midrad::Ball, false>(md, pc, ub, gb.data(), Jb.data());
                for (int i = 0; i < md.m; ++i) g[i] = gb[i].interval();
                for (int k = 0; k < md.m * 6; ++k) J[k] = Jb[k].interval();
            } else {
                throw std::invalid_argument("scalar must be 'interval', 'ball' or 'ball_one_by_one'");
            }
            return nb::make_tuple(box_array(g), interval_matrix_array(J, md.m, 6));
        },
        nb::arg("model"), nb::arg("box"), nb::arg("scalar") = "interval",
        "Enclosures of the m cable equations g_i (m, 2) and their Jacobian (m, 6, 2) over a pose box "
        "(position, XYZ angles; 6, 2), in interval arithmetic or as balls (midrad::Ball, what the "
        "enclose path's contraction evaluates: four cables at a time; 'ball_one_by_one': the scalar loop).");
    m.def(
        "tolerance_preconditioners",
        [](const FKModel& md, Vector lengths, double tolerance, Matrix region) {
            Problem pb = make_problem(md, lengths, tolerance);
            SolverParams params;
            params.enclose = true;
            ToleranceProver prover(pb, params);
            const ToleranceProver::Outcome& o = prover.run(box_argument(region, md.n, "region"));
            const std::size_t count = prover.preconditioner_count();
            const double* u = prover.fit_coordinates();
            return nb::make_tuple(make_array(prover.preconditioners().data(), count * 6 * md.m, {count, 6, std::size_t(md.m)}),
                                  make_array(u, 6, {6}), int(o.kind));
        },
        nb::arg("model"), nb::arg("lengths"), nb::arg("tolerance"), nb::arg("region"),
        "One run of the enclose path's prover on a region (3f, 2): its preconditioners (count, 6, m), "
        "its least-squares pose (6,) and the outcome (0 witness, 1 empty, 2 unknown).");
    m.def(
        "tolerance_best_rows",
        [](const FKModel& md, Matrix lengths, double tolerance, Tensor3 regions, bool streaming) {
            const std::size_t runs = lengths.shape(0), n = md.n, size = 6 * std::size_t(md.m);
            if (lengths.shape(1) != std::size_t(md.m) || regions.shape(0) != runs || regions.shape(1) != n ||
                regions.shape(2) != 2)
                throw std::invalid_argument("need lengths (R, m) and regions (R, 3f, 2)");
            SolverParams params;
            params.enclose = true;
            auto targets = [&](std::size_t k, double eps, double slack) {
                return make_targets(md, lengths.data() + k * md.m, eps, slack, 0.0);
            };
            Problem pb(md, targets(0, tolerance, params.min_tolerance), targets(0, 0.0, 0.0));
            ToleranceProver prover(pb, params);  // reads pb's targets at each run
            prover.set_streaming(streaming);
            std::vector<double> rows(runs * size, NAN);
            for (std::size_t k = 0; k < runs; ++k) {
                pb.targets = targets(k, tolerance, params.min_tolerance);
                pb.nominal = targets(k, 0.0, 0.0);
                prover.run(array_box(regions.data() + k * 2 * n, n));
                if (prover.preconditioner_count() >= 2)
                    std::copy(prover.preconditioners().begin() + size, prover.preconditioners().begin() + 2 * size,
                              rows.begin() + k * size);
            }
            return make_array(rows, {runs, 6, std::size_t(md.m)});
        },
        nb::arg("model"), nb::arg("lengths"), nb::arg("tolerance"), nb::arg("regions"), nb::arg("streaming"),
        "The enclose path's best-rows preconditioner (6, m) of consecutive runs of one prover, one a row of "
        "lengths (R, m) and regions (R, 3f, 2), streaming (ToleranceProver::set_streaming) or not: (R, 6, m), "
        "NaN where a run had none.");
    m.def(
        "orientation",
        [](const FKModel& md, Matrix box) {
            Box x = box_argument(box, md.n, "box");
            if (md.f != 4) throw std::invalid_argument("the handedness condition needs 4 reference points");
            Interval o = cdprkit::orientation(md, x.data());
            return nb::make_tuple(o.lo, o.hi);
        },
        nb::arg("model"), nb::arg("box"), "Enclosure of h * det[P2-P1, P3-P1, P4-P1] over a box.");
    m.def(
        "targets",
        [](const FKModel& md, Vector lengths, double tolerance) {
            check_lengths(md, lengths);
            return box_array(make_targets(md, lengths.data(), tolerance, SolverParams().min_tolerance, 0.0));
        },
        nb::arg("model"), nb::arg("lengths"), nb::arg("tolerance"),
        "Target intervals (M, 2) of the equations (pair distances within the default min_tolerance).");
    m.def(
        "position_enclosure",
        [](const FKModel& md, Matrix box) {
            Box x = box_argument(box, md.n, "box");
            Interval r[3];
            cdprkit::position_enclosure(md, x, r);
            return box_array(Box(r, r + 3));
        },
        nb::arg("model"), nb::arg("box"), "Enclosure (3, 2) of the platform position over a box of reference points.");
    m.def(
        "contract",
        [](const FKModel& md, const std::string& which, Vector lengths, double tolerance, Matrix box, double ratio) {
            Problem pb = make_problem(md, lengths, tolerance);
            Box x = box_argument(box, md.n, "box");
            HC4 hc4(pb);
            OrientationFilter orient(pb);
            NewtonGaussSeidel gs(pb);
            KrawczykContractor kr(pb);
            FixPoint fix(hc4, ratio);
            if (which == "hc4") hc4.contract(x);
            else if (which == "hc4_fixpoint") fix.contract(x);
            else if (which == "orientation") orient.contract(x);
            else if (which == "newton") gs.contract(x);
            else if (which == "krawczyk") kr.contract(x);
            else throw std::invalid_argument("contractor must be hc4, hc4_fixpoint, orientation, newton or krawczyk");
            if (is_empty(x)) set_empty(x);
            return box_array(x);
        },
        nb::arg("model"), nb::arg("contractor"), nb::arg("lengths"), nb::arg("tolerance"), nb::arg("box"),
        nb::arg("ratio") = 0.25, "Apply one contractor to a box. Empty result: every row [inf, -inf].");
    m.def(
        "krawczyk",
        [](const FKModel& md, Vector lengths, double tolerance, Matrix box, std::optional<Vector> centre) {
            Problem pb = make_problem(md, lengths, tolerance);
            Box x = box_argument(box, md.n, "box");
            std::vector<double> xt(md.n), Y(md.n * md.n);
            if (centre && centre->shape(0) != static_cast<std::size_t>(md.n))
                throw std::invalid_argument("centre must have 3f values");
            for (int i = 0; i < md.n; ++i) xt[i] = centre ? centre->data()[i] : x[i].mid();
            cdprkit::Rows rows;
            if (!choose_square_rows(pb, xt.data(), rows) || !preconditioner(pb, rows, xt.data(), Y.data()))
                throw std::runtime_error("singular subsystem at the centre");
            Box K = cdprkit::krawczyk(pb, rows, pb.targets, x, xt.data(), Y.data());
            return nb::make_tuple(box_array(K), interior_of(K, x), std::vector<int>(rows.begin(), rows.end()),
                                  Y);
        },
        nb::arg("model"), nb::arg("lengths"), nb::arg("tolerance"), nb::arg("box"), nb::arg("centre") = nb::none(),
        "Krawczyk operator K(X) around `centre` (default: the box midpoint) on the square subsystem chosen "
        "there: (K, strictly inside, rows, Y), Y the preconditioner (row-major). Strictly inside proves exactly "
        "one zero of the subsystem in the box.");
    m.def(
        "injective",
        [](const FKModel& md, Matrix box, Vector point) {
            Box x = box_argument(box, md.n, "box");
            if (point.shape(0) != static_cast<std::size_t>(md.n)) throw std::invalid_argument("point must have 3f values");
            Problem pb(md, std::vector<Interval>(md.M), std::vector<Interval>(md.M));
            return injective_on(pb, x, point.data());
        },
        nb::arg("model"), nb::arg("box"), nb::arg("point"),
        "Whether all the equations together are proven injective on a box (3f, 2) (full column rank of the "
        "interval Jacobian, preconditioned at `point`): then no two points of the box have the same cable "
        "lengths and platform distances.");
    m.def(
        "comparison_positive",
        [](Matrix Am, Matrix Ar, Vector u) {
            const std::size_t n = Am.shape(0);
            if (Am.shape(1) != n || Ar.shape(0) != n || Ar.shape(1) != n || u.shape(0) != n)
                throw std::invalid_argument("need Am, Ar (n, n) and u (n,)");
            return midrad::comparison_positive(int(n), Am.data(), Ar.data(), u.data());
        },
        nb::arg("Am"), nb::arg("Ar"), nb::arg("u"),
        "Whether <A> u > 0 holds for every A in Am +- Ar (comparison matrix, outward rounding).");
    m.def(
        "h_matrix",
        [](Tensor3 A) {
            const std::size_t n = A.shape(0);
            if (A.shape(1) != n || A.shape(2) != 2 || n < 1 || n > std::size_t(max_unknowns))
                throw std::invalid_argument("need an interval matrix (n, n, 2) with 1 <= n <= 12");
            std::vector<double> Am(n * n), Ar(n * n);
            for (std::size_t i = 0; i < n * n; ++i)
                midrad::split(Interval(A.data()[2 * i], A.data()[2 * i + 1]), Am[i], Ar[i]);
            return h_matrix(int(n), Am.data(), Ar.data());
        },
        nb::arg("A"),
        "The regularity test of wide domains: whether every matrix in the interval matrix A (n, n, 2) "
        "is proven an H-matrix (hence nonsingular).");
    m.def(
        "subsystem_injective",
        [](const FKModel& md, Vector lengths, double tolerance, Matrix box, Vector point) {
            Problem pb = make_problem(md, lengths, tolerance);
            Box x = box_argument(box, md.n, "box");
            if (point.shape(0) != static_cast<std::size_t>(md.n)) throw std::invalid_argument("point must have 3f values");
            cdprkit::Rows rows;
            if (!choose_square_rows(pb, point.data(), rows)) throw std::runtime_error("no square subsystem at the point");
            return nb::make_tuple(subsystem_injective(pb, rows, x, point.data()), std::vector<int>(rows.begin(), rows.end()));
        },
        nb::arg("model"), nb::arg("lengths"), nb::arg("tolerance"), nb::arg("box"), nb::arg("point"),
        "Whether the square subsystem chosen at `point` is proven injective on the box (3f, 2) (Prover::widen's "
        "test, preconditioned at `point`): (injective, rows).");
    m.def(
        "chebyshev_step",
        [](Vector r, Matrix A) {
            const int m = static_cast<int>(A.shape(0)), n = static_cast<int>(A.shape(1));
            if (r.shape(0) != A.shape(0) || n < 1 || n > linalg::stack_dim)
                throw std::invalid_argument("need r (m,) and A (m, n) with 1 <= n <= 12");
            std::vector<double> d(n, 0.0);
            double t = 0.0;
            const bool ok = chebyshev_step(m, n, r.data(), A.data(), d.data(), t);
            return nb::make_tuple(ok, make_array(d, {static_cast<std::size_t>(n)}), t);
        },
        nb::arg("r"), nb::arg("A"),
        "The minimax step: (ok, d, t) with d minimising t = max_i |r_i + A_i d| (the LP behind the "
        "enclose path's witness).");
    m.def(
        "summarize_proofs",
        [](const FKModel& md, Matrix region, const std::vector<std::string>& kinds, const std::vector<Matrix>& domains,
           const std::vector<Matrix>& boxes) {
            if (domains.size() != kinds.size() || boxes.size() != kinds.size())
                throw std::invalid_argument("one domain and one box per proof");
            SolutionSet set(box_argument(region, md.n, "region"));
            for (std::size_t i = 0; i < kinds.size(); ++i) {
                Proof p;
                if (kinds[i] == "solution") p.kind = Proof::solution;
                else if (kinds[i] == "empty") p.kind = Proof::empty;
                else throw std::invalid_argument("proof kind must be 'solution' or 'empty'");
                p.domain = box_argument(domains[i], md.n, "domain");
                p.box = p.nominal = box_argument(boxes[i], md.n, "box");
                set.accept(p);
            }
            SolveResult r = summarize(md, set, {}, "");
            return nb::make_tuple(std::string(status_name(r.status)), r.reason, r.solutions.size());
        },
        nb::arg("model"), nb::arg("region"), nb::arg("kinds"), nb::arg("domains"), nb::arg("boxes"),
        "The status summarize() gives a solution set that accepted these proofs (kind 'solution' or 'empty', "
        "domain, box = nominal enclosure) over a fully searched region: (status, reason, number of solutions).");
}

}  // namespace cdprkit::bindings
