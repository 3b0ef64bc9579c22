// Branch-and-bound interval forward kinematics: implementation of cdprkit/solver.hpp.
#include "cdprkit/solver.hpp"

#include <algorithm>
#include <atomic>
#include <deque>
#include <cmath>
#include <limits>
#include <thread>

#include "cdprkit/minimax.hpp"

namespace cdprkit {

namespace {
constexpr int pose_dim = 6;

// max_i |g_i(u) - mid T_i| / rad T_i over the m cable equations (double): below 1 (up to rounding)
// when the pose fits every target. g, J: scratch of m and m x 6 (J filled when not null).
double misfit(const FKModel& md, const PoseCables& pc, const std::vector<Interval>& targets, const double* u,
              double* g, double* J = nullptr) {
    pose_equations<double>(md, pc, u, g, J);
    double worst = 0.0;
    for (int i = 0; i < md.m; ++i)
        worst = std::max(worst, std::fabs(g[i] - targets[i].mid()) / std::max(targets[i].rad(), 1e-300));
    return std::isfinite(worst) ? worst : std::numeric_limits<double>::infinity();
}

// Discrete Chebyshev fit of the cable equations to their targets in pose coordinates, from u, in
// place: Gauss-Newton-style steps, each the minimax LP of the linearisation (chebyshev_step),
// halved until the misfit falls. Where S is a sliver (every length at the edge of its tolerance) its
// poses fit with a relative margin of about 1e-9 only: least squares misses them, this finds them.
// Returns the misfit reached.
double minimax_pose(const FKModel& md, const PoseCables& pc, const std::vector<Interval>& targets, double* u) {
    const int m = md.m;
    linalg::Scratch<double, 32> g(m), r(m);  // the stack up to 32 cables
    linalg::Scratch<double, 32 * pose_dim> J(m * pose_dim), A(m * pose_dim);
    double value = misfit(md, pc, targets, u, g.data(), J.data());
    for (int it = 0; it < 30 && std::isfinite(value); ++it) {
        for (int i = 0; i < m; ++i) {
            const double w = 1.0 / std::max(targets[i].rad(), 1e-300);
            r[i] = w * (g[i] - targets[i].mid());
            for (int a = 0; a < pose_dim; ++a) A[i * pose_dim + a] = w * J[i * pose_dim + a];
        }
        double d[pose_dim], t, v[pose_dim];
        if (!chebyshev_step(m, pose_dim, r.data(), A.data(), d, t)) break;
        bool better = false;
        double lambda = 2.0;
        for (int half = 0; half < 12 && !better; ++half) {
            lambda *= 0.5;
            for (int a = 0; a < pose_dim; ++a) v[a] = u[a] + lambda * d[a];
            const double next = misfit(md, pc, targets, v, g.data());
            better = next < value;
            if (better) value = next;
        }
        if (!better) break;
        std::copy(v, v + pose_dim, u);
        if (!(lambda * linalg::norm_inf(pose_dim, d) > 1e-16 * (1.0 + linalg::norm_inf(pose_dim, u)))) break;
        misfit(md, pc, targets, u, g.data(), J.data());
    }
    return value;
}
}  // namespace

// ---- bisectors ------------------------------------------------------------------------------------

int WidestBisector::choose(const Box& x) {
    int best = 0;
    double w = -1.0;
    for (std::size_t i = 0; i < x.size(); ++i)
        if (x[i].width() > w) {
            w = x[i].width();
            best = static_cast<int>(i);
        }
    return best;
}

int SmearBisector::choose(const Box& x) {
    const FKModel& md = *pb_.model;
    const int n = md.n;
    Interval g[max_unknowns];
    double score[max_unknowns] = {}, row[max_unknowns];
    for (int e = 0; e < md.M; ++e) {
        equation_gradient(md, e, x.data(), g);
        double total = 0.0;
        for (int j = 0; j < n; ++j) total += row[j] = g[j].mag() * x[j].width();
        if (total > 0.0)
            for (int j = 0; j < n; ++j) score[j] += row[j] / total;
    }
    int best = 0;
    for (int j = 1; j < n; ++j)
        if (score[j] > score[best]) best = j;
    if (!(x[best].width() > 0.0)) return WidestBisector().choose(x);
    return best;
}

// The platform size: the smallest distance between two reference points (the unit of the
// newton_size and prove_size options).
static double platform_size(const FKModel& md) {
    double size = std::numeric_limits<double>::infinity();
    for (const Interval& t : md.pair_targets) size = std::min(size, std::sqrt(t.lo));
    return size;
}

// ---- prover -----------------------------------------------------------------------------------------

Prover::Prover(const Problem& pb, const SolverParams& params)
    : pb_(pb),
      params_(params),
      hc4_(pb),
      hc4_fix_(hc4_, params.hc4_ratio, params.hc4_max_iter),
      orient_(pb),
      narrow_(pb.model->M),
      weights_(pb.model->M),
      in_rows_(pb.model->M),
      cables_(pose_cables(*pb.model)) {  // built here, not on first use: a solve allocates nothing
    around_limit_ = 0.5 * params.prove_size * platform_size(*pb.model);
    choose_model_rows();
}

// The home pose's reference points (identity rotation, origin at the anchors' centroid): a point
// that depends on the model alone, where the model's square subsystem is chosen once.
void Prover::choose_model_rows() {
    const FKModel& md = *pb_.model;
    const int n = md.n;
    double centre[3] = {0.0, 0.0, 0.0}, x[max_unknowns], J[max_unknowns * max_unknowns];
    for (int i = 0; i < md.m; ++i)
        for (int d = 0; d < 3; ++d) centre[d] += md.anchors[3 * i + d] / md.m;
    for (int k = 0; k < md.f; ++k)
        for (int d = 0; d < 3; ++d) x[3 * k + d] = md.body[3 * k + d] + centre[d];
    Rows rows;
    if (!choose_square_rows(pb_, x, rows)) return;
    double q = 0.0;
    for (int r = 0; r < n; ++r) equation_gradient(md, rows[r], x, J + r * n);
    if (!linalg::inverse(n, J, J, 1e-13, &q) || !(q > 0.0)) return;
    model_rows_ = rows;
    model_quality_ = q;
}

bool Prover::newton_fast(double* x, Rows* rows_used, double* Y) {
    if (params_.model_rows && !params_.reuse_rows && newton_kept(model_rows_, model_quality_, x, rows_used, Y))
        return true;
    return newton(x, rows_used, Y);  // poorly conditioned here, or no convergence: the greedy choice
}

bool Prover::newton_kept(const Rows& kept, double quality, double* x, Rows* rows_used, double* Y) {
    const int n = pb_.model->n;
    if (static_cast<int>(kept.size()) != n) return false;
    double start[max_unknowns];
    std::copy(x, x + n, start);
    if (newton_on(kept, x, Y, 0.5 * quality, nullptr) == NewtonEnd::converged) {
        if (rows_used) *rows_used = kept;
        return true;
    }
    std::copy(start, start + n, x);  // x as it came, for the choice the caller falls back to
    return false;
}

bool Prover::newton(double* x, Rows* rows_used, double* Y) {
    if (params_.reuse_rows && newton_kept(last_rows_, last_quality_, x, rows_used, Y)) return true;
    Rows rows;  // none kept, or poorly conditioned here, or no convergence: choose again
    if (!choose_square_rows(pb_, x, rows)) return false;
    if (rows_used) *rows_used = rows;
    double quality = 0.0;
    const bool converged = newton_on(rows, x, Y, 0.0, &quality) == NewtonEnd::converged;
    if (params_.reuse_rows) {  // kept only when they worked (and with the ratio to check them by)
        last_rows_.clear();
        if (converged && quality > 0.0) {
            last_rows_ = rows;
            last_quality_ = quality;
        }
    }
    return converged;
}

Prover::NewtonEnd Prover::newton_on(const Rows& rows, double* x, double* Y, double min_quality, double* quality) {
    const FKModel& md = *pb_.model;
    const int n = md.n;
    double inv[max_unknowns * max_unknowns], F[max_unknowns], step[max_unknowns];
    double scale = 1.0 + linalg::norm_inf(n, x), previous = std::numeric_limits<double>::infinity();
    // Each Newton step inverts J (Gauss-Jordan: cheaper than an LU factorisation and its inverse,
    // and the inverse is the preconditioner Y). With Y wanted (the fast path, the tracker), later
    // steps are chord steps x -= J(x0)^-1 F(x): a matrix-vector product instead of a new Jacobian
    // and inverse. They converge linearly, at about the first step's relative size; where they
    // contract by less than 10x, J is inverted again at the current point. Without Y (the branch
    // and bound's proofs), plain Newton.
    const bool chord = Y != nullptr;
    bool converged = false, factored = false;
    double target[max_unknowns];
    for (int r = 0; r < n; ++r) target[r] = pb_.nominal[rows[r]].mid();
    for (int it = 0; it < params_.newton_iterations && !converged; ++it) {
        for (int r = 0; r < n; ++r) F[r] = equation_value(md, rows[r], x) - target[r];
        if (!chord || !factored) {
            for (int r = 0; r < n; ++r) equation_gradient(md, rows[r], x, inv + r * n);
            double q = 0.0;
            if (!linalg::inverse(n, inv, inv, 1e-13, &q))
                return min_quality > 0.0 ? NewtonEnd::poor_rows : NewtonEnd::failed;
            if (it == 0) {
                if (quality) *quality = q;
                if (!(q >= min_quality)) return NewtonEnd::poor_rows;
            }
            factored = true;
        }
        linalg::matvec(n, inv, F, step);
        for (int j = 0; j < n; ++j) x[j] -= step[j];
        double s = linalg::norm_inf(n, step);
        if (!std::isfinite(s)) return NewtonEnd::failed;
        converged = s <= 1e-14 * scale || (s <= 1e-11 * scale && s > 0.25 * previous);  // rounding noise
        // Below a few ulps the next step would only confirm x (the Krawczyk test certifies, not x's
        // last bit): it is about s (s / previous) for chord steps, s^3 / previous^2 for Newton's.
        const bool started = previous < std::numeric_limits<double>::infinity();
        converged = converged || (started && s <= 1e-8 * scale &&
                                  (chord ? s * s <= 1e-15 * scale * previous
                                         : s * s * s <= 1e-15 * scale * previous * previous));
        if (chord && !converged && started && s > 0.1 * previous) factored = false;  // slow: invert again
        previous = s;
    }
    if (!converged && !(linalg::norm_inf(n, step) <= 1e-9 * scale)) return NewtonEnd::failed;
    // The preconditioner: the last inverse (at the start, or where J was last inverted; about the
    // first step's relative size from the zero: as good as J(x)^-1 for the Krawczyk test).
    if (Y) std::copy(inv, inv + n * n, Y);
    return NewtonEnd::converged;
}

Proof Prover::prove(const Box& x, const Box& region, const std::vector<Box>& known) {
    const int n = pb_.model->n;
    double xt[max_unknowns];
    for (int i = 0; i < n; ++i) xt[i] = x[i].mid();
    if (!newton(xt)) return {};
    if (!contains(region, xt)) return {};
    for (const Box& k : known)  // converged to a zero that is already accounted for
        if (contains(k, xt)) return {};
    double radius = 0.0;
    for (int i = 0; i < n; ++i) radius = std::max(radius, std::max(xt[i] - x[i].lo, x[i].hi - xt[i]));
    Proof p = prove_at(xt, radius, region);
    if (p.kind == Proof::failed) p = prove_around(xt, x);
    return p;
}

Proof Prover::prove_around(const double* xt, const Box& x, const Rows* rows, const double* Y) {
    const int n = pb_.model->n;
    double r = 0.0;
    for (int i = 0; i < n; ++i) r = std::max(r, std::max(xt[i] - x[i].lo, x[i].hi - xt[i]));
    Proof best;
    for (r *= 1.5; r <= around_limit_; r *= 2.0) {
        Box around(n);
        for (int i = 0; i < n; ++i) around[i] = Interval(xt[i]) + Interval(-r, r);
        Proof q = prove_domain(xt, around, rows, Y);
        if (q.kind == Proof::failed) break;  // wider boxes only get harder to prove
        if (q.kind == Proof::solution || best.kind == Proof::failed) best = std::move(q);
        if (best.kind == Proof::solution) break;
    }
    return best;
}

Proof Prover::prove_at(const double* xt_in, double radius, const Box& region) {
    const FKModel& md = *pb_.model;
    const int n = md.n;
    double xt[max_unknowns], Y[max_unknowns * max_unknowns];
    std::copy(xt_in, xt_in + n, xt);
    Rows rows;
    if (!choose_square_rows(pb_, xt, rows)) return {};
    if (!preconditioner(pb_, rows, xt, Y)) return {};
    // The inflated box must at least hold the Newton correction -Y F(xt) for every target value:
    // b, the Krawczyk operator's constant term, the same for every box around xt.
    KrawczykConstant bc;
    if (!krawczyk_constant(pb_, rows, pb_.targets, xt, Y, bc)) return {};  // no test could prove
    double correction = 0.0;
    for (int i = 0; i < n; ++i) correction = std::max(correction, midrad::join(bc.m[i], bc.r[i]).mag());
    double scale = 1.0 + linalg::norm_inf(n, xt);
    double rho_min = 2.0 * correction + 1e-13 * scale;
    double rho = std::max(radius, 4.0 * rho_min);
    auto around = [&](double r) {
        Box b(n);
        for (int i = 0; i < n; ++i) b[i] = Interval(xt[i]) + Interval(-r, r);
        return b;
    };
    KrawczykMatrix B;  // around xt: one for every box tried
    if (!krawczyk_matrix(pb_, rows, xt, bc, Y, B)) return {};
    Box K, proven;  // Krawczyk images of the last domain tried and of the last one proven
    auto proves = [&](const Box& b) {
        K = krawczyk_image(B, bc, b);
        if (!interior_of(K, b)) return false;
        proven = K;
        return true;
    };
    // Radii from the box's down to just above the Newton correction, by factors of 4.
    for (int attempt = 0; attempt < 10; ++attempt, rho /= 4.0) {
        if (rho < 1.5 * rho_min) {
            if (attempt == 0 || rho * 4.0 <= 1.5 * rho_min) break;
            rho = 1.5 * rho_min;  // last try just above the correction
        }
        if (!proves(around(rho))) continue;
        // Grow the domain while the proof still holds: a large uniqueness domain swallows the
        // neighbouring boxes (no cluster of undecided boxes around the solution).
        for (int grow = 0; grow < 12 && proves(around(4.0 * rho)); ++grow) rho *= 4.0;
        if (proves(around(2.0 * rho))) rho *= 2.0;
        return finish(rows, Y, xt, around(rho), proven, true, &bc, &B);  // proven: K of that domain
    }
    return {};
}

Proof Prover::prove_domain(const double* xt, const Box& x, const Rows* rows_hint, const double* Y_hint) {
    const int n = pb_.model->n;
    double Y_own[max_unknowns * max_unknowns];
    Rows rows;
    if (!contains(x, xt)) return {};
    if (rows_hint) rows = *rows_hint;
    else if (!choose_square_rows(pb_, xt, rows)) return {};
    const double* Y = rows_hint && Y_hint ? Y_hint : Y_own;
    if (Y == Y_own && !preconditioner(pb_, rows, xt, Y_own)) return {};
    KrawczykConstant bc;  // b at xt: computed once, for this test and the refinement's first one
    krawczyk_constant(pb_, rows, pb_.targets, xt, Y, bc);
    bool linearised = false;
    KrawczykMatrix B;  // I - Y J around xt: it serves finish's tight box too
    Box K = krawczyk(pb_, rows, x, xt, Y, bc, &linearised, &B);
    if (interior_of(K, x)) return finish(rows, Y, xt, x, K, true, &bc, &B);
    double b_radius[max_unknowns] = {};  // stays 0 when nothing finite came out (then K proves nothing)
    if (linearised) std::copy(bc.r, bc.r + n, b_radius);
    // The parametric test cannot hold when a length tolerance spreads the subsystem's zeros (the
    // width of b) over about the box or more; injectivity of all the equations on x still proves
    // at most one pose per length vector. Only for such tolerance-sized boxes (elsewhere branch
    // and bound gives tighter enclosures), and only a decided outcome (a solution, or none) counts.
    bool tolerance_sized = true;
    for (int i = 0; i < n; ++i) tolerance_sized = tolerance_sized && x[i].width() <= 16.0 * b_radius[i];
    if (tolerance_sized && injective_on(pb_, x, xt)) {
        Proof p = finish(rows, Y, xt, x, K, false);
        if (p.kind != Proof::unknown) return p;
    }
    return {};
}

namespace {
// E := E n K(E) (every zero in E stays), each time around the new midpoint, while the widths
// shrink by 10 % and until `done(E, b_radius)`, at most `iterations` times. b_radius: the radii
// of the last K's constant term b, below which no K can shrink (the targets' own spread); b_start:
// those of the K that gave E, if any.
template <class Done>
Box refine(const Problem& pb, const Rows& rows, const std::vector<Interval>& targets, Box E, const double* Y,
           int iterations, Done done, const double* b_start = nullptr) {
    const int n = pb.model->n;
    double xm[max_unknowns], b_radius[max_unknowns];
    for (int i = 0; i < n; ++i) b_radius[i] = b_start ? b_start[i] : 0.0;
    for (int it = 0; it < iterations && !done(E, b_radius); ++it) {
        double before = sum_width(E);
        for (int i = 0; i < n; ++i) xm[i] = E[i].mid();
        E = intersect(E, krawczyk(pb, rows, targets, E, xm, Y, b_radius));
        if (is_empty(E)) return E;
        if (!(sum_width(E) < 0.9 * before)) break;
    }
    return E;
}
}  // namespace

bool Prover::least_squares_targets(const Rows& rows, const double* start, std::vector<Interval>& narrow,
                                   double* x) {
    const FKModel& md = *pb_.model;
    const int n = md.n, M = md.M;
    std::copy(start, start + n, x);
    std::vector<double>& w = weights_;
    double g[max_unknowns], H[max_unknowns * max_unknowns], step[max_unknowns];
    int piv[max_unknowns];
    for (int e = 0; e < M; ++e) w[e] = 1.0 / std::max(pb_.targets[e].rad(), 1e-300);
    double previous = std::numeric_limits<double>::infinity();
    for (int it = 0; it < 8; ++it) {  // Gauss-Newton on the weighted residuals
        std::fill(H, H + n * n, 0.0);
        std::fill(step, step + n, 0.0);
        for (int e = 0; e < M; ++e) {
            equation_gradient(md, e, x, g);
            double r = w[e] * (equation_value(md, e, x) - pb_.targets[e].mid());
            for (int i = 0; i < n; ++i) {
                double gi = w[e] * g[i];
                step[i] += gi * r;
                for (int j = 0; j < n; ++j) H[i * n + j] += gi * w[e] * g[j];
            }
        }
        if (!linalg::lu_factor(n, H, piv, 1e-300)) break;
        linalg::lu_solve(n, H, piv, step);
        for (int i = 0; i < n; ++i) x[i] -= step[i];
        double s = linalg::norm_inf(n, step), scale = 1.0 + linalg::norm_inf(n, x);
        // Converged, or down to rounding noise (the step no longer shrinks).
        if (!(s > 1e-15 * scale) || (s <= 1e-12 * scale && s > 0.25 * previous)) break;
        previous = s;
    }
    Box point(n);
    for (int i = 0; i < n; ++i) point[i] = Interval(x[i]);
    for (int r : rows) {
        Interval v = equation_value(md, r, point.data());
        if (!v.subset_of(pb_.targets[r])) return false;  // even the best fit misses a target
        narrow[r] = v;
    }
    return true;
}

bool Prover::rigid_witness(const double* xt, const Box& domain, Box& witness) {
    const FKModel& md = *pb_.model;
    if (md.m < pose_dim) return false;  // the minimax fit needs at least as many cables as pose coordinates
    if (cables_.s.empty()) cables_ = pose_cables(md);
    double u[pose_dim];
    points_pose(md, xt, u);
    if (!(minimax_pose(md, cables_, pb_.targets, u) <= 1.0)) return false;
    // The rigid pose's reference points (real numbers, enclosed): a point of S when every equation
    // holds on their enclosure, the pair distances (exact for a rigid pose) and handedness included.
    Interval up[pose_dim];
    for (int a = 0; a < pose_dim; ++a) up[a] = Interval(u[a]);
    Box P(md.n);
    pose_points<Interval>(md, up, P.data());
    if (!subset_of(P, domain)) return false;
    for (int e = 0; e < md.M; ++e)
        if (!equation_value(md, e, P.data()).subset_of(pb_.targets[e])) return false;
    if (md.f == 4 && !(orientation(md, P.data()).lo > 0.0)) return false;
    witness = std::move(P);
    return true;
}

Proof Prover::finish(const Rows& rows, const double* Y, const double* xt, const Box& domain, const Box& K,
                     bool parametric, const KrawczykConstant* b, const KrawczykMatrix* at_xt) {
    const FKModel& md = *pb_.model;
    const int n = md.n;
    Proof out;
    out.domain = domain;
    out.parametric = parametric;
    out.rows = rows;
    // Every solution of the full system in the domain is a zero of the subsystem, and every such
    // zero lies in K (whether or not K proved anything): enclose them all, down to near the width
    // that the targets' own spread allows (K is never narrower than b).
    const double noise = 1e-13 * (1.0 + linalg::norm_inf(n, xt));
    auto near_floor = [&](const Box& b, const double* b_radius) {
        for (int i = 0; i < n; ++i)
            if (b[i].width() > std::max(3.0 * b_radius[i], noise)) return false;
        return true;
    };
    // After a parametric proof, a box B = xt +- (4 b + noise) that Krawczyk maps into its interior
    // holds the subsystem's zero for every target value (existence in B; uniqueness in the
    // domain), so the refinement can start from B n K(B), near the floor, instead of from the
    // whole domain (one Krawczyk step instead of several). Otherwise it starts from the domain.
    // K(B) is taken around xt (in B) with the domain test's b and, when given, its matrix (built
    // at xt, it serves every box around xt): no new evaluation of the equations.
    Box start = intersect(domain, K);
    bool tight = false;
    if (parametric && b && b->finite) {
        Box B(n);
        for (int i = 0; i < n; ++i) B[i] = Interval(xt[i]) + Interval(-(4.0 * b->r[i] + 16.0 * noise), 4.0 * b->r[i] + 16.0 * noise);
        if (subset_of(B, start)) {
            Box KB = at_xt && at_xt->finite ? krawczyk_image(*at_xt, *b, B) : krawczyk(pb_, rows, B, xt, Y, *b);
            tight = interior_of(KB, B);
            if (tight) start = intersect(B, KB);
        }
    }
    Box E = refine(pb_, rows, pb_.targets, start, Y, 40, near_floor, tight ? b->r : nullptr);
    // Existence: a point x_ls that fits every equation as well as possible (weighted least squares,
    // weights 1 / radius of each target) gives narrowed targets N_rows = g_rows(x_ls), inside the
    // targets. After a parametric proof on the domain the subsystem has a zero for N in it, in E;
    // otherwise Krawczyk with N must show that zero on the domain first (K0). Krawczyk with N then
    // narrows the enclosure to E0 around it, until the other equations and the handedness hold on
    // all of E0: that zero is then a solution.
    std::vector<char>& in_rows = in_rows_;
    std::fill(in_rows.begin(), in_rows.end(), 0);
    for (int r : rows) in_rows[r] = 1;
    auto fits_the_rest = [&](const Box& b, const double* = nullptr) {
        for (int e = 0; e < md.M; ++e)
            if (!in_rows[e] && !equation_value(md, e, b.data()).subset_of(pb_.targets[e])) return false;
        return md.f != 4 || orientation(md, b.data()).lo > 0.0;
    };
    // Existence, the cheap way first: the middle of E (next to the subsystem's zero) is a solution
    // when every equation, evaluated in interval arithmetic at that point, lies in its target and
    // the handedness holds there; the point is then the witness, with no Krawczyk step. With exact
    // or consistent lengths it passes (the targets are at least min_tolerance wide, the point's
    // residuals are rounding noise); otherwise the least-squares witness below decides.
    // The point is xt itself, not E's middle, when b was computed there (after a parametric proof:
    // xt is in the domain, and a solution there lies in E anyway): b's evaluation gives the
    // subsystem's values, and only the other equations are evaluated.
    bool exists = false;
    if (!is_empty(E)) {
        Box point(n);
        const bool witness_xt = parametric && b && b->finite;
        double xm[max_unknowns];
        for (int i = 0; i < n; ++i) point[i] = Interval(xm[i] = witness_xt ? xt[i] : E[i].mid());
        bool fits = subset_of(point, domain) && (md.f != 4 || orientation(md, point.data()).lo > 0.0);
        // Each value in midpoint-radius form first (cheaper); interval arithmetic where that misses.
        const midrad::SumBound& bound = equation_sum_bound(md);
        auto fits_target = [&](int e, double gm, double gr) {
            return midrad::join(gm, gr).subset_of(pb_.targets[e]) ||
                   equation_value(md, e, point.data()).subset_of(pb_.targets[e]);
        };
        for (int r = 0; r < n && fits && witness_xt; ++r) fits = fits_target(rows[r], b->gm[r], b->gr[r]);
        for (int e = 0; e < md.M && fits; ++e) {
            if (witness_xt && in_rows[e]) continue;
            double gm, gr;
            equation_value_point(md, e, xm, bound, gm, gr);
            fits = fits_target(e, gm, gr);
        }
        if (fits) {
            out.nominal = point;
            exists = true;
        }
    }
    if (!exists && !is_empty(E)) {
        std::vector<Interval>& narrow = narrow_;
        narrow = pb_.nominal;  // keeps narrow_'s buffer
        double fit[max_unknowns];
        if (least_squares_targets(rows, xt, narrow, fit)) {
            Box start = E;
            bool zero = true;
            if (!parametric) {  // a small box around the fit, inside the domain, that K0 maps into itself
                zero = false;
                const double scale = 1.0 + linalg::norm_inf(n, fit);
                for (double rho = 1e-9 * scale; rho <= 1e-3 * scale && !zero; rho *= 100.0) {
                    Box D0(n);
                    for (int i = 0; i < n; ++i) D0[i] = Interval(fit[i]) + Interval(-rho, rho);
                    if (!subset_of(D0, domain)) break;
                    Box K0 = krawczyk(pb_, rows, narrow, D0, fit, Y);
                    zero = interior_of(K0, D0);
                    start = intersect(D0, K0);
                }
            }
            // Refined only until the check passes (or stops improving): E0 is the witness, not the result.
            out.nominal = refine(pb_, rows, narrow, start, Y, 40, fits_the_rest);
            exists = zero && !is_empty(out.nominal) && fits_the_rest(out.nominal);
        }
    }
    if (!exists && !is_empty(E) && rigid_witness(xt, domain, out.nominal)) exists = true;
    if (exists && parametric) {  // E holds a solution, so no filter can empty it
        out.box = E;
        out.kind = Proof::solution;
        return out;
    }
    // Filters: the equations outside the subsystem and the handedness condition (after a
    // non-parametric proof they are what makes the enclosure narrower than the subsystem's).
    Box Ef = E;
    hc4_fix_.contract(Ef);
    orient_.contract(Ef);
    if (is_empty(Ef) || is_empty(E)) {
        out.kind = exists ? Proof::unknown : Proof::empty;  // a proven solution cannot be filtered out
        out.box = exists ? E : Box(md.n, Interval::empty());
        return out;
    }
    out.box = Ef;
    out.kind = exists ? Proof::solution : Proof::unknown;
    return out;
}

// ---- wide domains ------------------------------------------------------------------------------------

bool Prover::widen(Proof& p, const Box& x) const {
    const int n = pb_.model->n;
    if (!params_.widen || !p.parametric || p.domain.size() != std::size_t(n) || x.size() != std::size_t(n)) return false;
    if (subset_of(x, p.domain)) return true;
    Box W = hull(p.domain, x);
    // Linearised at the enclosure of the zero (or the domain's middle when the box is empty).
    double c[max_unknowns];
    const Box& at = p.box.size() == std::size_t(n) && !is_empty(p.box) ? p.box : p.domain;
    for (int i = 0; i < n; ++i) c[i] = at[i].mid();
    if (!subsystem_injective(pb_, p.rows, W, c)) return false;
    p.domain = std::move(W);
    return true;
}

Proof Prover::prove_wide(const double* xt, const Box& x, const Rows& rows) {
    const int n = pb_.model->n;
    if (!params_.widen) return {};
    // The inner box: small beside x (Krawczyk holds there whenever the Newton point is a regular
    // zero), else prove_at's search of radii. Its size does not matter once the widening holds.
    double r = 0.0;
    for (int i = 0; i < n; ++i) r = std::max(r, x[i].rad());
    Box inner(n);
    for (int i = 0; i < n; ++i) inner[i] = Interval(xt[i]) + Interval(-r / 64.0, r / 64.0);
    Proof p = prove_domain(xt, inner, &rows);
    if (!p.parametric) p = prove_at(xt, r / 64.0, x);
    if (p.kind == Proof::failed || !p.parametric) return {};
    widen(p, x);
    return p;
}

// ---- entry points ------------------------------------------------------------------------------------

Box pose_region_box(const FKModel& md, const double* pos_lo, const double* pos_hi, const double* ang_lo,
                    const double* ang_hi, int split) {
    return region_box(md, pos_lo, pos_hi, ang_lo, ang_hi, split);
}

namespace {

// Merge boxes that touch (hull of each connected group).
std::vector<Box> cluster(std::vector<Box> boxes) {
    std::vector<Box> groups;
    for (Box& b : boxes) {
        bool merged = false;
        for (Box& g : groups)
            if (!disjoint(g, b)) {
                g = hull(g, b);
                merged = true;
                break;
            }
        if (!merged) groups.push_back(std::move(b));
    }
    for (bool again = true; again;) {  // hulls may now overlap each other
        again = false;
        for (std::size_t i = 0; i < groups.size() && !again; ++i)
            for (std::size_t j = i + 1; j < groups.size() && !again; ++j)
                if (!disjoint(groups[i], groups[j])) {
                    groups[i] = hull(groups[i], groups[j]);
                    groups.erase(groups.begin() + static_cast<long>(j));
                    again = true;
                }
    }
    return groups;
}

SolveResult invalid(const std::string& why) {
    SolveResult r;
    r.status = Status::invalid_input;
    r.reason = why;
    return r;
}

// Why the lengths, region or options cannot be solved (empty when they can).
std::string check_input(const FKModel& md, const double* lengths, const Box& region, const SolverParams& params) {
    for (int i = 0; i < md.m; ++i) {
        if (!std::isfinite(lengths[i])) return "cable length " + std::to_string(i) + " is not finite";
        if (lengths[i] < 0.0) return "cable length " + std::to_string(i) + " is negative";
    }
    if (static_cast<int>(region.size()) != md.n) return "region must have 3f = " + std::to_string(md.n) + " intervals";
    for (const Interval& v : region)
        if (!(std::isfinite(v.lo) && std::isfinite(v.hi) && v.lo <= v.hi))
            return "region bounds must be finite with lower <= upper";
    if (!(params.accuracy > 0.0) || !(params.tolerance >= 0.0) || !(params.min_tolerance >= 0.0) ||
        !std::isfinite(params.tolerance))
        return "accuracy must be > 0 and tolerances finite and >= 0";
    return {};
}

// The targets of one solve into pb (bound to md): the lengths within the tolerance (and the
// nominal ones, for the existence test), made exact for the real platform over the region.
void fill_problem(const FKModel& md, const double* lengths, const Box& region, const SolverParams& params,
                  Problem& pb) {
    // Bound of |r| over the region (for the affine defect of C): r = P_1 - R b_1.
    Interval s(0.0), sb(0.0);
    for (int d = 0; d < 3; ++d) {
        s += sqr(Interval(region[d].mag()));
        sb += sqr(Interval(md.body[d]));
    }
    const double pos_bound = (sqrt(s) + sqrt(sb)).hi;
    const double eps = std::max(params.tolerance, params.min_tolerance);
    pb.targets.resize(md.M);
    cable_targets(md, lengths, eps, pos_bound, pb.targets.data());
    if (!(pb.pair_cache_slack == params.min_tolerance) || pb.pair_cache.size() != std::size_t(md.M)) {
        pb.pair_cache.resize(md.M);
        pair_targets(md, params.min_tolerance, pb.pair_cache.data());
        pb.pair_cache_slack = params.min_tolerance;
    }
    std::copy(pb.pair_cache.begin() + md.m, pb.pair_cache.end(), pb.targets.begin() + md.m);
    make_targets(md, lengths, 0.0, 0.0, pos_bound, pb.nominal);
}

Problem make_problem(const FKModel& md, const double* lengths, const Box& region, const SolverParams& params) {
    Problem pb;
    pb.bind(md);
    fill_problem(md, lengths, region, params, pb);
    return pb;
}

// The strategy objects of one solve, built from the options (the only place that reads them).
struct Strategies {
    Strategies(const Problem& pb, const SolverParams& params)
        : hc4(pb),
          orient(pb),
          consistency({&hc4, &orient}),
          consistency_fix(consistency, params.hc4_ratio, params.hc4_max_iter),
          newton(pb, params.newton ? params.newton_size * platform_size(*pb.model) : -1.0),
          contractor({&consistency_fix, &newton}),
          bisector(make_bisector(params.bisector, pb)),
          buffer(Buffer::named(params.buffer)),
          prover(pb, params) {}
    Strategies(const Strategies&) = delete;  // the combinators point at the members
    Strategies& operator=(const Strategies&) = delete;

