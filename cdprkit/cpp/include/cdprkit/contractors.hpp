// Contractors (IBEX style): each has one job, contract(box), and may only remove points that are
// not solutions. An empty box (every component empty) is a normal result: no solution in it.
//
//   HC4Revise / HC4      hull (2B) consistency, forward-backward on the tree of each equation
//   OrientationFilter    the handedness condition (f = 4): rejects mirror-image tetrahedra
//   NewtonGaussSeidel    preconditioned interval Gauss-Seidel on a square subsystem
//   KrawczykContractor   X := X n K(X) on a square subsystem
//   Compose, FixPoint    combinators
//
// Free functions (krawczyk, choose_square_rows, ...) do the work and are testable alone.
#pragma once

#include <memory>
#include <vector>

#include "cdprkit/fk_model.hpp"
#include "cdprkit/interval.hpp"
#include "cdprkit/linalg.hpp"

namespace cdprkit {

// The rows of a square subsystem (n <= 12 equation indices), stored inline.
using Rows = SmallVector<int, max_unknowns>;

// A model plus the targets of one solve: g_e(x) must lie in targets[e] for every equation e.
struct Problem {
    const FKModel* model = nullptr;
    std::vector<Interval> targets;  // what the solve certifies (lengths within the tolerance)
    std::vector<Interval> nominal;  // narrow targets around the measured lengths (existence test)
    Rows forced_rows;               // rows every square subsystem must contain (the pair equations)
    // fill_problem's copy of the pair targets for one pair slack (they do not depend on the lengths).
    std::vector<Interval> pair_cache;
    double pair_cache_slack = -1.0;

    Problem() = default;
    Problem(const FKModel& md, std::vector<Interval> t, std::vector<Interval> nom)
        : targets(std::move(t)), nominal(std::move(nom)) {
        bind(md);
    }
    // For a Problem kept between solves (SolveWorkspace): the model; targets are refilled per solve.
    void bind(const FKModel& md) {
        model = &md;
        pair_cache.clear();
        pair_cache_slack = -1.0;
        forced_rows.clear();
        for (int j = 0; j < md.npairs; ++j) forced_rows.push_back(md.m + j);
    }
};

class Contractor {
  public:
    virtual ~Contractor() = default;
    virtual void contract(Box& x) = 0;
};

// ---- HC4 -----------------------------------------------------------------------------------------

// Forward-backward propagation of g_e(x) in target over the box; returns false (box set empty)
// when the equation has no solution in it.
inline bool hc4_revise(const FKModel& md, int e, const Interval& target, Box& x) {
    Interval u[3], s[3];
    if (e < md.m) {
        for (int d = 0; d < 3; ++d) {
            u[d] = cable_offset(md, e, d, x.data());
            s[d] = sqr(u[d]);
        }
    } else {
        const auto& pq = md.pairs[e - md.m];
        for (int d = 0; d < 3; ++d) {
            u[d] = x[3 * pq[0] + d] - x[3 * pq[1] + d];
            s[d] = sqr(u[d]);
        }
    }
    Interval S = intersect(s[0] + s[1] + s[2], target);
    if (S.is_empty()) {
        set_empty(x);
        return false;
    }
    for (int d = 0; d < 3; ++d) {
        s[d] = intersect(s[d], S - s[(d + 1) % 3] - s[(d + 2) % 3]);
        if (s[d].is_empty()) {
            set_empty(x);
            return false;
        }
        u[d] = intersect(u[d], sqr_backward(s[d], u[d]));
        if (u[d].is_empty()) {
            set_empty(x);
            return false;
        }
        if (e < md.m) {
            // u_d + a_d = sum_k C_ik x_k,d : project onto each term. The sibling terms are the
            // forward values (supersets of the current ones), summed by prefix and suffix.
            const auto& terms = md.terms[e];
            const int nt = static_cast<int>(terms.size());
            Interval total = u[d] + Interval(md.anchors[3 * e + d]);
            if (nt == 1) {
                Interval& v = x[3 * terms[0].first + d];
                v = intersect(v, div(total, terms[0].second));
                if (v.is_empty()) {
                    set_empty(x);
                    return false;
                }
                continue;
            }
            Interval t[4], pre[5], suf[5];
            for (int k = 0; k < nt; ++k) t[k] = terms[k].second * x[3 * terms[k].first + d];
            pre[0] = Interval(0.0);
            for (int k = 0; k < nt; ++k) pre[k + 1] = k == 0 ? t[0] : pre[k] + t[k];
            suf[nt] = Interval(0.0);
            for (int k = nt - 1; k >= 0; --k) suf[k] = k == nt - 1 ? t[k] : suf[k + 1] + t[k];
            for (int k = 0; k < nt; ++k) {
                Interval others = k == 0 ? suf[1] : (k == nt - 1 ? pre[k] : pre[k] + suf[k + 1]);
                Interval& v = x[3 * terms[k].first + d];
                v = intersect(v, div(total - others, terms[k].second));
                if (v.is_empty()) {
                    set_empty(x);
                    return false;
                }
            }
        } else {
            const auto& pq = md.pairs[e - md.m];
            Interval& p = x[3 * pq[0] + d];
            Interval& q = x[3 * pq[1] + d];
            p = intersect(p, u[d] + q);
            q = intersect(q, p - u[d]);
            if (p.is_empty() || q.is_empty()) {
                set_empty(x);
                return false;
            }
        }
    }
    return true;
}

// One HC4 pass over every equation of the problem.
class HC4 : public Contractor {
  public:
    explicit HC4(const Problem& pb) : pb_(pb) {}
    void contract(Box& x) override {
        if (is_empty(x)) return;
        for (int e = 0; e < pb_.model->M; ++e)
            if (!hc4_revise(*pb_.model, e, pb_.targets[e], x)) return;
    }

