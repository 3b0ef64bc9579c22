// Python bindings of the compiled core. Private module: the public API is re-exported by cdprkit.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "cdprkit/contractors.hpp"
#include "cdprkit/fk_model.hpp"
#include "cdprkit/interval.hpp"
#include "cdprkit/kinematics.hpp"
#include "cdprkit/network.hpp"
#include "cdprkit/solver.hpp"

namespace nb = nanobind;

using Matrix = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using Tensor3 = nb::ndarray<const double, nb::ndim<3>, nb::c_contig, nb::device::cpu>;
using Output = nb::ndarray<nb::numpy, double, nb::ndim<2>>;

static Output inverse_kinematics(Matrix anchors, Matrix platform, Matrix positions, Tensor3 rotations) {
    const std::size_t m = anchors.shape(0), n = positions.shape(0);
    if (anchors.shape(1) != 3 || platform.shape(0) != m || platform.shape(1) != 3)
        throw std::invalid_argument("anchors and platform points must both be (m, 3)");
    if (positions.shape(1) != 3 || rotations.shape(0) != n || rotations.shape(1) != 3 ||
        rotations.shape(2) != 3)
        throw std::invalid_argument("positions must be (n, 3) and rotations (n, 3, 3)");
    double* out = new double[n * m];
    nb::capsule owner(out, [](void* p) noexcept { delete[] static_cast<double*>(p); });
    {
        nb::gil_scoped_release release;
        cdprkit::inverse_kinematics(anchors.data(), platform.data(), m, positions.data(),
                                    rotations.data(), n, out);
    }
    return Output(out, {n, m}, owner);
}

// ---- interval core ----------------------------------------------------------------------------