    HC4 hc4;
    OrientationFilter orient;
    Compose consistency;
    FixPoint consistency_fix;
    NewtonGaussSeidel newton;
    Compose contractor;  // FixPoint(HC4 o Orientation) o NewtonGaussSeidel
    std::unique_ptr<Bisector> bisector;
    Buffer buffer;
    Prover prover;
};

// Before branching: Newton from the region's middle (a network guess), then one proof on the whole
// region, else on a box around the Newton point that holds it, else the wide-box proof (Krawczyk
// on a small box around the Newton point, widened over the region, or over the region contracted
// once, by injectivity). True when that decided the region. start: the box the branch and bound
// starts from otherwise (the region, or its contraction); contracted says which.
bool decide_at_once(Prover& prover, Contractor& contractor, const Box& region, SolutionSet& solutions, Box& start,
                    bool& contracted) {
    const int n = static_cast<int>(region.size());
    start = region;
    contracted = false;
    double xt[max_unknowns];
    for (int i = 0; i < n; ++i) xt[i] = region[i].mid();
    Rows rows;  // the square subsystem and the preconditioner of Newton serve the proof as well
    double Y[max_unknowns * max_unknowns];
    if (!prover.newton_fast(xt, &rows, Y)) return false;
    Proof p;
    if (contains(region, xt)) p = prover.prove_domain(xt, region, &rows, Y);
    if (p.kind != Proof::solution && prover.is_model_rows(rows)) {
        // The model's subsystem failed here (on CaRoCa on half the poses): the one chosen at this
        // start, as without model_rows, before the wider proofs below.
        for (int i = 0; i < n; ++i) xt[i] = region[i].mid();
        if (!prover.newton(xt, &rows, Y)) return false;
        p = Proof();
        if (contains(region, xt)) p = prover.prove_domain(xt, region, &rows, Y);
    }
    if (p.kind != Proof::solution) {
        // With a length tolerance the poses it allows can spread beyond the region and the Newton
        // point (a fit of noisy lengths) can lie outside it: a box around the Newton point that
        // holds the region, when proven, is what the statuses are about.
        Proof q = prover.prove_around(xt, region, &rows, Y);
        if (q.kind == Proof::solution || (p.kind == Proof::failed && q.kind != Proof::failed)) {
            p = std::move(q);
            solutions.search(p.domain);
        }
    }
    if (p.kind == Proof::failed && contains(region, xt)) {
        // The region is wider than a Krawczyk domain, or the Newton point lies off its centre.
        Proof q = prover.prove_wide(xt, region, rows);
        if (q.kind == Proof::failed) return false;
        if (!subset_of(region, q.domain)) {
            contractor.contract(start);  // every zero of the region lies in start
            contracted = true;
            if (!is_empty(start)) prover.widen(q, start);
        }
        solutions.accept(q);  // the branch and bound, if it runs, knows this zero
        return is_empty(start) || subset_of(start, q.domain);
    }
    if (p.kind == Proof::failed) return false;
    solutions.accept(p);  // the domain holds the whole region: nothing is left to search
    return true;
}


// The enclose path's outcome as a result, into `result` (its vectors keep their capacity).
void solve_with_tolerance(ToleranceProver& prover, const FKModel& md, const Box& region, const Limits& limits,
                          SolveResult& result) {
    const ToleranceProver::Outcome& o = prover.run(region);
    result.boxes = 1;
    result.proofs = 0;
    result.at_once = false;  // no fast_proof test here
    result.fit.assign(o.fit.begin(), o.fit.end());
    result.searched = o.searched;
    result.injective = o.injective;
    result.pose_box = o.pose;
    result.solutions.clear();
    result.reason.clear();
    if (o.kind == ToleranceProver::Outcome::empty) {
        result.status = Status::inconsistent;
    } else {
        SolutionBox s;
        s.box = o.box;
        s.domain = o.box;
        s.proven = o.kind == ToleranceProver::Outcome::witness;
        if (o.pose.size() == 6)
            for (int d = 0; d < 3; ++d) s.position[d] = o.pose[d];
        else
            position_enclosure(md, o.box, s.position);
        result.status = s.proven ? Status::unique : Status::undecided;
        if (!s.proven) result.reason = "no witness pose found (the least-squares pose misses the tolerance)";
        result.solutions.push_back(s);
    }
    result.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - limits.start).count();
}

}  // namespace

