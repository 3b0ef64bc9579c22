// One pose at a time: implementation of cdprkit/pose_solver.hpp.
#include "cdprkit/pose_solver.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

#include "cdprkit/kinematics.hpp"

namespace cdprkit {

namespace {

using clock = std::chrono::steady_clock;

double seconds_since(clock::time_point start) {
    return std::chrono::duration<double>(clock::now() - start).count();
}

// Eigenvector of the largest eigenvalue of a symmetric 4 x 4 matrix (cyclic Jacobi rotations).
void dominant_eigenvector(double A[4][4], double v[4]) {
    double V[4][4] = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}};
    for (int sweep = 0; sweep < 50; ++sweep) {
        double off = 0.0, scale = 0.0;
        for (int p = 0; p < 4; ++p)
            for (int q = 0; q < 4; ++q) (p == q ? scale : off) += A[p][q] * A[p][q];
        if (off <= 1e-30 * scale) break;
        for (int p = 0; p < 3; ++p)
            for (int q = p + 1; q < 4; ++q) {
                if (A[p][q] == 0.0) continue;
                const double theta = (A[q][q] - A[p][p]) / (2.0 * A[p][q]);
                const double t = (theta >= 0 ? 1.0 : -1.0) / (std::fabs(theta) + std::sqrt(theta * theta + 1.0));
                const double c = 1.0 / std::sqrt(t * t + 1.0), s = t * c;
                for (int k = 0; k < 4; ++k) {  // A := A J
                    const double akp = A[k][p], akq = A[k][q];
                    A[k][p] = c * akp - s * akq;
                    A[k][q] = s * akp + c * akq;
                }
                for (int k = 0; k < 4; ++k) {  // A := J^T A
                    const double apk = A[p][k], aqk = A[q][k];
                    A[p][k] = c * apk - s * aqk;
                    A[q][k] = s * apk + c * aqk;
                }
                for (int k = 0; k < 4; ++k) {
                    const double vkp = V[k][p], vkq = V[k][q];
                    V[k][p] = c * vkp - s * vkq;
                    V[k][q] = s * vkp + c * vkq;
                }
            }
    }
    int best = 0;
    for (int k = 1; k < 4; ++k)
        if (A[k][k] > A[best][best]) best = k;
    for (int k = 0; k < 4; ++k) v[k] = V[k][best];
}

