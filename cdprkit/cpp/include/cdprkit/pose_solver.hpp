// One pose at a time, the certified method end to end in C++ (issue 13): network guess, the
// calibrated box around it, the certified solve, widening x4 towards the workspace box while that
// box holds no pose, and the rigid fit of the solution's reference points to a pose. The same
// steps and the same arithmetic as the batch path (cdprkit/fk/certified.py, solve_many), so
// both give the same status and pose.
//
// The first box's half-width comes from the bundle's per-cell bound where it has one. With a
// length tolerance (params.enclose) the solve in that box is the enclose path (solver.hpp,
// ToleranceProver), and the pose, residuals and worst cable are its fit's, as solve_many reports
// them.
//
// A PoseTracker starts each solve from the previous certified pose instead, in a box that the speed
// limits allow for the elapsed time; whenever that box fails it falls back to PoseSolver::solve,
// so its certificate is never weaker than the certified method's. With exact lengths the box
// searched is the smallest cube (per coordinate) around the predicted pose that holds that speed
// limits' box: the pose then lies near its middle, where the one-box Krawczyk test proves
// (near an edge it fails and the branch and bound runs).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "cdprkit/fk_model.hpp"
#include "cdprkit/interval.hpp"
#include "cdprkit/network.hpp"
#include "cdprkit/solver.hpp"
#include "cdprkit/status.hpp"

namespace cdprkit {

struct PoseResult {
    Status status = Status::invalid_input;
    std::string reason;
    bool has_pose = false;          // position/rotation/position_box/box are set
    double position[3] = {0, 0, 0};
    double rotation[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};  // row-major
    double position_box[6] = {0, 0, 0, 0, 0, 0};       // [lo, hi] per coordinate
    double enclosure_width = 0.0;   // widest side of position_box
    double max_residual = 0.0;      // largest |l_i(pose) - l_i| (metres)
    Box box;                        // first solution box (reference-point coordinates)
    long boxes = 0;                 // summed over every solve of this pose
    double time_s = 0.0;            // the whole compiled call: network, every solve, the rigid fit and residuals
    double network_time_s = 0.0;
    bool tracked = false;           // Tracker: decided in the box around the previous pose
    // The enclose path (params.enclose: a length tolerance, docs/interval.md). Its pose is the
    // witness (unique) or the least-squares pose (inconsistent, undecided: unproven), and
    // has_fit says it is set; the position enclosure (position_box, has_pose) exists only where S
    // may hold poses (not for inconsistent).
    bool enclosed = false;          // the enclose path ran: the fields below are set
    bool has_fit = false;           // position, rotation, residuals and worst_cable are the fit's
    bool injective = false;         // proven: at most one pose of the enclosure per exact length vector
    int worst_cable = -1;           // the cable that fits worst (solver.hpp), -1 without a fit
    std::vector<double> residuals;  // m: l_i(pose) - l_i at the fit (metres), empty without one
    double angle_box[6] = {0, 0, 0, 0, 0, 0};  // XYZ angle enclosure [lo, hi] (radians), with has_pose
    double searched[12] = {};       // U: the searched pose box (position, XYZ angles), [lo, hi] each
};

// Least-squares rigid fit (Horn's quaternion method): the pose (r, R) with R b_k + r closest to
// p_k, for f body points b and world points p (f x 3 each); always a proper rotation.
void rigid_fit(int f, const double* body, const double* points, double* position, double* rotation);

// Whether a solve with this status reports a pose (that of its first solution box).
inline bool reports_pose(Status s) { return s == Status::unique || s == Status::multiple || s == Status::undecided; }
// The pose a reference-point box stands for: the rigid fit of its middle (f x 3 points).
void box_pose(const FKModel& md, const Box& box, double* position, double* rotation);

// Per-cell half-widths of the box around a guess (cdprkit/fk/cell_bound.py, the same lookup): a
// grid over the guesses' centroids (mean of the f guessed reference points); a cell's bound, where
// it has one (not NaN), replaces the uniform bound when smaller.
struct CellBound {
    double lower[3] = {0, 0, 0}, upper[3] = {0, 0, 0};
    int shape[3] = {0, 0, 0};
    std::vector<double> bound;  // shape[0] * shape[1] * shape[2] cells, C order; NaN: none

    bool empty() const { return bound.empty(); }
    // The cell's half-width for a guess (f x 3), NaN when outside the grid or without its own.
    double lookup(int f, const double* guess) const;
};

// Room for any status reason, reserved once, so that no solve after the first allocates for one.
constexpr std::size_t reason_capacity = 256;

// Per-call data of a PoseSolver (Pinocchio's Data): the solver's workspace, its result and the
// network's scratch, reused from call to call so that a solve allocates nothing after the first.
struct PoseWorkspace {
    PoseWorkspace() {
        result.reason.reserve(reason_capacity);
        pose.reason.reserve(reason_capacity);
    }
    SolveWorkspace solve;
    SolveResult result;
    std::vector<double> network;
    PoseResult pose;  // solve_buffered's result
};

// out := a fresh result that keeps out's buffers (reason, residuals) for the next solve.
void reset_result(PoseResult& out);

class PoseSolver {
  public:
    // platform: m x 3 attachment points (for the residual); bound: 3f half-widths of the box around
    // a guess; workspace: the box the widening grows towards.
    PoseSolver(FKModel model, Network network, std::vector<double> platform, std::vector<double> bound,
               Box workspace, double widening = 4.0, CellBound cells = {});