std::unique_ptr<Bisector> make_bisector(const std::string& name, const Problem& pb) {
    if (name == "smear") return std::make_unique<SmearBisector>(pb);
    return std::make_unique<WidestBisector>();
}

// ---- solution set -------------------------------------------------------------------------------------

bool SolutionSet::covers(const Box& x) const {
    for (const Box& d : domains_)
        if (subset_of(x, d)) return true;
    return false;
}

void SolutionSet::accept(const Proof& p) {
    ++proofs_;
    domains_.push_back(p.domain);
    long index = -1;  // of the solution in found_
    auto keep_proof = [&] {
        if (p.parametric) kept_.push_back({p, domains_.size() - 1, index});
    };
    if (p.kind == Proof::empty || disjoint(p.box, searched_)) return keep_proof();
    for (SolutionBox& s : found_) {
        if (subset_of(p.box, s.domain) || subset_of(s.box, p.domain)) {  // the same solution
            s.box = intersect(s.box, p.box);
            return;
        }
    }
    for (const SolutionBox& s : found_)
        if (!disjoint(p.box, s.box)) ambiguous_ = true;
    SolutionBox s;
    s.box = p.box;
    s.domain = p.domain;
    s.proven = p.kind == Proof::solution && subset_of(p.nominal, searched_);
    found_.push_back(std::move(s));
    index = static_cast<long>(found_.size()) - 1;
    keep_proof();
}