  private:
    const Problem& pb_;
};

// Handedness (f = 4): for a solution of the pair equations the oriented volume h*det equals the
// platform's |det|, so a box whose orientation enclosure misses it (with a wide relative margin)
// holds no proper solution. Does nothing for f = 3.
class OrientationFilter : public Contractor {
  public:
    explicit OrientationFilter(const Problem& pb, double margin = 1e-6) : pb_(pb) {
        const FKModel& md = *pb.model;
        if (md.f == 4) target_ = Interval(md.det_body.lo * (1 - margin), md.det_body.hi * (1 + margin));
    }
    void contract(Box& x) override {
        if (pb_.model->f != 4 || is_empty(x)) return;
        if (orientation(*pb_.model, x.data()).disjoint(target_)) set_empty(x);
    }
    const Interval& target() const { return target_; }

  private:
    const Problem& pb_;
    Interval target_;
};

// ---- square subsystems and interval Newton ------------------------------------------------------

// Rows of a well-conditioned square subsystem at point xt: every pair equation, then the cable
// equations chosen by Gram-Schmidt with row pivoting on the normalised Jacobian.
inline bool choose_square_rows(const Problem& pb, const double* xt, Rows& rows) {
    const FKModel& md = *pb.model;
    linalg::Scratch<double, 32 * max_unknowns> J(std::size_t(md.M) * md.n);
    for (int e = 0; e < md.M; ++e) equation_gradient(md, e, xt, J.data() + e * md.n);
    return linalg::select_rows(md.M, md.n, J.data(), pb.forced_rows, rows);
}

// Preconditioner Y = J_rows(xt)^-1 (a plain double matrix).
inline bool preconditioner(const Problem& pb, const Rows& rows, const double* xt, double* Y) {
    const FKModel& md = *pb.model;
    const int n = md.n;
    double A[max_unknowns * max_unknowns];
    for (int r = 0; r < n; ++r) equation_gradient(md, rows[r], xt, A + r * n);
    return linalg::inverse(n, A, Y);
}

// The constant term of the preconditioned linearisation at xt: b = -Y (g_rows(xt) - T_rows) in
// m +- r (n values each). It does not depend on the box, so one serves every Krawczyk test around
// the same xt. finite: whether it is usable (else no test with it proves or contracts anything).
struct KrawczykConstant {
    double m[max_unknowns], r[max_unknowns];
    // On the way: g_rows(xt) (finish's witness at xt reuses them) and the rows' offsets u_c at xt,
    // 3 per row, with their radii (krawczyk_matrix's Jacobian at xt is made of them).
    double gm[max_unknowns], gr[max_unknowns], um[3 * max_unknowns], ur[3 * max_unknowns];
    bool finite = false;
};

inline bool krawczyk_constant(const Problem& pb, const Rows& rows, const std::vector<Interval>& targets,
                              const double* xt, const double* Y, KrawczykConstant& b) {
    const FKModel& md = *pb.model;
    const int n = md.n;
    // g_rows(xt) - T_rows in midpoint-radius form (from the offsets at the point).
    double Fm[max_unknowns], Fr[max_unknowns], W[max_unknowns];
    const midrad::SumBound& bound = equation_sum_bound(md);
    for (int r = 0; r < n; ++r) {
        for (int c = 0; c < 3; ++c) equation_offset_point(md, rows[r], c, xt, bound, b.um[3 * r + c], b.ur[3 * r + c]);
        equation_value_from_offsets(b.um + 3 * r, b.ur + 3 * r, bound, b.gm[r], b.gr[r]);
        midrad::minus(b.gm[r], b.gr[r], targets[rows[r]], Fm[r], Fr[r]);
    }
    midrad::point_times(n, n, 1, Y, Fm, Fr, b.m, b.r, W);
    for (int i = 0; i < n; ++i) b.m[i] = -b.m[i];
    b.finite = all_finite(n, b.m) && all_finite(n, b.r);
    return b.finite;
}

// A = Y J_rows(X) in Am +- Ar (n x n), the interval Jacobian in midpoint-radius form straight from
// the box (equation_gradient_midrad). False when something is not finite.
inline bool preconditioned_jacobian(const Problem& pb, const Rows& rows, const Box& X, const double* Y, double* Am,
                                    double* Ar) {
    const FKModel& md = *pb.model;
    const int n = md.n;
    double xm[max_unknowns], xr[max_unknowns];
    double Jm[max_unknowns * max_unknowns], Jr[max_unknowns * max_unknowns], W[max_unknowns * max_unknowns];
    for (int j = 0; j < n; ++j) midrad::split(X[j], xm[j], xr[j]);
    const midrad::SumBound& bound = equation_sum_bound(md);
    for (int r = 0; r < n; ++r) equation_gradient_midrad(md, rows[r], xm, xr, bound, Jm + r * n, Jr + r * n);
    midrad::point_times(n, n, n, Y, Jm, Jr, Am, Ar, W);
    return all_finite(n * n, Am) && all_finite(n * n, Ar);
}

// Preconditioned linearisation of the subsystem on box X around xt in X, in midpoint-radius form:
//   A = Y J_rows(X) in Am +- Ar (n x n), b = -Y (g_rows(xt) - T_rows) in bm +- br (n).
// Every zero x in X of g_rows - t (t in T) satisfies A (x - xt) contains b. Returns false when
// something is not finite (no linearisation to use). Buffers hold at least n * n values.
inline bool linearise_midrad(const Problem& pb, const Rows& rows, const std::vector<Interval>& targets,
                             const Box& X, const double* xt, const double* Y, double* Am, double* Ar, double* bm,
                             double* br) {
    const int n = pb.model->n;
    KrawczykConstant b;
    const bool ok = preconditioned_jacobian(pb, rows, X, Y, Am, Ar) & krawczyk_constant(pb, rows, targets, xt, Y, b);
    std::copy(b.m, b.m + n, bm);
    std::copy(b.r, b.r + n, br);
    return ok;
}

// The same linearisation as intervals (for Gauss-Seidel): A (n x n) and b (n).
// A holds n * n intervals, b n.
inline bool linearise(const Problem& pb, const Rows& rows, const std::vector<Interval>& targets,
                      const Box& X, const double* xt, const double* Y, Interval* A, Interval* b) {
    const int n = pb.model->n;
    double Am[max_unknowns * max_unknowns], Ar[max_unknowns * max_unknowns], bm[max_unknowns], br[max_unknowns];
    if (!linearise_midrad(pb, rows, targets, X, xt, Y, Am, Ar, bm, br)) {
        std::fill(A, A + n * n, Interval::entire());
        std::fill(b, b + n, Interval::entire());
        return false;
    }
    for (int i = 0; i < n * n; ++i) A[i] = midrad::join(Am[i], Ar[i]);
    for (int i = 0; i < n; ++i) b[i] = midrad::join(bm[i], br[i]);
    return true;
}

// The Krawczyk operator's matrix I - Y J_rows(x) around a point xt, for every box at once. The
// equations are quadratic, so J(x) = J(xt) + H[x - xt] exactly (H constant), and for every x, x'
// in a box X and d = |X - xt| (componentwise magnitudes), with Jm the computed J_rows(xt),
//   |(I - Y J(x)) (x' - xt)| <= |I - Y Jm| d + |Y| q(d),   q_r(d) >= |J_r(x) - Jm_r| d
// (row_deviation_bound: d^T |H_r| d and Jm's rounding), which matrix-vector products bound
// (midrad::linear_part_radius). Built once per xt (one point Jacobian and the product Y Jm); each
// box then costs three matrix-vector products instead of the interval matrix Y J(X) of that box.
// Row r's bound holds for J_r at any point of X, so it covers the mean-value (slope) matrices that
// the Krawczyk theorem needs, row by row (docs/interval.md).
struct KrawczykMatrix {
    int n = 0;
    const FKModel* model = nullptr;
    int rows[max_unknowns];
    double centre[max_unknowns];                     // xt
    double ur[3 * max_unknowns];                     // per row: the rounding radii of its offsets at xt
    double RT[max_unknowns * max_unknowns];          // |fl(I - Y Jm)|, transposed
    double YaT[max_unknowns * max_unknowns];         // |Y|, transposed
    double JaT[max_unknowns * max_unknowns];         // |Jm|, transposed
    bool finite = false;
};

// From b built at the same xt with the same rows (its offsets give the point Jacobian).
inline bool krawczyk_matrix(const Problem& pb, const Rows& rows, const double* xt, const KrawczykConstant& b,
                            const double* Y, KrawczykMatrix& B) {
    const FKModel& md = *pb.model;
    const int n = md.n;
    double Jm[max_unknowns * max_unknowns];
    for (int r = 0; r < n; ++r) equation_gradient_from_offsets(md, rows[r], b.um + 3 * r, Jm + r * n);
    std::copy(b.ur, b.ur + 3 * n, B.ur);
    B.n = n;
    B.model = &md;
    std::copy(rows.begin(), rows.end(), B.rows);
    std::copy(xt, xt + n, B.centre);
    midrad::linear_part(n, Y, Jm, B.RT, B.YaT, B.JaT);
    B.finite = all_finite(n * n, B.RT) && all_finite(n * n, B.YaT) && all_finite(n * n, B.JaT) &&
               all_finite(3 * n, B.ur);
    return B.finite;
}

// K(X) = xt + b + (I - Y J(X)) (X - xt), with B and b built at the same xt (the same rows,
// targets and Y), enclosed as xt + b +- s(|X - xt|). If K(X) lies in the interior of X, the
// subsystem has exactly one zero in X for every value of the targets (parametric Krawczyk); in
// any case every zero in X lies in K(X). Nothing finite to compute: K is the whole space (no
// proof, no contraction).
inline Box krawczyk_image(const KrawczykMatrix& B, const KrawczykConstant& b, const Box& X) {
    const int n = B.n;
    Box K(n, Interval::entire());
    if (!B.finite || !b.finite) return K;
    const midrad::SumBound& bound = equation_sum_bound(*B.model);
    double d[max_unknowns], q[max_unknowns], s[max_unknowns];
    for (int j = 0; j < n; ++j)  // one rounding of each difference: next_up gives a bound
        d[j] = rounding::next_up(std::max(B.centre[j] - X[j].lo, X[j].hi - B.centre[j]));
    for (int r = 0; r < n; ++r) q[r] = row_deviation_bound(*B.model, B.rows[r], d, B.ur + 3 * r, bound);
    midrad::linear_part_radius(n, B.RT, B.YaT, B.JaT, q, d, s);
    if (!all_finite(n, s)) return K;
    for (int i = 0; i < n; ++i) {
        const double r = rounding::next_up_radius(b.r[i] + s[i]);
        if (r <= std::numeric_limits<double>::max()) K[i] = Interval(B.centre[i]) + midrad::join(b.m[i], r);
    }
    return K;
}

// The Krawczyk operator on X around xt (its matrix kept in `matrix` when given, for other boxes
// around the same xt). linearised (optional): whether the matrix and b were finite.
inline Box krawczyk(const Problem& pb, const Rows& rows, const Box& X, const double* xt, const double* Y,
                    const KrawczykConstant& b, bool* linearised = nullptr, KrawczykMatrix* matrix = nullptr) {
    KrawczykMatrix own;
    KrawczykMatrix& B = matrix ? *matrix : own;
    const bool ok = krawczyk_matrix(pb, rows, xt, b, Y, B) && b.finite;
    if (linearised) *linearised = ok;
    return krawczyk_image(B, b, X);
}

// The same with b computed here. b_radius (optional, n values): the radii of b, below which no
// K(X) can shrink (the spread that the width of the targets alone causes); set when A and b are
// finite.
inline Box krawczyk(const Problem& pb, const Rows& rows, const std::vector<Interval>& targets,
                    const Box& X, const double* xt, const double* Y, double* b_radius = nullptr) {
    KrawczykConstant b;
    krawczyk_constant(pb, rows, targets, xt, Y, b);
    bool linearised = false;
    Box K = krawczyk(pb, rows, X, xt, Y, b, &linearised);
    if (b_radius && linearised) std::copy(b.r, b.r + pb.model->n, b_radius);
    return K;
}

// Preconditioned interval Gauss-Seidel on X (in place). Returns true when every new component lay
// strictly inside the old one (then the subsystem has exactly one zero in X: Hansen-Sengupta).
inline bool gauss_seidel(const Problem& pb, const Rows& rows, const std::vector<Interval>& targets,
                         Box& X, const double* xt, const double* Y) {
    const int n = pb.model->n;
    Interval A[max_unknowns * max_unknowns], b[max_unknowns];
    if (!linearise(pb, rows, targets, X, xt, Y, A, b)) return false;
    bool strict = true;
    for (int i = 0; i < n; ++i) {
        const Interval& aii = A[i * n + i];
        if (aii.contains_zero()) {
            strict = false;
            continue;
        }
        Interval s = b[i];
        for (int j = 0; j < n; ++j)
            if (j != i) s -= A[i * n + j] * (X[j] - Interval(xt[j]));
        Interval xi = Interval(xt[i]) + s / aii;
        if (!xi.interior_of(X[i])) strict = false;
        X[i] = intersect(X[i], xi);
        if (X[i].is_empty()) {
            set_empty(X);
            return false;
        }
    }
    return strict;
}

// Whether g (all M equations) is injective on the box X: true when every matrix in the interval
// Jacobian J(X) has full column rank, tested as ||I - Z J(X)||_inf < 1 with Z a left inverse of
// J(xt) (least squares, plain double; any Z would do). Then two points of X with the same g
// differ by d with A d = 0 for some A in J(X) (mean value theorem, row by row), so d = 0: for
// every exact length vector there is at most one pose in X. This is what a length tolerance
// leaves provable when the square subsystem's parametric Krawczyk test cannot hold (its poses
// spread further than the box).
inline bool injective_on(const Problem& pb, const Box& X, const double* xt) {
    const FKModel& md = *pb.model;
    const int n = md.n, M = md.M;
    if (M > midrad::max_vector) return false;
    using Buffer = linalg::Scratch<double, 32 * max_unknowns>;
    Buffer J(M * n), Z(n * M), Jm(M * n), Jr(M * n), W(M * n);
    double H[max_unknowns * max_unknowns] = {}, Hinv[max_unknowns * max_unknowns];
    Interval G[max_unknowns];
    for (int e = 0; e < M; ++e) {
        equation_gradient(md, e, xt, J.data() + e * n);
        equation_gradient(md, e, X.data(), G);
        for (int j = 0; j < n; ++j) midrad::split(G[j], Jm[e * n + j], Jr[e * n + j]);
    }
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j)
            for (int e = 0; e < M; ++e) H[i * n + j] += J[e * n + i] * J[e * n + j];
    if (!linalg::inverse(n, H, Hinv, 1e-300)) return false;
    for (int i = 0; i < n; ++i)  // Z = (J^T J)^-1 J^T
        for (int e = 0; e < M; ++e) {
            double z = 0.0;
            for (int k = 0; k < n; ++k) z += Hinv[i * n + k] * J[e * n + k];
            Z[i * M + e] = z;
        }
    double Am[max_unknowns * max_unknowns], Ar[max_unknowns * max_unknowns];
    double Bm[max_unknowns * max_unknowns], Br[max_unknowns * max_unknowns];
    midrad::point_times(n, M, n, Z.data(), Jm.data(), Jr.data(), Am, Ar, W.data());
    midrad::identity_minus(n, Am, Ar, Bm, Br);
    if (!all_finite(n * n, Bm) || !all_finite(n * n, Br)) return false;
    const double factor = midrad::safety(2 * n);  // sums of 2n terms
    for (int i = 0; i < n; ++i) {  // row sums of |I - Z J(X)|, rounded up
        double s = 0.0;
        for (int j = 0; j < n; ++j) s += std::fabs(Bm[i * n + j]) + Br[i * n + j];
        if (!(midrad::radius_up(s, n, factor) < 1.0)) return false;
    }
    return true;
}