// The same eigenvector the fast way (the idea of Theobald's QCP method): the largest root of the
// characteristic polynomial det(N - x I) = x^4 + c2 x^2 + c1 x + c0 (N is traceless) by Newton's
// method from an upper bound of it, from above (the polynomial is convex there, so the iterates
// fall monotonically onto the root), then the eigenvector as the largest column of adj(N - x I),
// which has rank one at a simple eigenvalue. About a tenth of the Jacobi sweeps' work. False where
// that column is too small to trust (the largest eigenvalue is repeated or nearly so: the fit is
// not unique, or poorly determined); the caller then takes the Jacobi rotations.
bool dominant_eigenvector_fast(const double N[4][4], double upper, double v[4]) {
    if (!(upper > 0.0) || !std::isfinite(upper)) return false;
    double N2[4][4];
    double p2 = 0.0, p3 = 0.0;  // tr N^2, tr N^3
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) {
            double s = 0.0;
            for (int k = 0; k < 4; ++k) s += N[i][k] * N[k][j];
            N2[i][j] = s;
            p2 += N[i][j] * N[i][j];
        }
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) p3 += N2[i][j] * N[j][i];
    // det N by 2 x 2 minors of the first two rows and the last two (Laplace).
    auto minor2 = [&](int r, int a, int b) { return N[r][a] * N[r + 1][b] - N[r][b] * N[r + 1][a]; };
    const double c0 = minor2(0, 0, 1) * minor2(2, 2, 3) - minor2(0, 0, 2) * minor2(2, 1, 3) +
                      minor2(0, 0, 3) * minor2(2, 1, 2) + minor2(0, 1, 2) * minor2(2, 0, 3) -
                      minor2(0, 1, 3) * minor2(2, 0, 2) + minor2(0, 2, 3) * minor2(2, 0, 1);
    const double c2 = -0.5 * p2, c1 = -p3 / 3.0;  // Newton's identities with tr N = 0
    double x = upper;
    for (int it = 0; it < 50; ++it) {
        const double x2 = x * x;
        const double P = (x2 + c2) * x2 + c1 * x + c0, dP = (4.0 * x2 + 2.0 * c2) * x + c1;
        if (!(dP > 0.0)) return false;
        const double step = P / dP;
        x -= step;
        if (!(std::fabs(step) > 1e-15 * upper)) break;
    }
    double M[4][4];
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) M[i][j] = N[i][j] - (i == j ? x : 0.0);
    // Column j of adj(M): the cofactors C_jk of row j (M is symmetric), k = 0..3.
    auto det3 = [&](int skip_row, int skip_col) {
        int r[3], c[3];
        for (int i = 0, a = 0, b = 0; i < 4; ++i) {
            if (i != skip_row) r[a++] = i;
            if (i != skip_col) c[b++] = i;
        }
        return M[r[0]][c[0]] * (M[r[1]][c[1]] * M[r[2]][c[2]] - M[r[1]][c[2]] * M[r[2]][c[1]]) -
               M[r[0]][c[1]] * (M[r[1]][c[0]] * M[r[2]][c[2]] - M[r[1]][c[2]] * M[r[2]][c[0]]) +
               M[r[0]][c[2]] * (M[r[1]][c[0]] * M[r[2]][c[1]] - M[r[1]][c[1]] * M[r[2]][c[0]]);
    };
    double best = 0.0;
    for (int j = 0; j < 4; ++j) {
        double col[4], norm = 0.0;
        for (int k = 0; k < 4; ++k) {
            col[k] = ((j + k) % 2 ? -1.0 : 1.0) * det3(j, k);
            norm += col[k] * col[k];
        }
        if (norm > best) {
            best = norm;
            for (int k = 0; k < 4; ++k) v[k] = col[k];
        }
    }
    // adj(M) = prod_{i > 0} (x_i - x) v v^T (v a unit vector): its largest column is at least half
    // that product; below a millionth of upper^3 the other eigenvalues crowd the largest one.
    const double u3 = upper * upper * upper;
    if (!(std::sqrt(best) > 1e-6 * u3) || !std::isfinite(best)) return false;
    const double scale = 1.0 / std::sqrt(best);
    for (int k = 0; k < 4; ++k) v[k] *= scale;
    return true;
}

}  // namespace

void rigid_fit(int f, const double* body, const double* points, double* position, double* rotation) {
    double bm[3] = {0, 0, 0}, pm[3] = {0, 0, 0};
    for (int k = 0; k < f; ++k)
        for (int d = 0; d < 3; ++d) {
            bm[d] += body[3 * k + d] / f;
            pm[d] += points[3 * k + d] / f;
        }
    double S[3][3] = {};  // sum_k (b_k - bm)(p_k - pm)^T
    for (int k = 0; k < f; ++k)
        for (int a = 0; a < 3; ++a)
            for (int b = 0; b < 3; ++b) S[a][b] += (body[3 * k + a] - bm[a]) * (points[3 * k + b] - pm[b]);
    // Horn (1987): the unit quaternion maximising sum p'_k . R b'_k is the dominant eigenvector of N.
    double N[4][4] = {
        {S[0][0] + S[1][1] + S[2][2], S[1][2] - S[2][1], S[2][0] - S[0][2], S[0][1] - S[1][0]},
        {S[1][2] - S[2][1], S[0][0] - S[1][1] - S[2][2], S[0][1] + S[1][0], S[2][0] + S[0][2]},
        {S[2][0] - S[0][2], S[0][1] + S[1][0], -S[0][0] + S[1][1] - S[2][2], S[1][2] + S[2][1]},
        {S[0][1] - S[1][0], S[2][0] + S[0][2], S[1][2] + S[2][1], -S[0][0] - S[1][1] + S[2][2]},
    };
    // An upper bound of N's largest eigenvalue, sum_k p'_k . R b'_k <= (|b'_k|^2 + |p'_k|^2) / 2 summed
    // (equal for a perfect fit).
    double upper = 0.0;
    for (int k = 0; k < f; ++k)
        for (int d = 0; d < 3; ++d)
            upper += 0.5 * (square(body[3 * k + d] - bm[d]) + square(points[3 * k + d] - pm[d]));
    double q[4];
    if (!dominant_eigenvector_fast(N, upper, q)) dominant_eigenvector(N, q);
    const double w = q[0], x = q[1], y = q[2], z = q[3];
    const double R[9] = {w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y),
                         2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x),
                         2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z};
    for (int a = 0; a < 3; ++a) {
        rotation[3 * a] = R[3 * a];
        rotation[3 * a + 1] = R[3 * a + 1];
        rotation[3 * a + 2] = R[3 * a + 2];
        position[a] = pm[a] - (R[3 * a] * bm[0] + R[3 * a + 1] * bm[1] + R[3 * a + 2] * bm[2]);
    }
}