bool SolutionSet::widen(const Prover& prover, const Box& x) {
    for (Kept& k : kept_) {
        // Only next to the domain: a box far from it makes a hull too wide for the test to hold
        // (a whole-region search would pay for a failed test on every box).
        if (max_width(hull(k.proof.domain, x)) > 4.0 * max_width(x)) continue;
        if (!prover.widen(k.proof, x)) continue;
        // The same zero, now the only one of a wider domain: the recorded domain grows with it.
        domains_[k.domain] = k.proof.domain;
        if (k.found >= 0) found_[static_cast<std::size_t>(k.found)].domain = k.proof.domain;
        return true;
    }
    return false;
}

// ---- branch and bound ---------------------------------------------------------------------------------

void BranchAndBound::start(const Box& region) {
    region_ = region;
    Box x0 = region;
    contractor_.contract(x0);
    if (!is_empty(x0)) buffer_.push(std::move(x0));
}

void BranchAndBound::start_contracted(const Box& region, const Box& contracted) {
    region_ = region;
    if (!is_empty(contracted)) buffer_.push(contracted);
    bisect_first_ = !is_empty(contracted);
}

bool BranchAndBound::next() {
    if (buffer_.empty()) return false;
    if (boxes_ >= limits_.max_boxes) {
        stop_reason_ = "box limit reached (" + std::to_string(limits_.max_boxes) + " boxes)";
        return false;
    }
    if ((boxes_ & 31) == 0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - limits_.start).count() > limits_.max_time_s) {
        stop_reason_ = "time limit reached (" + std::to_string(limits_.max_time_s) + " s)";
        return false;
    }
    Box x = buffer_.pop();
    ++boxes_;
    if (bisect_first_) {  // the fast path contracted it, tried its widening and its Newton point
        bisect_first_ = false;
        bisect(std::move(x));
        return true;
    }
    if (solutions_.covers(x)) return true;
    contractor_.contract(x);
    // x holds no zero but one already proven when a proof's domain widens over it (injectivity).
    if (is_empty(x) || solutions_.covers(x) || solutions_.widen(prover_, x)) return true;
    if (max_width(x) <= prove_width_) {
        Proof p = prover_.prove(x, region_, solutions_.domains());
        if (p.kind != Proof::failed) {
            prover_.widen(p, x);  // the rest of x by injectivity, instead of bisecting it away
            solutions_.accept(p);
            if (subset_of(x, p.domain)) return true;
        }
    }
    if (max_width(x) < accuracy_) {
        solutions_.keep(std::move(x));
        return true;
    }
    bisect(std::move(x));
    return true;
}