// Whether every matrix in Am +- Ar (n x n, n <= 12) is an H-matrix, hence nonsingular: <A> u > 0
// for the u > 0 that solves <mid> u = 1 in floating point (<mid>: |Am_ii| - Ar_ii on the diagonal,
// -(|Am_ij| + Ar_ij) off it; a poor u only makes the test fail), checked in outward rounding by
// midrad::comparison_positive. If A d = 0 with d != 0, the row i of the largest |d_j| / u_j gives
// |a_ii| u_i <= sum_{j != i} |a_ij| u_j, against <A> u > 0 (docs/interval.md, "wide domains").
inline bool h_matrix(int n, const double* Am, const double* Ar) {
    double C[max_unknowns * max_unknowns], u[max_unknowns];
    int piv[max_unknowns];
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j)
            C[i * n + j] = i == j ? std::fabs(Am[i * n + j]) - Ar[i * n + j] : -(std::fabs(Am[i * n + j]) + Ar[i * n + j]);
    std::fill(u, u + n, 1.0);
    if (linalg::lu_factor(n, C, piv)) linalg::lu_solve(n, C, piv, u);
    return midrad::comparison_positive(n, Am, Ar, u);
}

// Whether the square subsystem g_rows is injective on the box X: true when every matrix in
// A = Y J_rows(X) (Y = J_rows(xt)^-1, any xt) is an H-matrix (h_matrix). Then each is nonsingular, and two
// points x, y of the convex X with g_rows(x) = g_rows(y) differ by d with J d = 0 for some J in
// J_rows(X) (mean value theorem, row by row), so d = 0 (docs/interval.md, "wide domains"). Unlike
// Krawczyk it needs no containment, so it holds on boxes far wider than a Krawczyk domain and with
// xt anywhere in them.
inline bool subsystem_injective(const Problem& pb, const Rows& rows, const Box& X, const double* xt) {
    double Y[max_unknowns * max_unknowns];
    if (!preconditioner(pb, rows, xt, Y)) return false;
    double Am[max_unknowns * max_unknowns], Ar[max_unknowns * max_unknowns];
    if (!preconditioned_jacobian(pb, rows, X, Y, Am, Ar)) return false;
    return h_matrix(pb.model->n, Am, Ar);
}