void box_pose(const FKModel& md, const Box& box, double* position, double* rotation) {
    double mid[max_unknowns];
    for (int j = 0; j < md.n; ++j) mid[j] = (box[j].lo + box[j].hi) / 2.0;
    rigid_fit(md.f, md.body.data(), mid, position, rotation);
}

double CellBound::lookup(int f, const double* guess) const {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    if (empty()) return nan;
    int ijk[3];
    for (int d = 0; d < 3; ++d) {  // the same operations, in the same order, as CellBound.cell_of
        double centroid = 0.0;
        for (int k = 0; k < f; ++k) centroid += guess[3 * k + d];
        centroid /= f;
        const double span = upper[d] > lower[d] ? upper[d] - lower[d] : 1.0;
        const double scaled = (centroid - lower[d]) / span * shape[d];
        if (!std::isfinite(scaled) || scaled < 0.0 || scaled > shape[d]) return nan;
        ijk[d] = std::min(std::max(static_cast<int>(std::floor(scaled)), 0), shape[d] - 1);
    }
    return bound[(std::size_t(ijk[0]) * shape[1] + ijk[1]) * shape[2] + ijk[2]];
}

PoseSolver::PoseSolver(FKModel model, Network network, std::vector<double> platform, std::vector<double> bound,
                       Box workspace, double widening, CellBound cells)
    : model_(std::move(model)),
      network_(std::move(network)),
      platform_(std::move(platform)),
      bound_(std::move(bound)),
      workspace_(std::move(workspace)),
      widening_(widening),
      cells_(std::move(cells)) {
    static std::atomic<std::uint64_t> solvers{0};
    id_ = ++solvers;
    if (network_.inputs != model_.m || network_.outputs != model_.n)
        throw std::invalid_argument("the network does not match the model's cables and reference points");
    if (platform_.size() != std::size_t(3 * model_.m)) throw std::invalid_argument("platform points must be (m, 3)");
    if (bound_.size() != std::size_t(model_.n) || workspace_.size() != std::size_t(model_.n))
        throw std::invalid_argument("bound and workspace box must have 3f values");
    if (!(widening_ > 1.0)) throw std::invalid_argument("widening factor must be > 1");
    if (!cells_.empty() &&
        (cells_.shape[0] < 1 || cells_.shape[1] < 1 || cells_.shape[2] < 1 ||
         cells_.bound.size() != std::size_t(cells_.shape[0]) * cells_.shape[1] * cells_.shape[2]))
        throw std::invalid_argument("cell bound: shape does not match the number of cells");
}

bool PoseSolver::reject(const double* lengths, PoseResult& out) const {
    bool finite = true, positive = true;
    for (int i = 0; i < model_.m; ++i) {
        finite = finite && std::isfinite(lengths[i]);
        positive = positive && lengths[i] >= 0.0;
    }
    if (finite && positive) return false;
    reset_result(out);
    out.status = Status::invalid_input;
    out.reason = !finite ? "cable lengths must be finite (no NaN or infinity)" : "cable lengths must be >= 0";
    out.max_residual = std::numeric_limits<double>::quiet_NaN();
    return true;
}