void BranchAndBound::bisect(Box x) {
    int j = bisector_.choose(x);
    double mid = x[j].mid();
    Box left = x, right = std::move(x);
    left[j].hi = mid;
    right[j].lo = mid;
    buffer_.push(std::move(right));
    buffer_.push(std::move(left));
}

// ---- summary ------------------------------------------------------------------------------------------

SolveResult summarize(const FKModel& md, const SolutionSet& solutions, std::vector<Box> unexplored,
                      const std::string& stop_reason) {
    SolveResult result;
    std::vector<Box> open;
    summarize(md, solutions, unexplored, stop_reason, result, open);
    return result;
}

void summarize(const FKModel& md, const SolutionSet& solutions, const std::vector<Box>& unexplored,
               const std::string& stop_reason, SolveResult& result, std::vector<Box>& open) {
    result.proofs = solutions.proofs();
    result.solutions.clear();
    result.reason.clear();
    result.injective = false;
    // Leaves inside a domain found after them are accounted for. When a limit stopped the search,
    // the unexplored boxes join them: every solution in the region stays inside a returned box.
    open.clear();
    for (const Box& b : solutions.leaves())
        if (!solutions.covers(b)) open.push_back(b);
    for (const Box& b : unexplored)
        if (!solutions.covers(b)) open.push_back(b);
    if (open.size() > 4000) {  // too many to cluster: one hull encloses them all
        Box all = open[0];
        for (const Box& b : open) all = hull(all, b);
        open.assign(1, all);
    }
    // Proven first, then the undecided: those found, and the clusters of open boxes.
    std::size_t proven = 0, undecided = 0;
    for (const SolutionBox& s : solutions.found())
        if (s.proven) {
            result.solutions.push_back(s);
            ++proven;
        }
    for (const SolutionBox& s : solutions.found())
        if (!s.proven) {
            result.solutions.push_back(s);
            ++undecided;
        }
    if (!open.empty())
        for (Box& b : cluster(std::move(open))) {
            SolutionBox s;
            s.box = b;
            s.domain = b;
            result.solutions.push_back(s);
            ++undecided;
        }
    for (SolutionBox& s : result.solutions) position_enclosure(md, s.box, s.position);

    if (!stop_reason.empty()) {
        result.status = Status::undecided;
        result.reason = stop_reason;
    } else if (undecided > 0 || solutions.ambiguous()) {
        result.status = Status::undecided;
        result.reason = solutions.ambiguous() ? "two proven solution boxes overlap"
                                              : std::to_string(undecided) + " box(es) could not be decided";
    } else if (proven == 0) {
        result.status = Status::none;
    } else {
        result.status = proven == 1 ? Status::unique : Status::multiple;
        result.injective = true;  // every proven box is a uniqueness domain
    }
}

// ---- length tolerance: witness and enclosure ----------------------------------------------------------

namespace {

// Every k-subset of 0..m-1 (k <= m), in lexicographic order.
std::vector<std::vector<int>> make_subsets(int m, int k) {
    std::vector<std::vector<int>> out;
    std::vector<int> c(k);
    for (int i = 0; i < k; ++i) c[i] = i;
    while (true) {
        out.push_back(c);
        int i = k - 1;
        while (i >= 0 && c[i] == m - k + i) --i;
        if (i < 0) return out;
        ++c[i];
        for (int j = i + 1; j < k; ++j) c[j] = c[j - 1] + 1;
    }
}
// The 6-subsets of m cables, computed once per m (thread-safe static initialisation).
const std::vector<std::vector<int>>& pose_subsets(int m) {
    static const std::vector<std::vector<std::vector<int>>> table = [] {
        std::vector<std::vector<std::vector<int>>> t(10);
        for (int k = pose_dim; k < 10; ++k) t[k] = make_subsets(k, pose_dim);
        return t;
    }();
    return table[m];
}

}  // namespace

ToleranceProver::ToleranceProver(const Problem& pb, const SolverParams& params)
    : pb_(pb), params_(params), cables_(pose_cables(*pb.model)) {
    const int m = pb.model->m;
    const std::size_t mn = std::size_t(m) * pose_dim;
    weights_.resize(m);
    Scratch& s = scratch_;
    for (auto* v : {&s.gc, &s.rhs, &s.gw}) v->resize(m);
    for (auto* v : {&s.rm, &s.rr, &s.gd}) v->resize(m);
    for (auto* v : {&s.Jm, &s.Jr, &s.W, &s.Jd, &s.WJ, &s.ZT}) v->resize(mn);
    s.gb.resize(m);
    s.Jb.resize(mn);
    s.P.resize(std::size_t(m) * m);
    const std::size_t subsets = m > pose_dim && m <= 9 ? pose_subsets(m).size() : 0;
    inverses_.reserve((2 + subsets) * mn);
    // The split's queue: every part ever queued in one split of the largest budget run uses.
    s.parts.reserve(std::size_t(2) * std::max(params.enclose_splits, 1) * 16 + 2);
    out_.fit.reserve(pb.model->n);
}

bool ToleranceProver::fit_pose(double* u, const double* scale) const {
    const FKModel& md = *pb_.model;
    const int m = md.m;
    const double* g = scratch_.gd.data();
    const double* J = scratch_.Jd.data();
    double H[pose_dim * pose_dim], step[pose_dim];
    int piv[pose_dim];
    double previous = std::numeric_limits<double>::infinity();
    for (int it = 0; it < 12; ++it) {
        pose_equations<double>(md, cables_, u, scratch_.gd.data(), scratch_.Jd.data());
        std::fill(H, H + pose_dim * pose_dim, 0.0);
        std::fill(step, step + pose_dim, 0.0);
        for (int i = 0; i < m; ++i) {
            const double w = weights_[i] * (scale ? scale[i] : 1.0), w2 = w * w, r = g[i] - pb_.targets[i].mid();
            for (int a = 0; a < pose_dim; ++a) {
                step[a] += w2 * J[i * pose_dim + a] * r;
                for (int b = 0; b < pose_dim; ++b) H[a * pose_dim + b] += w2 * J[i * pose_dim + a] * J[i * pose_dim + b];
            }
        }
        if (!linalg::lu_factor(pose_dim, H, piv, 1e-300)) return false;
        linalg::lu_solve(pose_dim, H, piv, step);
        for (int a = 0; a < pose_dim; ++a) u[a] -= step[a];
        const double s = linalg::norm_inf(pose_dim, step);
        if (!std::isfinite(s)) return false;
        if (!(s > 1e-15) || (s <= 1e-12 && s > 0.25 * previous)) break;
        previous = s;
    }
    return true;
}