// The linearisation point of an interval Newton step on x: its midpoint xt, the square subsystem
// chosen there and the preconditioner Y (inverse of the subsystem's Jacobian at xt).
// xt holds n values, Y n * n.
inline bool newton_setup(const Problem& pb, const Box& x, double* xt, Rows& rows, double* Y) {
    const int n = pb.model->n;
    for (int i = 0; i < n; ++i) xt[i] = x[i].mid();
    return choose_square_rows(pb, xt, rows) && preconditioner(pb, rows, xt, Y);
}

// Interval Newton (Gauss-Seidel form) on a square subsystem chosen at the box midpoint; the other
// equations are left to the filters (HC4). Only applied to boxes narrower than max_width.
class NewtonGaussSeidel : public Contractor {
  public:
    explicit NewtonGaussSeidel(const Problem& pb, double max_width = 1e300) : pb_(pb), max_width_(max_width) {}
    void contract(Box& x) override {
        if (is_empty(x) || max_width(x) > max_width_) return;
        double xt[max_unknowns], Y[max_unknowns * max_unknowns];
        if (!newton_setup(pb_, x, xt, rows_, Y)) return;
        gauss_seidel(pb_, rows_, pb_.targets, x, xt, Y);
    }

  private:
    const Problem& pb_;
    double max_width_;
    Rows rows_;
};