PoseWorkspace& PoseSolver::thread_workspace() const {
    // A few solvers per thread (one per bundle in use), the least recently added one replaced.
    struct Slot {
        std::uint64_t owner = 0;
        std::unique_ptr<PoseWorkspace> workspace;
    };
    thread_local Slot slots[4];
    thread_local unsigned next = 0;
    for (Slot& s : slots)
        if (s.owner == id_) return *s.workspace;
    Slot& s = slots[next++ % 4];
    s.owner = id_;
    s.workspace = std::make_unique<PoseWorkspace>();
    return *s.workspace;
}

namespace {

// The status, counts and first solution box of a compiled solve, as both paths report them;
// returns whether there is a pose.
bool take_solution(const SolveResult& r, PoseResult& out) {
    out.status = r.status;
    out.reason = r.reason;
    out.boxes += r.boxes;
    out.time_s += r.time_s;
    out.injective = r.injective;
    out.has_pose = reports_pose(r.status) && !r.solutions.empty();
    if (!out.has_pose) return false;
    const SolutionBox& s = r.solutions[0];
    out.box = s.box;
    out.enclosure_width = 0.0;
    for (int d = 0; d < 3; ++d) {
        out.position_box[2 * d] = s.position[d].lo;
        out.position_box[2 * d + 1] = s.position[d].hi;
        out.enclosure_width = std::max(out.enclosure_width, s.position[d].hi - s.position[d].lo);
    }
    return true;
}

}  // namespace

void PoseSolver::solve_region(const double* lengths, const Box& region, const SolverParams& params,
                              PoseWorkspace& ws, PoseResult& out) const {
    if (params.enclose) return enclose_region(lengths, region, params, ws, out);
    solve_interval(model_, lengths, region, params, ws.solve, ws.result);
    take_solution(ws.result, out);
}

void PoseSolver::enclose_region(const double* lengths, const Box& region, const SolverParams& params,
                                PoseWorkspace& ws, PoseResult& out) const {
    // What solve_many's enclose path reads from the compiled batch (fk/certified.py, _compiled).
    SolveResult& r = ws.result;
    solve_interval(model_, lengths, region, params, ws.solve, r);
    out.enclosed = true;
    for (std::size_t a = 0; a < 6; ++a) {
        out.searched[2 * a] = a < r.searched.size() ? r.searched[a].lo : std::numeric_limits<double>::quiet_NaN();
        out.searched[2 * a + 1] = a < r.searched.size() ? r.searched[a].hi : std::numeric_limits<double>::quiet_NaN();
    }
    if (take_solution(r, out)) {
        const bool angles = r.pose_box.size() == 6 && !is_empty(r.pose_box);
        for (int a = 0; a < 3; ++a) {
            out.angle_box[2 * a] = angles ? r.pose_box[3 + a].lo : std::numeric_limits<double>::quiet_NaN();
            out.angle_box[2 * a + 1] = angles ? r.pose_box[3 + a].hi : std::numeric_limits<double>::quiet_NaN();
        }
    }
    bool fitted = r.fit.size() == std::size_t(model_.n);
    for (std::size_t j = 0; j < r.fit.size() && fitted; ++j) fitted = std::isfinite(r.fit[j]);
    out.has_fit = fitted;
    out.residuals.assign(fitted ? model_.m : 0, 0.0);
    out.worst_cable = -1;
    if (!fitted) return;
    rigid_fit(model_.f, model_.body.data(), r.fit.data(), out.position, out.rotation);
    for (int i = 0; i < model_.m; ++i)
        out.residuals[i] = std::sqrt(cable_length_squared<double>(model_.anchors.data() + 3 * i, platform_.data() + 3 * i,
                                                                 out.position, out.rotation)) - lengths[i];
    out.worst_cable = worst_cable(model_.m, model_.anchors.data(), platform_.data(), out.position, out.rotation,
                                  out.residuals.data());
}