Box ToleranceProver::enclose(Box Y, const double* fit, std::size_t count, bool& injective) const {
    const FKModel& md = *pb_.model;
    const int m = md.m, n = pose_dim;
    Scratch& sc = scratch_;
    std::vector<Interval>&gc = sc.gc, &rhs = sc.rhs;
    std::vector<midrad::Ball>&gb = sc.gb, &Jb = sc.Jb;
    std::vector<double>&Jm = sc.Jm, &Jr = sc.Jr, &W = sc.W, &rm = sc.rm, &rr = sc.rr;
    double Am[n * n], Ar[n * n], Bm[n * n], Br[n * n], dm[n], dr[n], qm[n], qr[n], cm[n], cr[n], Wv[64];
    double uc[n];
    injective = false;
    bool on_fit = sc.gc_at_fit;  // gc holds g at the fit (run's witness check may have left it)
    for (int it = 0; it < 12; ++it) {
        const double before = sum_width(Y);
        // Centre: the fit while it lies in Y (the mean-value form needs it there), else the middle.
        const bool fit_inside = contains(Y, fit);
        for (int a = 0; a < n; ++a) uc[a] = fit_inside ? fit[a] : Y[a].mid();
        if (!(fit_inside && on_fit)) {
            Interval up[n];
            for (int a = 0; a < n; ++a) up[a] = Interval(uc[a]);
            pose_equations<Interval>(md, cables_, up, gc.data());
            on_fit = sc.gc_at_fit = fit_inside;
        }
        // g and J over Y as balls (Y is narrow: as tight as intervals, for about half the work).
        midrad::Ball yb[n];
        for (int a = 0; a < n; ++a) yb[a] = midrad::Ball(Y[a]);
        pose_equations<midrad::Ball>(md, cables_, yb, gb.data(), Jb.data());
        for (int i = 0; i < m; ++i)  // the equations themselves over Y (a non-finite ball proves nothing)
            if (std::isfinite(gb[i].m) && std::isfinite(gb[i].r) && gb[i].interval().disjoint(pb_.targets[i])) {
                set_empty(Y);
                return Y;
            }
        for (int i = 0; i < m; ++i) {
            rhs[i] = pb_.targets[i] - gc[i];
            midrad::split(rhs[i], rm[i], rr[i]);
        }
        for (int k = 0; k < m * n; ++k) {
            Jm[k] = Jb[k].m;
            Jr[k] = Jb[k].r;
        }
        for (int a = 0; a < n; ++a) midrad::split(Y[a] - Interval(uc[a]), dm[a], dr[a]);
        if (!all_finite(m * n, Jm.data()) || !all_finite(m * n, Jr.data()) || !all_finite(m, rm.data()) ||
            !all_finite(m, rr.data()) || !all_finite(n, dm) || !all_finite(n, dr))
            return Y;
        for (std::size_t z = 0; z < count; ++z) {
            const double* Z = inverses_.data() + z * n * m;
            midrad::point_times(n, m, n, Z, Jm.data(), Jr.data(), Am, Ar, W.data());
            midrad::identity_minus(n, Am, Ar, Bm, Br);
            midrad::times_vector(n, n, Bm, Br, dm, dr, qm, qr);
            midrad::point_times(n, m, 1, Z, rm.data(), rr.data(), cm, cr, Wv);
            if (z == 0) {  // least squares: ||I - Z J(Y)|| < 1 proves g injective on Y
                bool inj = all_finite(n * n, Bm) && all_finite(n * n, Br);
                const double factor = midrad::safety(2 * n);
                for (int a = 0; a < n && inj; ++a) {
                    double row = 0.0;
                    for (int b = 0; b < n; ++b) row += std::fabs(Bm[a * n + b]) + Br[a * n + b];
                    inj = midrad::radius_up(row, n, factor) < 1.0;
                }
                injective = inj;
            }
            if (!all_finite(n, qm) || !all_finite(n, qr) || !all_finite(n, cm) || !all_finite(n, cr))
                continue;
            for (int a = 0; a < n; ++a) {
                Interval k = (Interval(uc[a]) + midrad::join(cm[a], cr[a])) + midrad::join(qm[a], qr[a]);
                Y[a] = intersect(Y[a], k);
                if (Y[a].is_empty()) {
                    set_empty(Y);
                    return Y;
                }
            }
        }
        if (!(sum_width(Y) < params_.enclose_ratio * before)) break;
    }
    return Y;
}

Box ToleranceProver::enclose_split(const Box& Y, const double* fit, std::size_t count, const double* unit,
                                   int budget, const Box* U) const {
    // Breadth first, so that the budget refines the whole box evenly; each part is split on its
    // widest coordinate in units of the tolerance's spread. At most `budget` contractions.
    std::vector<Box>& work = scratch_.parts;  // a queue: parts [head, size) are still to contract
    work.clear();
    work.push_back(Y);
    std::size_t head = 0, level_end = 1;  // parts [.., level_end) are one level of the split
    Box hull_of;  // of the parts that S may meet
    bool any = false;
    auto keep = [&](const Box& b) {
        hull_of = any ? hull(hull_of, b) : b;
        any = true;
    };
    bool injective = false;
    for (int done = 1; head < work.size(); ++done) {  // done: contractions, this one included
        Box b = enclose(work[head++], fit, count, injective);
        if (!is_empty(b)) {
            if (done + static_cast<int>(work.size() - head) + 2 > budget) {  // every part left gets its contraction
                keep(b);
            } else {
                int a = 0;
                for (int c = 1; c < pose_dim; ++c)
                    if (b[c].width() * unit[a] > b[a].width() * unit[c]) a = c;
                Box left = b, right = std::move(b);
                left[a].hi = right[a].lo = left[a].mid();
                work.push_back(std::move(left));
                work.push_back(std::move(right));
            }
        }
        if (head == level_end && head < work.size()) {
            // A level done: every pose of S in Y lies in a part kept or queued (the halves of the
            // parts just contracted), so their hull is an enclosure already. Once it lies inside
            // U the split has done its job (S does not reach U's boundary): stop there.
            if (U) {
                Box level = any ? hull_of : work[head];
                for (std::size_t j = head; j < work.size(); ++j) level = hull(level, work[j]);
                if (interior_of(level, *U)) return level;
            }
            level_end = work.size();
        }
    }
    return any ? hull_of : Box(pose_dim, Interval::empty());
}

void ToleranceProver::null_projector() {
    // P = I - Z^T J^T for the least-squares left inverse Z (Z J = I): J^T P = 0, so every
    // column of P lies in the left null space of J, and z + P v is a left inverse for any v.
    const int m = pb_.model->m;
    const double* Z = inverses_.data();
    const double* J = scratch_.Jd.data();
    std::vector<double>& P = scratch_.P;
    for (int i = 0; i < m; ++i)
        for (int j = 0; j < m; ++j) {
            double s = i == j ? 1.0 : 0.0;
            for (int a = 0; a < pose_dim; ++a) s -= Z[a * m + i] * J[j * pose_dim + a];
            P[i * m + j] = s;
        }
}

bool ToleranceProver::left_out(const int* rows, int* C, double* inv) const {
    // The left inverse whose entries vanish outside the six cables `rows` (the inverse of their
    // square Jacobian, spread over m columns) is y = z - P_{:,C} (P_CC)^{-1} z_C for each row z
    // of the least-squares left inverse, C the k = m - 6 <= 3 cables left out: a k x k inverse
    // per subset instead of a 6 x 6 one. P_CC is singular exactly when those six rows are.
    const int m = pb_.model->m, k = m - pose_dim;
    const std::vector<double>& P = scratch_.P;
    for (int i = 0, r = 0, c = 0; i < m; ++i) {
        if (r < pose_dim && rows[r] == i) ++r;
        else C[c++] = i;
    }
    if (k == 1) {
        const double p = P[C[0] * m + C[0]];
        inv[0] = 1.0 / p;
        return p != 0.0 && std::isfinite(inv[0]);
    }
    if (k == 2) {  // closed form, with the relative pivot test of linalg::inverse
        const double a = P[C[0] * m + C[0]], b = P[C[0] * m + C[1]], c = P[C[1] * m + C[0]], d = P[C[1] * m + C[1]];
        const double scale = std::max(std::max(std::fabs(a), std::fabs(b)), std::max(std::fabs(c), std::fabs(d)));
        const double det = a * d - b * c;
        if (!(std::fabs(det) > 1e-13 * scale * scale) || !std::isfinite(det)) return false;
        inv[0] = d / det, inv[1] = -b / det, inv[2] = -c / det, inv[3] = a / det;
        return true;
    }
    double Pcc[9];
    for (int p = 0; p < k; ++p)
        for (int q = 0; q < k; ++q) Pcc[p * k + q] = P[C[p] * m + C[q]];
    return linalg::inverse(k, Pcc, inv);
}

void ToleranceProver::subset_row(int a, const int* C, const double* inv, double* y) const {
    const int m = pb_.model->m, k = m - pose_dim;
    const double* z = inverses_.data() + a * m;
    const double* P = scratch_.P.data();
    double coef[3];
    for (int p = 0; p < k; ++p) {
        coef[p] = 0.0;
        for (int q = 0; q < k; ++q) coef[p] += inv[p * k + q] * z[C[q]];
    }
    for (int i = 0; i < m; ++i) {
        double v = z[i];
        for (int p = 0; p < k; ++p) v -= P[i * m + C[p]] * coef[p];
        y[i] = v;
    }
    for (int p = 0; p < k; ++p) y[C[p]] = 0.0;
}

namespace {
// subset_scores' sums for K = m - 6 cables left out, K known to the compiler (the loops unroll).
template <int K>
void subset_scores_k(int m, const int* C, const double* inv, const double* ZT, const double* P, const double* rad,
                     double* score) {
    double coef[K][pose_dim];
    for (int p = 0; p < K; ++p)
        for (int a = 0; a < pose_dim; ++a) {
            double c = 0.0;
            for (int q = 0; q < K; ++q) c += inv[p * K + q] * ZT[C[q] * pose_dim + a];
            coef[p][a] = c;
        }
    for (int a = 0; a < pose_dim; ++a) score[a] = 0.0;
    for (int i = 0, next = 0; i < m; ++i) {
        if (next < K && C[next] == i) {  // y_i = 0 there (C is ascending)
            ++next;
            continue;
        }
        const double* z = ZT + i * pose_dim;
        double v[pose_dim];
        for (int a = 0; a < pose_dim; ++a) v[a] = z[a];
        for (int p = 0; p < K; ++p) {
            const double Pi = P[i * m + C[p]];
            for (int a = 0; a < pose_dim; ++a) v[a] -= Pi * coef[p][a];
        }
        for (int a = 0; a < pose_dim; ++a) score[a] += std::fabs(v[a]) * rad[i];
    }
}
}  // namespace