class KrawczykContractor : public Contractor {
  public:
    explicit KrawczykContractor(const Problem& pb, double max_width = 1e300) : pb_(pb), max_width_(max_width) {}
    void contract(Box& x) override {
        if (is_empty(x) || max_width(x) > max_width_) return;
        double xt[max_unknowns], Y[max_unknowns * max_unknowns];
        if (!newton_setup(pb_, x, xt, rows_, Y)) return;
        Box K = krawczyk(pb_, rows_, pb_.targets, x, xt, Y);
        x = intersect(x, K);
        if (is_empty(x)) set_empty(x);
    }

  private:
    const Problem& pb_;
    double max_width_;
    Rows rows_;
};

// ---- combinators ----------------------------------------------------------------------------------

class Compose : public Contractor {
  public:
    Compose() = default;
    explicit Compose(std::vector<Contractor*> parts) : parts_(std::move(parts)) {}
    void add(Contractor* c) { parts_.push_back(c); }
    void contract(Box& x) override {
        for (Contractor* c : parts_) {
            if (is_empty(x)) return;
            c->contract(x);
        }
    }

  private:
    std::vector<Contractor*> parts_;
};

// Applies the inner contractor again while it removes more than `ratio` of the width of some
// component (ratio 0.25: stop once no variable shrinks by 25 %, as in the paper), at most
// max_iter times.
class FixPoint : public Contractor {
  public:
    FixPoint(Contractor& inner, double ratio, int max_iter = 50) : inner_(inner), ratio_(ratio), max_iter_(max_iter) {}
    void contract(Box& x) override {
        for (int it = 0; it < max_iter_; ++it) {
            if (is_empty(x)) return;
            Box before = x;
            inner_.contract(x);
            if (is_empty(x)) return;
            bool again = false;
            for (std::size_t i = 0; i < x.size() && !again; ++i) {
                double w0 = before[i].width(), w1 = x[i].width();
                if (w0 > 0.0 && w1 < (1.0 - ratio_) * w0) again = true;
            }
            if (!again) return;
        }
    }

  private:
    Contractor& inner_;
    double ratio_;
    int max_iter_;
};

}  // namespace cdprkit