void PoseSolver::finish(const double* lengths, PoseResult& out) const {
    if (out.has_fit) {  // the enclose path's pose is its fit's (enclose_region), not the box middle
        double worst = 0.0;
        for (double v : out.residuals) worst = std::max(worst, std::fabs(v));
        out.max_residual = worst;
        return;
    }
    if (!out.has_pose) {
        out.max_residual = std::numeric_limits<double>::quiet_NaN();
        return;
    }
    box_pose(model_, out.box, out.position, out.rotation);
    double worst = 0.0;
    for (int i = 0; i < model_.m; ++i) {
        const double l = std::sqrt(cable_length_squared<double>(model_.anchors.data() + 3 * i, platform_.data() + 3 * i,
                                                                out.position, out.rotation));
        worst = std::max(worst, std::fabs(l - lengths[i]));
    }
    out.max_residual = worst;
}

PoseResult PoseSolver::solve(const double* lengths, const SolverParams& params) const {
    return solve(lengths, params, thread_workspace());
}

void reset_result(PoseResult& out) {
    std::string reason = std::move(out.reason);
    std::vector<double> residuals = std::move(out.residuals);
    out = PoseResult();
    reason.clear();
    residuals.clear();
    out.reason = std::move(reason);
    out.residuals = std::move(residuals);
}

PoseResult PoseSolver::solve(const double* lengths, const SolverParams& params, PoseWorkspace& ws) const {
    PoseResult out;
    solve(lengths, params, ws, out);
    return out;
}

const PoseResult& PoseSolver::solve_buffered(const double* lengths, const SolverParams& params) const {
    PoseWorkspace& ws = thread_workspace();
    solve(lengths, params, ws, ws.pose);
    return ws.pose;
}

void PoseSolver::solve(const double* lengths, const SolverParams& params, PoseWorkspace& ws, PoseResult& out) const {
    reset_result(out);
    if (reject(lengths, out)) return;
    const int n = model_.n;
    const auto start = clock::now();
    double guess[max_unknowns];
    network_.evaluate(lengths, guess, ws.network);
    out.network_time_s = seconds_since(start);
    out.time_s = out.network_time_s;
    const double cell = cells_.lookup(model_.f, guess);
    Box region(n);
    for (int j = 0; j < n; ++j) {
        const double half = std::isfinite(cell) ? std::min(cell, bound_[j]) : bound_[j];
        region[j] = Interval(guess[j] - half, guess[j] + half);
    }
    solve_region(lengths, region, params, ws, out);
    // Widen while the box holds no pose: centred on the guess, clipped into the workspace box.
    SolverParams wide_params = params;
    wide_params.fast_proof = false;
    double factor = widening_;
    bool whole = false;
    Box wide(n);
    while (out.status == Status::none && !whole) {
        whole = true;
        for (int j = 0; j < n; ++j) {
            const Interval& w = workspace_[j];
            const double centre = std::min(std::max(0.5 * (region[j].lo + region[j].hi), w.lo), w.hi);
            const double half = factor * bound_[j];
            wide[j] = Interval(std::max(centre - half, w.lo), std::min(centre + half, w.hi));
            whole = whole && wide[j].lo <= w.lo && wide[j].hi >= w.hi;
        }
        solve_region(lengths, wide, wide_params, ws, out);
        factor *= widening_;
    }
    finish(lengths, out);
    out.time_s = seconds_since(start);  // the whole call: network, box, solves, fit and residuals
}

PoseResult PoseSolver::solve_in(const double* lengths, const Box& region, const SolverParams& params) const {
    return solve_in(lengths, region, params, thread_workspace());
}

PoseResult PoseSolver::solve_in(const double* lengths, const Box& region, const SolverParams& params,
                                PoseWorkspace& ws) const {
    PoseResult out;
    solve_in(lengths, region, params, ws, out);
    return out;
}

void PoseSolver::solve_in(const double* lengths, const Box& region, const SolverParams& params, PoseWorkspace& ws,
                          PoseResult& out) const {
    reset_result(out);
    if (reject(lengths, out)) return;
    if (region.size() != std::size_t(model_.n)) throw std::invalid_argument("region must have 3f intervals");
    const auto start = clock::now();
    solve_region(lengths, region, params, ws, out);
    finish(lengths, out);
    out.time_s = seconds_since(start);  // the solve, fit and residuals
}