void ToleranceProver::subset_scores(const int* C, const double* inv, const double* rad, double* score) const {
    const int m = pb_.model->m, k = m - pose_dim;
    const double* ZT = scratch_.ZT.data();
    const double* P = scratch_.P.data();
    if (k == 1) subset_scores_k<1>(m, C, inv, ZT, P, rad, score);
    else if (k == 2) subset_scores_k<2>(m, C, inv, ZT, P, rad, score);
    else subset_scores_k<3>(m, C, inv, ZT, P, rad, score);  // m <= 9 (run's condition)
}

void ToleranceProver::add_subset_preconditioners() {
    const int m = pb_.model->m;
    if (count_ != 2 || m <= pose_dim || m > 9) return;  // none, or added already
    const std::size_t size = pose_dim * m;
    for (const std::vector<int>& rows : pose_subsets(m)) {
        int C[3];
        double inv[9];
        if (!left_out(rows.data(), C, inv)) continue;
        inverses_.resize((count_ + 1) * size);  // within the capacity reserved at construction
        double* Z = inverses_.data() + count_ * size;
        for (int a = 0; a < pose_dim; ++a) subset_row(a, C, inv, Z + a * m);
        if (std::all_of(Z, Z + size, [](double v) { return std::isfinite(v); })) ++count_;
    }
    inverses_.resize(count_ * size);
}

const ToleranceProver::Outcome& ToleranceProver::run(const Box& region) {
    const FKModel& md = *pb_.model;
    const int m = md.m, n = md.n;
    Outcome& out = out_;
    out.kind = Outcome::unknown;
    out.searched.clear();
    out.pose.clear();
    out.box.clear();
    out.fit.clear();
    out.injective = false;
    count_ = 0;
    scratch_.gc_at_fit = false;
    for (int i = 0; i < m; ++i) weights_[i] = 1.0 / std::max(pb_.targets[i].rad(), 1e-300);
    // The guess: the middle of the region, as a pose; the fit starts there.
    double x[max_unknowns];
    for (int i = 0; i < n; ++i) x[i] = region[i].mid();
    double guess[pose_dim], u[pose_dim];
    points_pose(md, x, guess);
    std::copy(guess, guess + pose_dim, u);
    std::vector<double>&J = scratch_.Jd, &g = scratch_.gd, &WJ = scratch_.WJ;
    bool ok = fit_pose(u);
    std::copy(u, u + pose_dim, u_);
    if (ok) {
        pose_equations<double>(md, cables_, u, g.data(), J.data());
        // Preconditioners at the fit: weighted least squares first, then each square subset.
        double H[pose_dim * pose_dim] = {}, Hinv[pose_dim * pose_dim];
        for (int i = 0; i < m; ++i)
            for (int a = 0; a < pose_dim; ++a) WJ[i * pose_dim + a] = weights_[i] * J[i * pose_dim + a];
        for (int i = 0; i < m; ++i)
            for (int a = 0; a < pose_dim; ++a)
                for (int b = 0; b < pose_dim; ++b) H[a * pose_dim + b] += WJ[i * pose_dim + a] * WJ[i * pose_dim + b];
        ok = linalg::inverse(pose_dim, H, Hinv, 1e-300);
        if (ok) {
            inverses_.assign(std::size_t(pose_dim) * m, 0.0);  // keeps its capacity
            double* Z = inverses_.data();
            for (int a = 0; a < pose_dim; ++a)
                for (int i = 0; i < m; ++i) {
                    double z = 0.0;
                    for (int b = 0; b < pose_dim; ++b) z += Hinv[a * pose_dim + b] * WJ[i * pose_dim + b];
                    Z[a * m + i] = z * weights_[i];
                }
            count_ = 1;
        }
        // The linearised S's extent on a coordinate is min over left inverses y of sum |y_i| rad_i
        // (linear programming duality), attained on square subsets: try them all when few.
        // Each row of a left inverse only has to satisfy y J = e_a, so the rows with the smallest
        // sum |y_i| rad_i over all subsets make one preconditioner (second); the subsets
        // themselves are added only for the inconsistency proof (an outlier cable is left out by
        // some of them), when the least-squares pose misses the tolerance (below).
        if (ok && m > pose_dim && m <= 9) {
            const std::size_t size = pose_dim * m;
            inverses_.resize(2 * size);
            std::copy(inverses_.begin(), inverses_.begin() + size, inverses_.begin() + size);  // best := LS
            null_projector();
            double* best = inverses_.data() + size;
            double score[pose_dim], rad[9];
            for (int i = 0; i < m; ++i) rad[i] = pb_.targets[i].rad();
            for (int a = 0; a < pose_dim; ++a) {
                score[a] = 0.0;
                for (int i = 0; i < m; ++i) score[a] += std::fabs(best[a * m + i]) * rad[i];
            }
            double* ZT = scratch_.ZT.data();
            for (int a = 0; a < pose_dim; ++a)
                for (int i = 0; i < m; ++i) ZT[i * pose_dim + a] = inverses_[a * m + i];
            const std::vector<std::vector<int>>& subsets = pose_subsets(m);
            const bool hinted = streaming_ && have_winners_;
            int won[pose_dim] = {-1, -1, -1, -1, -1, -1};
            for (int k = 0; k < int(subsets.size()); ++k) {
                if (hinted && k % stream_turns != turn_ && std::find(winners_, winners_ + pose_dim, k) == winners_ + pose_dim)
                    continue;
                int C[3];
                double inv[9], sc[pose_dim];
                if (!left_out(subsets[k].data(), C, inv)) continue;
                subset_scores(C, inv, rad, sc);
                for (int a = 0; a < pose_dim; ++a)
                    if (sc[a] < score[a]) {  // never for a score that is not finite
                        score[a] = sc[a];
                        won[a] = k;
                        subset_row(a, C, inv, best + a * m);
                    }
            }
            if (streaming_) {
                std::copy(won, won + pose_dim, winners_);
                have_winners_ = true;
                turn_ = (turn_ + 1) % stream_turns;
            }
            count_ = 2;
        }
    }
    if (!ok || count_ == 0) {  // nothing proven: the region itself encloses S
        out.box = region;
        return out;
    }
    out.fit.resize(n);
    pose_points<double>(md, u, out.fit.data());
    if (params_.fit_only) {
        out.box = region;
        return out;
    }
    double spread[pose_dim] = {0, 0, 0, 0, 0, 0};
    for (int a = 0; a < pose_dim; ++a)
        for (int i = 0; i < m; ++i) spread[a] += std::fabs(inverses_[a * m + i]) * pb_.targets[i].rad();
    std::vector<Interval>& gw = scratch_.gw;
    auto fits_targets = [&](const double* v) {  // a witness once it lies in U
        Interval vp[pose_dim];
        for (int a = 0; a < pose_dim; ++a) vp[a] = Interval(v[a]);
        pose_equations<Interval>(md, cables_, vp, gw.data());
        for (int i = 0; i < m; ++i)
            if (!gw[i].subset_of(pb_.targets[i])) return false;
        return true;
    };
    auto searched = [&](double grow) {  // U: around the fit, holding the guess
        Box U(pose_dim);
        for (int a = 0; a < pose_dim; ++a) {
            const double half = std::fabs(u[a] - guess[a]) + grow * spread[a];
            U[a] = Interval(u[a]) + Interval(-half, half);
        }
        return U;
    };
    double w[pose_dim];  // the witness candidate: the fit, or the minimax fit
    std::copy(u, u + pose_dim, w);
    bool fits = fits_targets(w);
    // That was g at the fit, the first centre of every contraction below: computed once.
    std::copy(gw.begin(), gw.end(), scratch_.gc.begin());
    scratch_.gc_at_fit = true;
    Box Y;
    bool first_done = false;  // Y, out.searched and out.injective hold the first attempt's
    if (!fits && !params_.prove_inconsistent) {  // no witness in sight, and no proof wanted: stop
        out.box = region;
        return out;  // unknown (the minimax fit, tried below only after the proof fails, costs more)
    }
    if (!fits) {
        // Without a witness in sight the sample is likely inconsistent: every preconditioner
        // then, the square subsets too. When they empty U no pose of it fits, so no minimax
        // fit could be a witness: skip it (what an outlier costs; a tracker's own box stops before
        // this, prove_inconsistent, and only its fallback to the network's box pays it).
        add_subset_preconditioners();
        out.searched = searched(params_.growth);
        Y = enclose(out.searched, u, count_, out.injective);
        first_done = true;
        // Lengths that some pose fits within the tolerance but the least-squares one does not
        // (thin S: every length near the edge of its tolerance): the pose of smallest largest
        // relative residual, if any, fits.
        if (!is_empty(Y) && minimax_pose(md, cables_, pb_.targets, w) <= 1.0) fits = fits_targets(w);
        if (!fits) std::copy(u, u + pose_dim, w);
        first_done = !fits;  // with a witness the attempts below use two preconditioners
    }
    const std::size_t count = fits ? std::min<std::size_t>(2, count_) : count_;
    double grow = params_.growth;
    for (int attempt = 0; attempt < (fits ? 4 : 2); ++attempt, grow *= 2.0) {
        if (!(attempt == 0 && first_done)) {
            out.searched = searched(grow);
            Y = enclose(out.searched, u, count, out.injective);
        }
        const Box& U = out.searched;
        // The mean-value form loses over wide boxes (large tolerances, S curved): while the
        // enclosure still touches U, the hull of the parts of a split of it that survive the
        // same contraction, 4 and 16 times finer, before U is grown (growing only widens J(U)).
        if (!is_empty(Y) && !interior_of(Y, U) && params_.enclose_splits > 0) {
            for (int budget = params_.enclose_splits, k = 0; k < 3 && !is_empty(Y) && !interior_of(Y, U);
                 ++k, budget *= 4)
                Y = enclose_split(Y, u, count, spread, budget, &U);
            if (!is_empty(Y)) {
                bool inj = false;  // injectivity on the hull (and one more contraction of it)
                Y = enclose(Y, u, count, inj);
                out.injective = inj;
            }
        }
        if (is_empty(Y) || interior_of(Y, U)) break;  // S does not reach the boundary of U
    }
    const bool witness = fits && contains(out.searched, w);
    if (is_empty(Y) && !witness) {
        out.kind = Outcome::empty;
        out.injective = false;
        out.pose = Y;
        out.box = Box(n, Interval::empty());
        return out;
    }
    if (is_empty(Y)) {  // cannot happen (the witness lies in S, so in Y): claim nothing
        out.box.assign(n, Interval());
        pose_points<Interval>(md, out.searched.data(), out.box.data());
        out.pose = out.searched;
        out.injective = false;
        return out;
    }
    pose_points<double>(md, w, out.fit.data());  // the witness, or the least-squares pose
    out.kind = witness ? Outcome::witness : Outcome::unknown;
    if (!witness) out.injective = false;
    out.pose = Y;
    out.box.assign(n, Interval());
    pose_points<Interval>(md, Y.data(), out.box.data());
    return out;
}