    // The certified method for one length vector (m values). params: the first solve's (fast_proof
    // as given); the widening solves run without fast_proof, as in the batch path.
    // Without a workspace: the calling thread's own for this solver (thread-safe).
    PoseResult solve(const double* lengths, const SolverParams& params) const;
    PoseResult solve(const double* lengths, const SolverParams& params, PoseWorkspace& workspace) const;
    // Into out, whose buffers are reused: no allocation per call after the first (Bundle::solve).
    void solve(const double* lengths, const SolverParams& params, PoseWorkspace& workspace, PoseResult& out) const;
    // Into the calling thread's workspace for this solver: valid until that thread's next solve.
    const PoseResult& solve_buffered(const double* lengths, const SolverParams& params) const;
    // One solve on a given region, no widening (the tracker's first try).
    PoseResult solve_in(const double* lengths, const Box& region, const SolverParams& params) const;
    PoseResult solve_in(const double* lengths, const Box& region, const SolverParams& params,
                        PoseWorkspace& workspace) const;
    void solve_in(const double* lengths, const Box& region, const SolverParams& params, PoseWorkspace& workspace,
                  PoseResult& out) const;

    const FKModel& model() const { return model_; }
    const Box& workspace() const { return workspace_; }
    const std::vector<double>& bound() const { return bound_; }

  private:
    bool reject(const double* lengths, PoseResult& out) const;  // invalid_input: NaN, inf, < 0
    void solve_region(const double* lengths, const Box& region, const SolverParams& params, PoseWorkspace& ws,
                      PoseResult& out) const;
    PoseWorkspace& thread_workspace() const;  // this thread's workspace for this solver
    void finish(const double* lengths, PoseResult& out) const;  // pose, residual
    // The enclose path on a region (its middle is the guess), in place of solve_region; its
    // pose, residuals and worst cable are set here (finish leaves them).
    void enclose_region(const double* lengths, const Box& region, const SolverParams& params, PoseWorkspace& ws,
                        PoseResult& out) const;

    FKModel model_;
    Network network_;
    std::vector<double> platform_;
    std::vector<double> bound_;
    Box workspace_;
    double widening_;
    CellBound cells_;
    std::uint64_t id_;  // never reused: keys the threads' workspaces
};

class PoseTracker {  // cdprkit::Tracker (cdprkit.hpp) is the public wrapper
  public:
    // max_speed: bound of the platform's speed (m/s); max_angular_speed: of its angular speed (rad/s).
    // predict: centre the box on the predicted pose (exact lengths; false: the box the limits
    // allow around the last pose, as before, for comparison).
    PoseTracker(std::shared_ptr<const PoseSolver> solver, double max_speed, double max_angular_speed,
                bool predict = true);
    // Lengths at time t (seconds, non-decreasing between calls; going back starts afresh).
    PoseResult solve(const double* lengths, double t, const SolverParams& params);
    // Into out, whose buffers are reused (no allocation per call after the first).
    void solve(const double* lengths, double t, const SolverParams& params, PoseResult& out);
    void reset() { have_last_ = have_velocity_ = false; }
    const PoseSolver& solver() const { return *solver_; }
    // Tracked solves (exact lengths) that the one-box Krawczyk test decided, without the branch
    // and bound: how often the predicted box did its job.
    long at_once() const { return at_once_; }
    // Solves decided (unique) in the box around the previous pose, and the others (the network's
    // box: the first sample, limits exceeded, time going back, invalid lengths).
    long tracked() const { return tracked_; }
    long fallbacks() const { return fallbacks_; }

  private:
    void centre_on_prediction(Box& region, double dt) const;  // region := its cube around the prediction
    std::shared_ptr<const PoseSolver> solver_;
    PoseWorkspace workspace_;  // the tracker's own (a tracker is not shared between threads)
    PoseResult fallback_;      // the network's-box solve after the tracked box failed
    double max_speed_, max_angular_speed_;
    bool predict_;
    std::vector<double> reach_;  // per reference point: distance from the platform origin (metres)
    bool have_last_ = false;
    double last_t_ = 0.0;
    Box last_box_;               // enclosure of the last certified pose's reference points
    // Exact lengths: the reference points' velocity between the last two certified poses
    // (midpoints, m/s), to centre the searched box on the predicted pose. Only a guess: the box
    // holds the speed limits' box whatever it is.
    bool have_velocity_ = false;
    double velocity_[max_unknowns] = {};
    long at_once_ = 0, tracked_ = 0, fallbacks_ = 0;
};

}  // namespace cdprkit