PoseTracker::PoseTracker(std::shared_ptr<const PoseSolver> solver, double max_speed, double max_angular_speed,
                         bool predict)
    : solver_(std::move(solver)), max_speed_(max_speed), max_angular_speed_(max_angular_speed), predict_(predict) {
    fallback_.reason.reserve(reason_capacity);  // it swaps with the caller's result: both keep room
    if (!(max_speed_ >= 0.0 && std::isfinite(max_speed_)) || !(max_angular_speed_ >= 0.0 && std::isfinite(max_angular_speed_)))
        throw std::invalid_argument("max_speed and max_angular_speed must be finite numbers >= 0");
    const FKModel& md = solver_->model();
    for (int k = 0; k < md.f; ++k) {
        Interval r2 = sqr(Interval(md.body[3 * k])) + sqr(Interval(md.body[3 * k + 1])) + sqr(Interval(md.body[3 * k + 2]));
        reach_.push_back(sqrt(r2).hi);
    }
    fallback_.residuals.reserve(md.m);  // its first use (a sample after the first) allocates nothing
    workspace_.solve.set_streaming(true);  // consecutive samples: the enclose path keeps its subset choice
}

PoseResult PoseTracker::solve(const double* lengths, double t, const SolverParams& params) {
    PoseResult out;
    solve(lengths, t, params, out);
    return out;
}

void PoseTracker::solve(const double* lengths, double t, const SolverParams& params, PoseResult& out) {
    const double dt = t - last_t_;
    if (have_last_ && std::isfinite(t) && dt >= 0.0) {
        // Every reference point moves by at most v dt + w dt |b_k| (|(R' - R) b| <= angle |b|);
        // a ball of that radius lies in the cube of that half-width. Rounded outwards.
        const FKModel& md = solver_->model();
        Box region(md.n);
        const Interval step(dt), speed(max_speed_), turn(max_angular_speed_);
        for (int k = 0; k < md.f; ++k) {
            const double reach = (speed * step + turn * step * Interval(reach_[k])).hi;
            for (int d = 0; d < 3; ++d) region[3 * k + d] = last_box_[3 * k + d] + Interval(-reach, reach);
        }
        if (predict_ && !params.enclose && have_velocity_) centre_on_prediction(region, dt);
        // Without a witness in this box the sample falls back to the network's box below, whose
        // outcome is the one reported: no inconsistency proof here (short option strings: the
        // copy allocates nothing).
        SolverParams own = params;
        own.prove_inconsistent = false;
        solver_->solve_in(lengths, region, own, workspace_, out);
        out.tracked = out.status == Status::unique;
        if (out.tracked && !params.enclose && workspace_.result.at_once) ++at_once_;
        if (!out.tracked && out.status != Status::invalid_input) {  // fall back: the network's box, widened
            solver_->solve(lengths, params, workspace_, fallback_);
            fallback_.boxes += out.boxes;
            fallback_.time_s += out.time_s;
            std::swap(out, fallback_);  // both keep their buffers
        }
    } else {
        solver_->solve(lengths, params, workspace_, out);
    }
    ++(out.tracked ? tracked_ : fallbacks_);
    if (out.status == Status::unique) {
        // The velocity of the midpoints since the last certified pose (none across a restart).
        have_velocity_ = have_last_ && dt > 0.0;
        for (int j = 0; have_velocity_ && j < int(out.box.size()); ++j) {
            velocity_[j] = (out.box[j].mid() - last_box_[j].mid()) / dt;
            have_velocity_ = std::isfinite(velocity_[j]);
        }
        have_last_ = true;
        last_t_ = t;
        last_box_ = out.box;
    }
}

void PoseTracker::centre_on_prediction(Box& region, double dt) const {
    // The smallest cube per coordinate centred on the predicted point (clamped into the region)
    // that holds the region: a superset, so the certificate covers every pose the limits allow.
    for (std::size_t j = 0; j < region.size(); ++j) {
        const Interval& t = region[j];
        const double guess = std::min(std::max(last_box_[j].mid() + velocity_[j] * dt, t.lo), t.hi);
        const Interval c(guess);
        const double r = std::max((c - Interval(t.lo)).hi, (Interval(t.hi) - c).hi);
        region[j] = hull(c + Interval(-r, r), t);
    }
}

}  // namespace cdprkit