int worst_cable(int m, const double* anchors, const double* platform, const double* position, const double* rotation,
                const double* residuals) {
    // Row k of the Jacobian of l = |w|, w = r + R b_k - a_k: [w / l, (R b_k) x w / l].
    auto row = [&](int k, double* J) {
        double Rb[3], w[3];
        for (int d = 0; d < 3; ++d) {
            const double* Rrow = rotation + 3 * d;
            Rb[d] = Rrow[0] * platform[3 * k] + Rrow[1] * platform[3 * k + 1] + Rrow[2] * platform[3 * k + 2];
            w[d] = position[d] + Rb[d] - anchors[3 * k + d];
        }
        const double l = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
        const double inv = l > 0.0 ? 1.0 / l : 0.0;
        for (int d = 0; d < 3; ++d) J[d] = w[d] * inv;
        J[3] = (Rb[1] * w[2] - Rb[2] * w[1]) * inv;
        J[4] = (Rb[2] * w[0] - Rb[0] * w[2]) * inv;
        J[5] = (Rb[0] * w[1] - Rb[1] * w[0]) * inv;
    };
    double G[pose_dim * pose_dim] = {}, J[pose_dim];
    for (int k = 0; k < m; ++k) {
        row(k, J);
        for (int a = 0; a < pose_dim; ++a)
            for (int b = 0; b < pose_dim; ++b) G[a * pose_dim + b] += J[a] * J[b];
    }
    // Cholesky G = L L^T (lower, in place); h_kk = |L^-1 J_k|^2.
    double top = 0.0;
    for (int a = 0; a < pose_dim; ++a) top = std::max(top, G[a * pose_dim + a]);
    bool ok = top > 0.0 && std::isfinite(top) && m > 0;
    for (int j = 0; j < pose_dim && ok; ++j) {
        double d = G[j * pose_dim + j];
        for (int k = 0; k < j; ++k) d -= G[j * pose_dim + k] * G[j * pose_dim + k];
        if (!(d > 1e-12 * top)) {
            ok = false;
            break;
        }
        const double ljj = std::sqrt(d);
        G[j * pose_dim + j] = ljj;
        for (int i = j + 1; i < pose_dim; ++i) {
            double v = G[i * pose_dim + j];
            for (int k = 0; k < j; ++k) v -= G[i * pose_dim + k] * G[j * pose_dim + k];
            G[i * pose_dim + j] = v / ljj;
        }
    }
    int best = -1;
    double score = -1.0;
    for (int k = 0; k < m; ++k) {
        double s = std::fabs(residuals[k]);
        if (ok) {
            row(k, J);
            double h = 0.0, y[pose_dim];
            for (int i = 0; i < pose_dim; ++i) {  // y = L^-1 J_k
                double v = J[i];
                for (int j = 0; j < i; ++j) v -= G[i * pose_dim + j] * y[j];
                y[i] = v / G[i * pose_dim + i];
                h += y[i] * y[i];
            }
            s /= std::sqrt(std::max(1.0 - h, 1e-18));
        }
        if (s > score) {  // the first of equal ones, as numpy's argmax; NaN residuals never win
            score = s;
            best = k;
        }
    }
    return best;  // -1 only when every residual is NaN
}

// ---- entry points -------------------------------------------------------------------------------------

// ---- the workspace ------------------------------------------------------------------------------------

struct SolveWorkspace::Impl {
    const FKModel* model = nullptr;
    SolverParams params;  // the options the strategies read (they keep a reference to it)
    Problem pb;
    std::unique_ptr<Strategies> strategies;
    std::unique_ptr<ToleranceProver> tolerance;  // the enclose path's prover, bound to pb like the strategies
    SolutionSet solutions{Box()};
    std::vector<Box> open;  // summarize's undecided boxes
    Box first;              // the fast path's contraction of the region
    bool streaming = false;  // set_streaming: handed to the enclose path's prover

    // Ready for a solve of md with these options: the strategies are rebuilt when the model or an
    // option they read at construction changed.
    void prepare(const FKModel& md, const SolverParams& p) {
        const bool same = strategies && model == &md && p.hc4_ratio == params.hc4_ratio &&
                          p.hc4_max_iter == params.hc4_max_iter && p.newton == params.newton &&
                          p.newton_size == params.newton_size && p.prove_size == params.prove_size &&
                          p.bisector == params.bisector && p.buffer == params.buffer;
        params = p;  // short option strings: no allocation
        if (same) {
            strategies->buffer.clear();
            tolerance->set_streaming(streaming);
            return;
        }
        model = &md;
        pb.bind(md);
        pb.targets.resize(md.M);
        pb.nominal.resize(md.M);
        strategies = std::make_unique<Strategies>(pb, params);
        tolerance = std::make_unique<ToleranceProver>(pb, params);
        tolerance->set_streaming(streaming);
        strategies->buffer.reserve(256);  // a reserved pool: most branch-and-bound solves stay within it
    }
};

SolveWorkspace::SolveWorkspace() : impl_(std::make_unique<Impl>()) {}
void SolveWorkspace::set_streaming(bool on) { impl_->streaming = on; }
SolveWorkspace::~SolveWorkspace() = default;
SolveWorkspace::SolveWorkspace(SolveWorkspace&&) noexcept = default;
SolveWorkspace& SolveWorkspace::operator=(SolveWorkspace&&) noexcept = default;

// ---- entry points -------------------------------------------------------------------------------------

void solve_interval(const FKModel& md, const double* lengths, const Box& region, const SolverParams& params,
                    SolveWorkspace& workspace, SolveResult& out) {
    Limits limits{params.max_boxes, params.max_time_s, std::chrono::steady_clock::now()};
    std::string bad = check_input(md, lengths, region, params);
    if (!bad.empty()) {
        out = invalid(bad);
        return;
    }
    SolveWorkspace::Impl& w = *workspace.impl_;
    w.prepare(md, params);
    fill_problem(md, lengths, region, w.params, w.pb);
    if (params.enclose) {
        solve_with_tolerance(*w.tolerance, md, region, limits, out);
        return;
    }
    Strategies& s = *w.strategies;
    w.solutions.reset(region);
    const double prove_width = params.prove ? params.prove_size * platform_size(md) : -1.0;
    BranchAndBound search(s.contractor, *s.bisector, s.buffer, s.prover, w.solutions, prove_width, params.accuracy,
                          limits);
    long boxes = 1;  // the fast path decides in one box
    Box& first = w.first;
    bool contracted = false;
    const bool at_once = params.fast_proof && decide_at_once(s.prover, s.contractor, region, w.solutions, first, contracted);
    if (!at_once) {
        if (contracted) search.start_contracted(region, first);
        else search.start(region);
        while (search.next()) {
        }
        boxes = search.boxes();
    }
    summarize(md, w.solutions, search.unexplored(), search.stop_reason(), out, w.open);
    out.boxes = boxes;
    out.at_once = at_once;
    out.fit.clear();
    out.pose_box.clear();
    out.searched = w.solutions.searched();
    out.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - limits.start).count();
}

SolveResult solve_interval(const FKModel& md, const double* lengths, const Box& region, const SolverParams& params) {
    SolveWorkspace workspace;
    SolveResult result;
    solve_interval(md, lengths, region, params, workspace, result);
    return result;
}

std::vector<SolveResult> solve_interval_batch(const FKModel& md, const double* lengths, std::size_t count,
                                              const std::vector<Box>& regions, const SolverParams& params,
                                              int threads) {
    std::vector<SolveResult> out(count);
    if (regions.size() != 1 && regions.size() != count) {
        for (auto& r : out) r = invalid("need one region or one region per length vector");
        return out;
    }
    std::atomic<std::size_t> next{0};
    auto work = [&] {
        SolveWorkspace workspace;  // one per thread, reused by its solves
        for (std::size_t i; (i = next.fetch_add(1)) < count;)
            solve_interval(md, lengths + i * md.m, regions.size() == 1 ? regions[0] : regions[i], params, workspace,
                           out[i]);
    };
    int t = threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    t = static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(t), std::max<std::size_t>(count, 1)));
    if (t <= 1) {
        work();
    } else {
        std::vector<std::thread> pool;
        for (int k = 0; k < t; ++k) pool.emplace_back(work);
        for (auto& th : pool) th.join();
    }
    return out;
}

}  // namespace cdprkit