namespace {

using cdprkit::Box;
using cdprkit::FKModel;
using cdprkit::Interval;
using Vector = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using AnyArray = nb::ndarray<const double, nb::c_contig, nb::device::cpu>;
using Owned = nb::ndarray<nb::numpy, double>;

Owned make_array(const std::vector<double>& values, std::initializer_list<std::size_t> shape) {
    double* out = new double[values.size() ? values.size() : 1];
    std::copy(values.begin(), values.end(), out);
    nb::capsule owner(out, [](void* p) noexcept { delete[] static_cast<double*>(p); });
    return Owned(out, shape.size(), shape.begin(), owner);
}

Owned box_array(const Box& b) {
    std::vector<double> v;
    for (const Interval& i : b) {
        v.push_back(i.lo);
        v.push_back(i.hi);
    }
    return make_array(v, {b.size(), 2});
}

Box array_box(const double* data, std::size_t n) {
    Box b(n);
    for (std::size_t i = 0; i < n; ++i) b[i] = Interval(data[2 * i], data[2 * i + 1]);
    return b;
}

Box box_argument(const Matrix& a, int n, const char* what) {
    if (a.shape(0) != static_cast<std::size_t>(n) || a.shape(1) != 2)
        throw std::invalid_argument(std::string(what) + " must have shape (" + std::to_string(n) + ", 2)");
    return array_box(a.data(), a.shape(0));
}

void check_lengths(const FKModel& md, const Vector& lengths) {
    if (lengths.shape(0) != static_cast<std::size_t>(md.m))
        throw std::invalid_argument("expected " + std::to_string(md.m) + " cable lengths, got " +
                                    std::to_string(lengths.shape(0)));
}

cdprkit::SolverParams params_from(const nb::dict& options) {
    cdprkit::SolverParams p;
    for (auto [key, value] : options) {
        std::string k = nb::cast<std::string>(key);
        if (k == "accuracy") p.accuracy = nb::cast<double>(value);
        else if (k == "tolerance") p.tolerance = nb::cast<double>(value);
        else if (k == "min_tolerance") p.min_tolerance = nb::cast<double>(value);
        else if (k == "hc4_ratio") p.hc4_ratio = nb::cast<double>(value);
        else if (k == "hc4_max_iter") p.hc4_max_iter = nb::cast<int>(value);
        else if (k == "newton") p.newton = nb::cast<bool>(value);
        else if (k == "newton_size") p.newton_size = nb::cast<double>(value);
        else if (k == "prove") p.prove = nb::cast<bool>(value);
        else if (k == "prove_size") p.prove_size = nb::cast<double>(value);
        else if (k == "newton_iterations") p.newton_iterations = nb::cast<int>(value);
        else if (k == "bisector") p.bisector = nb::cast<std::string>(value);
        else if (k == "buffer") p.buffer = nb::cast<std::string>(value);
        else if (k == "max_boxes") p.max_boxes = nb::cast<long>(value);
        else if (k == "max_time_s") p.max_time_s = nb::cast<double>(value);
        else if (k == "region_split") p.region_split = nb::cast<int>(value);
        else if (k == "fast_proof") p.fast_proof = nb::cast<bool>(value);
        else throw std::invalid_argument("unknown solver option '" + k + "'");
    }
    if (p.bisector != "widest" && p.bisector != "smear")
        throw std::invalid_argument("bisector must be 'widest' or 'smear'");
    if (p.buffer != "lifo" && p.buffer != "fifo") throw std::invalid_argument("buffer must be 'lifo' or 'fifo'");
    return p;
}

nb::dict result_dict(const cdprkit::SolveResult& r) {
    nb::dict d;
    d["status"] = std::string(cdprkit::status_name(r.status));
    d["reason"] = r.reason;
    d["boxes"] = r.boxes;
    d["proofs"] = r.proofs;
    d["time_s"] = r.time_s;
    nb::list sols;
    for (const auto& s : r.solutions) {
        nb::dict e;
        e["box"] = box_array(s.box);
        e["domain"] = box_array(s.domain);
        e["proven"] = s.proven;
        e["position"] = box_array(Box(s.position, s.position + 3));
        sols.append(e);
    }
    d["solutions"] = sols;
    return d;
}

cdprkit::Problem make_problem(const FKModel& md, const Vector& lengths, double tolerance) {
    check_lengths(md, lengths);
    const double slack = cdprkit::SolverParams().min_tolerance;
    return cdprkit::Problem(md, cdprkit::make_targets(md, lengths.data(), tolerance, slack, 0.0),
                            cdprkit::make_targets(md, lengths.data(), 0.0, 0.0, 0.0));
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
        else if (op == "sqr") z = cdprkit::sqr(x);
        else if (op == "sqrt") z = cdprkit::sqrt(x);
        else if (op == "sin") z = cdprkit::sin(x);
        else if (op == "cos") z = cdprkit::cos(x);
        else if (op == "sqr_backward") z = cdprkit::sqr_backward(y, x);  // part of x with x^2 in y
        else if (op == "intersect") z = cdprkit::intersect(x, y);
        else if (op == "hull") z = cdprkit::hull(x, y);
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
    cdprkit::midrad::point_times_body(n, k, p, Y, Mm, Mr, Om, Or, W);
}
__attribute__((target("avx2"))) void times_vector_avx2(int n, int k, const double* Am, const double* Ar,
                                                       const double* vm, const double* vr, double* om, double* orad) {
    cdprkit::midrad::times_vector_body(n, k, Am, Ar, vm, vr, om, orad);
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

// Midpoint-radius products (for tests): intervals given as (..., 2) arrays of [lo, hi].
// kernel: "auto" (the clone the loader picked), "default" or "avx2" (that body, compiled for it).
Owned midrad_product(Matrix Y, Tensor3 M, const std::string& kernel) {
    const bool avx2 = kernel_avx2(kernel);
    const std::size_t n = Y.shape(0), k = Y.shape(1), p = M.shape(1);
    if (M.shape(0) != k || M.shape(2) != 2 || p > std::size_t(cdprkit::midrad::max_vector))
        throw std::invalid_argument("need Y (n, k) and M (k, p, 2) with p <= 64");
    std::vector<double> Mm(k * p), Mr(k * p), Om(n * p), Or(n * p), W(k * p), out(2 * n * p);
    for (std::size_t i = 0; i < k * p; ++i)
        cdprkit::midrad::split(Interval(M.data()[2 * i], M.data()[2 * i + 1]), Mm[i], Mr[i]);
    if (kernel == "default")
        cdprkit::midrad::point_times_body(int(n), int(k), int(p), Y.data(), Mm.data(), Mr.data(), Om.data(), Or.data(), W.data());
#ifdef CDPRKIT_HAS_AVX2_KERNELS
    else if (avx2)
        point_times_avx2(int(n), int(k), int(p), Y.data(), Mm.data(), Mr.data(), Om.data(), Or.data(), W.data());
#endif
    else
        cdprkit::midrad::point_times(int(n), int(k), int(p), Y.data(), Mm.data(), Mr.data(), Om.data(), Or.data(), W.data());
    for (std::size_t i = 0; i < n * p; ++i) {
        Interval v = cdprkit::midrad::join(Om[i], Or[i]);
        out[2 * i] = v.lo;
        out[2 * i + 1] = v.hi;
    }
    return make_array(out, {n, p, 2});
}

Owned midrad_times_vector(Tensor3 A, Matrix v, const std::string& kernel) {
    const bool avx2 = kernel_avx2(kernel);
    const std::size_t n = A.shape(0), k = A.shape(1);
    if (A.shape(2) != 2 || v.shape(0) != k || v.shape(1) != 2 || k > std::size_t(cdprkit::midrad::max_vector))
        throw std::invalid_argument("need A (n, k, 2) and v (k, 2) with k <= 64");
    std::vector<double> Am(n * k), Ar(n * k), vm(k), vr(k), om(n), orad(n), out(2 * n);
    for (std::size_t i = 0; i < n * k; ++i)
        cdprkit::midrad::split(Interval(A.data()[2 * i], A.data()[2 * i + 1]), Am[i], Ar[i]);
    for (std::size_t j = 0; j < k; ++j) cdprkit::midrad::split(Interval(v.data()[2 * j], v.data()[2 * j + 1]), vm[j], vr[j]);
    if (kernel == "default")
        cdprkit::midrad::times_vector_body(int(n), int(k), Am.data(), Ar.data(), vm.data(), vr.data(), om.data(), orad.data());
#ifdef CDPRKIT_HAS_AVX2_KERNELS
    else if (avx2)
        times_vector_avx2(int(n), int(k), Am.data(), Ar.data(), vm.data(), vr.data(), om.data(), orad.data());
#endif
    else
        cdprkit::midrad::times_vector(int(n), int(k), Am.data(), Ar.data(), vm.data(), vr.data(), om.data(), orad.data());
    for (std::size_t i = 0; i < n; ++i) {
        Interval w = cdprkit::midrad::join(om[i], orad[i]);
        out[2 * i] = w.lo;
        out[2 * i + 1] = w.hi;
    }
    return make_array(out, {n, 2});
}

using Flat = nb::ndarray<const double, nb::c_contig, nb::device::cpu>;
using Indices = nb::ndarray<const std::int64_t, nb::ndim<1>, nb::c_contig, nb::device::cpu>;

std::vector<double> flat(const Flat& a) { return std::vector<double>(a.data(), a.data() + a.size()); }

cdprkit::Network make_network(int inputs, int outputs, int groups, bool squared, const std::string& activation,
                              std::vector<int> widths, std::vector<Flat> weights, std::vector<Flat> biases, Flat low,
                              Flat high, Flat mean, Flat std_, std::vector<Indices> parent, std::vector<Indices> last,
                              Flat skip, Flat residual_scale) {
    cdprkit::Network net;
    net.inputs = inputs;
    net.outputs = outputs;
    net.groups = groups;
    net.squared = squared;
    net.activation = cdprkit::Network::activation_named(activation);
    net.widths = std::move(widths);
    for (const Flat& w : weights) net.weights.push_back(flat(w));
    for (const Flat& b : biases) net.biases.push_back(flat(b));
    net.low = flat(low);
    net.high = flat(high);
    net.mean = flat(mean);
    net.std = flat(std_);
    if (parent.size() != last.size()) throw std::invalid_argument("monomial tables do not match");
    int columns = inputs + 1;  // level 1: [1, x]
    for (std::size_t L = 0; L < parent.size(); ++L) {
        if (parent[L].size() != last[L].size()) throw std::invalid_argument("monomial tables do not match");
        std::vector<int> p(parent[L].size()), q(last[L].size());
        for (std::size_t c = 0; c < p.size(); ++c) {
            p[c] = static_cast<int>(parent[L].data()[c]);
            q[c] = static_cast<int>(last[L].data()[c]);
            if (p[c] < 0 || p[c] >= columns || q[c] < 0 || q[c] > inputs)
                throw std::invalid_argument("monomial table index out of range");
        }
        columns = static_cast<int>(p.size());
        net.parent.push_back(std::move(p));
        net.last.push_back(std::move(q));
    }
    net.skip = flat(skip);
    net.residual_scale = flat(residual_scale);
    net.check();
    return net;
}

}  // namespace

NB_MODULE(_core, mod) {
    mod.doc() = "cdprkit compiled core";
    mod.def("inverse_kinematics", &inverse_kinematics, nb::arg("anchors"), nb::arg("platform"),
            nb::arg("positions"), nb::arg("rotations"),
            "Cable lengths (n, m) for n poses: ||a_i - r - R b_i||.");

    // ---- interval core ----
    mod.def("interval_op", &interval_op, nb::arg("op"), nb::arg("a"), nb::arg("b"),
            "Elementwise interval operation on (N, 2) arrays (for tests): add, sub, mul, div, scale, neg, "
            "sqr, sqrt, sin, cos, sqr_backward, intersect, hull. Empty results are [inf, -inf].");

    mod.def("midrad_product", &midrad_product, nb::arg("Y"), nb::arg("M"), nb::arg("kernel") = "auto",
            "Enclosure (n, p, 2) of Y M for a point matrix Y (n, k) and an interval matrix M (k, p, 2), "
            "computed in midpoint-radius form (for tests).");
    mod.def("midrad_times_vector", &midrad_times_vector, nb::arg("A"), nb::arg("v"), nb::arg("kernel") = "auto",
            "Enclosure (n, 2) of A v for an interval matrix A (n, k, 2) and interval vector v (k, 2), "
            "computed in midpoint-radius form (for tests).");

    nb::class_<cdprkit::Network>(mod, "Network", "Compiled forward pass of a guess network (see cdprkit.nn).")
        .def("__init__",
             [](cdprkit::Network* self, int inputs, int outputs, int groups, bool squared, const std::string& activation,
                std::vector<int> widths, std::vector<Flat> weights, std::vector<Flat> biases, Flat low, Flat high,
                Flat mean, Flat std_, std::vector<Indices> parent, std::vector<Indices> last, Flat skip,
                Flat residual_scale) {
                 new (self) cdprkit::Network(make_network(inputs, outputs, groups, squared, activation, std::move(widths),
                                                          std::move(weights), std::move(biases), low, high, mean, std_,
                                                          std::move(parent), std::move(last), skip, residual_scale));
             },
             nb::arg("inputs"), nb::arg("outputs"), nb::arg("groups"), nb::arg("squared"), nb::arg("activation"),
             nb::arg("widths"), nb::arg("weights"), nb::arg("biases"), nb::arg("low"), nb::arg("high"), nb::arg("mean"),
             nb::arg("std"), nb::arg("parent"), nb::arg("last"), nb::arg("skip"), nb::arg("residual_scale"))
        .def("predict",
             [](const cdprkit::Network& net, Matrix lengths, int threads) {
                 if (lengths.shape(1) != static_cast<std::size_t>(net.inputs))
                     throw std::invalid_argument("lengths must be (N, " + std::to_string(net.inputs) + ")");
                 const std::size_t count = lengths.shape(0);
                 double* out = new double[count * net.outputs + 1];
                 nb::capsule owner(out, [](void* p) noexcept { delete[] static_cast<double*>(p); });
                 {
                     nb::gil_scoped_release release;
                     net.evaluate_batch(lengths.data(), count, out, threads);
                 }
                 return Output(out, {count, static_cast<std::size_t>(net.outputs)}, owner);
             },
             nb::arg("lengths"), nb::arg("threads") = 1,
             "Outputs (N, 3f) for lengths (N, m), with the GIL released and `threads` threads.");

    nb::class_<FKModel>(mod, "IntervalModel", "Immutable distance-equation model of one robot.")
        .def("__init__",
             [](FKModel* self, Matrix anchors, Matrix platform, Matrix conversion, Matrix reference, int handedness) {
                 const std::size_t m = anchors.shape(0), f = reference.shape(0);
                 if (anchors.shape(1) != 3 || platform.shape(0) != m || platform.shape(1) != 3)
                     throw std::invalid_argument("anchors and platform points must both be (m, 3)");
                 if (reference.shape(1) != 3 || conversion.shape(0) != m || conversion.shape(1) != f)
                     throw std::invalid_argument("reference points must be (f, 3) and the conversion matrix (m, f)");
                 new (self) FKModel(FKModel::build(static_cast<int>(m), static_cast<int>(f), anchors.data(),
                                                   platform.data(), conversion.data(), reference.data(), handedness));
             },
             nb::arg("anchors"), nb::arg("platform"), nb::arg("conversion"), nb::arg("reference"),
             nb::arg("handedness"))
        .def_ro("num_cables", &FKModel::m)
        .def_ro("num_reference_points", &FKModel::f)
        .def_ro("num_unknowns", &FKModel::n)
        .def_ro("num_equations", &FKModel::M)
        .def_ro("handedness", &FKModel::handedness)
        .def_prop_ro("model_error", [](const FKModel& md) { return make_array(md.model_error, {md.model_error.size()}); },
                     nb::rv_policy::move)
        .def("equations",
             [](const FKModel& md, Matrix box) {
                 Box x = box_argument(box, md.n, "box");
                 Box out(md.M);
                 for (int e = 0; e < md.M; ++e) out[e] = cdprkit::equation_value(md, e, x.data());
                 return box_array(out);
             },
             nb::arg("box"), "Enclosures (M, 2) of the M equation values g_e over a box (3f, 2).")
        .def("equations_at",
             [](const FKModel& md, Vector x) {
                 if (x.shape(0) != static_cast<std::size_t>(md.n)) throw std::invalid_argument("point must have 3f values");
                 std::vector<double> out(md.M);
                 for (int e = 0; e < md.M; ++e) out[e] = cdprkit::equation_value(md, e, x.data());
                 return make_array(out, {out.size()});
             },
             nb::arg("x"), "Equation values g_e (M,) at a point in double precision.")
        .def("jacobian",
             [](const FKModel& md, Matrix box) {
                 Box x = box_argument(box, md.n, "box");
                 std::vector<Interval> g(md.n);
                 std::vector<double> out;
                 for (int e = 0; e < md.M; ++e) {
                     cdprkit::equation_gradient(md, e, x.data(), g.data());
                     for (const Interval& v : g) {
                         out.push_back(v.lo);
                         out.push_back(v.hi);
                     }
                 }
                 return make_array(out, {static_cast<std::size_t>(md.M), static_cast<std::size_t>(md.n), 2});
             },
             nb::arg("box"), "Interval Jacobian (M, 3f, 2) over a box.")
        .def("orientation",
             [](const FKModel& md, Matrix box) {
                 Box x = box_argument(box, md.n, "box");
                 if (md.f != 4) throw std::invalid_argument("the handedness condition needs 4 reference points");
                 Interval o = cdprkit::orientation(md, x.data());
                 return nb::make_tuple(o.lo, o.hi);
             },
             nb::arg("box"), "Enclosure of h * det[P2-P1, P3-P1, P4-P1] over a box.")
        .def("targets",
             [](const FKModel& md, Vector lengths, double tolerance) {
                 check_lengths(md, lengths);
                 return box_array(cdprkit::make_targets(md, lengths.data(), tolerance,
                                                        cdprkit::SolverParams().min_tolerance, 0.0));
             },
             nb::arg("lengths"), nb::arg("tolerance"),
             "Target intervals (M, 2) of the equations (pair distances within the default min_tolerance).")
        .def("pose_region_box",
             [](const FKModel& md, Vector pos_lo, Vector pos_hi, Vector ang_lo, Vector ang_hi, int split) {
                 for (const Vector* v : {&pos_lo, &pos_hi, &ang_lo, &ang_hi})
                     if (v->shape(0) != 3) throw std::invalid_argument("position and angle bounds must have 3 values");
                 return box_array(cdprkit::pose_region_box(md, pos_lo.data(), pos_hi.data(), ang_lo.data(),
                                                           ang_hi.data(), split));
             },
             nb::arg("position_min"), nb::arg("position_max"), nb::arg("angles_min"), nb::arg("angles_max"),
             nb::arg("split") = 4, "Box (3f, 2) of reference points enclosing a pose region (angles in radians).")
        .def("position_enclosure",
             [](const FKModel& md, Matrix box) {
                 Box x = box_argument(box, md.n, "box");
                 Interval r[3];
                 cdprkit::position_enclosure(md, x, r);
                 return box_array(Box(r, r + 3));
             },
             nb::arg("box"), "Enclosure (3, 2) of the platform position over a box of reference points.")
        .def("contract",
             [](const FKModel& md, const std::string& which, Vector lengths, double tolerance, Matrix box,
                double ratio) {
                 cdprkit::Problem pb = make_problem(md, lengths, tolerance);
                 Box x = box_argument(box, md.n, "box");
                 cdprkit::HC4 hc4(pb);
                 cdprkit::OrientationFilter orient(pb);
                 cdprkit::NewtonGaussSeidel gs(pb);
                 cdprkit::KrawczykContractor kr(pb);
                 cdprkit::FixPoint fix(hc4, ratio);
                 if (which == "hc4") hc4.contract(x);
                 else if (which == "hc4_fixpoint") fix.contract(x);
                 else if (which == "orientation") orient.contract(x);
                 else if (which == "newton") gs.contract(x);
                 else if (which == "krawczyk") kr.contract(x);
                 else throw std::invalid_argument("contractor must be hc4, hc4_fixpoint, orientation, newton or krawczyk");
                 if (cdprkit::is_empty(x)) cdprkit::set_empty(x);
                 return box_array(x);
             },
             nb::arg("contractor"), nb::arg("lengths"), nb::arg("tolerance"), nb::arg("box"), nb::arg("ratio") = 0.25,
             "Apply one contractor to a box (for tests). Empty result: every row [inf, -inf].")
        .def("krawczyk",
             [](const FKModel& md, Vector lengths, double tolerance, Matrix box) {
                 cdprkit::Problem pb = make_problem(md, lengths, tolerance);
                 Box x = box_argument(box, md.n, "box");
                 std::vector<double> xt(md.n), Y(md.n * md.n);
                 for (int i = 0; i < md.n; ++i) xt[i] = x[i].mid();
                 std::vector<int> rows;
                 if (!cdprkit::choose_square_rows(pb, xt.data(), rows) ||
                     !cdprkit::preconditioner(pb, rows, xt.data(), Y.data()))
                     throw std::runtime_error("singular subsystem at the box midpoint");
                 Box K = cdprkit::krawczyk(pb, rows, pb.targets, x, xt.data(), Y.data());
                 return nb::make_tuple(box_array(K), cdprkit::interior_of(K, x), rows);
             },
             nb::arg("lengths"), nb::arg("tolerance"), nb::arg("box"),
             "Krawczyk operator K(X) on the square subsystem chosen at the box midpoint: (K, strictly "
             "inside, rows). Strictly inside proves exactly one zero of the subsystem in the box.")
        .def("injective",
             [](const FKModel& md, Matrix box, Vector point) {
                 Box x = box_argument(box, md.n, "box");
                 if (point.shape(0) != static_cast<std::size_t>(md.n)) throw std::invalid_argument("point must have 3f values");
                 cdprkit::Problem pb(md, std::vector<Interval>(md.M), std::vector<Interval>(md.M));
                 return cdprkit::injective_on(pb, x, point.data());
             },
             nb::arg("box"), nb::arg("point"),
             "Whether all the equations together are proven injective on a box (3f, 2) (full column rank "
             "of the interval Jacobian, preconditioned at `point`): then no two points of the box have the "
             "same cable lengths and platform distances.")
        .def("solve",
             [](const FKModel& md, Vector lengths, Matrix region, nb::dict options) {
                 check_lengths(md, lengths);
                 Box x = box_argument(region, md.n, "region");
                 cdprkit::SolverParams p = params_from(options);
                 cdprkit::SolveResult r;
                 {
                     nb::gil_scoped_release release;
                     r = cdprkit::solve_interval(md, lengths.data(), x, p);
                 }
                 return result_dict(r);
             },
             nb::arg("lengths"), nb::arg("region"), nb::arg("options") = nb::dict(),
             "Branch-and-bound solve over a reference-point box (3f, 2); returns a dict.")
        .def("solve_batch",
             [](const FKModel& md, Matrix lengths, AnyArray regions, nb::dict options, int threads) {
                 if (lengths.shape(1) != static_cast<std::size_t>(md.m))
                     throw std::invalid_argument("lengths must be (N, m)");
                 const std::size_t count = lengths.shape(0);
                 std::vector<Box> boxes;
                 if (regions.ndim() == 2 && regions.shape(0) == static_cast<std::size_t>(md.n) && regions.shape(1) == 2) {
                     boxes.push_back(array_box(regions.data(), md.n));
                 } else if (regions.ndim() == 3 && regions.shape(0) == count &&
                            regions.shape(1) == static_cast<std::size_t>(md.n) && regions.shape(2) == 2) {
                     for (std::size_t i = 0; i < count; ++i) boxes.push_back(array_box(regions.data() + i * 2 * md.n, md.n));
                 } else {
                     throw std::invalid_argument("regions must be (3f, 2) or (N, 3f, 2)");
                 }
                 cdprkit::SolverParams p = params_from(options);
                 std::vector<cdprkit::SolveResult> rs;
                 {
                     nb::gil_scoped_release release;
                     rs = cdprkit::solve_interval_batch(md, lengths.data(), count, boxes, p, threads);
                 }
                 nb::list out;
                 for (const auto& r : rs) out.append(result_dict(r));
                 return out;
             },
             nb::arg("lengths"), nb::arg("regions"), nb::arg("options") = nb::dict(), nb::arg("threads") = 1,
             "Solve many length vectors (N, m) over one region (3f, 2) or one per sample (N, 3f, 2), "
             "with the GIL released and `threads` worker threads; results in input order.")
        .def("solve_batch_arrays",
             [](const FKModel& md, Matrix lengths, Tensor3 regions, nb::dict options, int threads) {
                 const std::size_t count = lengths.shape(0), n = md.n;
                 if (lengths.shape(1) != static_cast<std::size_t>(md.m)) throw std::invalid_argument("lengths must be (N, m)");
                 if (regions.shape(0) != count || regions.shape(1) != n || regions.shape(2) != 2)
                     throw std::invalid_argument("regions must be (N, 3f, 2)");
                 std::vector<Box> boxes(count);
                 for (std::size_t i = 0; i < count; ++i) boxes[i] = array_box(regions.data() + i * 2 * n, n);
                 cdprkit::SolverParams p = params_from(options);
                 std::vector<cdprkit::SolveResult> rs;
                 {
                     nb::gil_scoped_release release;
                     rs = cdprkit::solve_interval_batch(md, lengths.data(), count, boxes, p, threads);
                 }
                 std::vector<double> status(count), nboxes(count), time_s(count), nsol(count), box(count * n * 2, NAN),
                     position(count * 6, NAN);
                 nb::list reasons;
                 for (std::size_t i = 0; i < count; ++i) {
                     const cdprkit::SolveResult& r = rs[i];
                     status[i] = static_cast<double>(r.status);
                     nboxes[i] = static_cast<double>(r.boxes);
                     time_s[i] = r.time_s;
                     nsol[i] = static_cast<double>(r.solutions.size());
                     reasons.append(r.reason);
                     if (r.solutions.empty()) continue;
                     const cdprkit::SolutionBox& s = r.solutions[0];
                     for (std::size_t j = 0; j < n; ++j) {
                         box[(i * n + j) * 2] = s.box[j].lo;
                         box[(i * n + j) * 2 + 1] = s.box[j].hi;
                     }
                     for (int d = 0; d < 3; ++d) {
                         position[i * 6 + 2 * d] = s.position[d].lo;
                         position[i * 6 + 2 * d + 1] = s.position[d].hi;
                     }
                 }
                 nb::dict d;
                 d["status"] = make_array(status, {count});
                 d["boxes"] = make_array(nboxes, {count});
                 d["time_s"] = make_array(time_s, {count});
                 d["solutions"] = make_array(nsol, {count});
                 d["box"] = make_array(box, {count, n, 2});
                 d["position"] = make_array(position, {count, 3, 2});
                 d["reason"] = reasons;
                 return d;
             },
             nb::arg("lengths"), nb::arg("regions"), nb::arg("options") = nb::dict(), nb::arg("threads") = 1,
             "solve_batch with array results: status codes (index into STATUS_NAMES), boxes, time_s, the "
             "number of solution boxes, the first solution box (N, 3f, 2) and its position enclosure "
             "(N, 3, 2) (NaN without one), and the reasons (list of str).");
    mod.attr("STATUS_NAMES") = nb::make_tuple("unique", "multiple", "none", "undecided", "invalid_input");
}
