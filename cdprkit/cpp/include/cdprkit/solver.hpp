// Branch-and-bound forward kinematics over the reference-point box (paper, section 3.2), in the
// IBEX style: a Problem (model + targets), and strategy objects that the loop only calls through
// their interfaces: a Contractor (HC4 fix point + orientation filter + interval Newton), a Bisector,
// a Buffer (LIFO by default) and a Prover (existence and uniqueness by Krawczyk). BranchAndBound
// (start / next) feeds boxes from the buffer to them and hands proofs and undecided boxes to a
// SolutionSet; summarize() turns the solution set into a status. See docs/interval.md for what
// each status certifies.
#pragma once

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "cdprkit/contractors.hpp"
#include "cdprkit/fk_model.hpp"
#include "cdprkit/interval.hpp"
#include "cdprkit/status.hpp"

namespace cdprkit {

struct SolverParams {
    double accuracy = 1e-5;          // stop bisecting boxes narrower than this (metres, max width)
    double tolerance = 0.0;          // cable length tolerance (metres)
    double min_tolerance = 1e-10;    // tolerance actually used is max(tolerance, min_tolerance)
    double hc4_ratio = 0.25;         // HC4 is iterated while some variable shrinks by more than this
    int hc4_max_iter = 30;
    // Box widths below which interval Newton and the existence proof are tried, in units of the
    // platform size (the smallest distance between two reference points): the linearisation of
    // the pair equations is only good on boxes small compared with the platform.
    bool newton = true;
    double newton_size = 0.2;
    bool prove = true;
    double prove_size = 0.1;
    int newton_iterations = 12;      // point Newton iterations before a proof
    std::string bisector = "smear";  // "smear" (smear-sum-relative) or "widest"
    std::string buffer = "lifo";     // "lifo" (depth first) or "fifo" (breadth first)
    long max_boxes = 2000000;        // processed boxes before giving up (status undecided)
    double max_time_s = 60.0;        // wall time before giving up (status undecided)
    // Before branching: Newton from the region's middle (a network guess), then one Krawczyk test
    // on the whole region. When it proves, the region is decided in one box (the certified method).
    bool fast_proof = false;
    // Proven domains grown over wide boxes when the subsystem is injective there (Prover::widen): the
    // fast path's wide-box proof, and boxes next to a proof decided without bisecting them.
    bool widen = true;
    // fast_proof: start from the last such solve's square subsystem (the same workspace's) while its
    // Newton pivots stay within a factor 2 of those it had when chosen, else choose again: for
    // streams of nearby poses (the tracker). The results then depend on the solves before.
    bool reuse_rows = false;
    // fast_proof (unless reuse_rows): Newton first on the square subsystem chosen once per model, at
    // the home pose (identity rotation, origin at the anchors' centroid), while the first LU's pivot
    // ratio stays at least half what it was there; else the greedy choice at the start point. It
    // depends on the model only: the results depend on the input only.
    bool model_rows = true;
    // Instead of the branch and bound (length tolerance, noisy lengths): a witness pose and a linear
    // enclosure of every pose within the tolerance in the region grown by `growth` times the spread
    // the tolerance allows (|Z| times the target radii at the least-squares fit); statuses unique,
    // inconsistent or undecided, never a bisection (docs/interval.md).
    bool enclose = false;
    double growth = 1.5;
    // enclose: the contraction is repeated while it leaves less than this of the box's width sum.
    double enclose_ratio = 0.8;
    bool fit_only = false;  // enclose: only the least-squares pose (status undecided), for estimates
    // enclose: when the least-squares pose misses the tolerance, prove that no pose in the searched
    // box fits (status inconsistent; every square subset as a preconditioner), then try the minimax
    // pose if the proof fails. false: stop there, undecided: for the tracker's own box, which then
    // falls back to the network's box and reports that outcome (the proof in its own box would be
    // thrown away).
    bool prove_inconsistent = true;
    // enclose: contractions of parts of the enclosure when it touches the searched box, then 4 and
    // 16 times as many while it still does (0: no split).
    int enclose_splits = 4;
};

struct SolutionBox {
    Box box;              // enclosure of every solution in `domain` (reference-point coordinates)
    Box domain;           // proven: the box in which the solution is unique; undecided: = box
    bool proven = false;  // existence and uniqueness proven
    Interval position[3]; // enclosure of the platform position
};

struct SolveResult {
    Status status = Status::undecided;
    std::string reason;   // why a status is undecided / invalid_input, empty otherwise
    // Proven first. Every solution in the region lies in one of these boxes, whatever the status
    // (on limits, the unexplored part of the region is returned as undecided boxes).
    std::vector<SolutionBox> solutions;
    long boxes = 0;       // boxes taken from the buffer
    long proofs = 0;      // successful Krawczyk proofs (including rejected mirror/filtered ones)
    bool at_once = false; // decided by fast_proof's one-box test, without the branch and bound
    // Proven: for every exact length vector within the tolerance at most one pose lies in each
    // solution box (uniqueness domains, or injectivity of all equations on the enclosure).
    bool injective = false;
    std::vector<double> fit;  // enclose: the least-squares reference points (unproven), else empty
    Box searched;             // the box the status is about (the region, or the grown one; enclose: the pose box)
    Box pose_box;             // enclose: enclosure of every pose of S (position, XYZ angles), else empty
    double time_s = 0.0;  // measured inside the solver (steady_clock)
};

// ---- strategies ------------------------------------------------------------------------------------

class Bisector {
  public:
    virtual ~Bisector() = default;
    virtual int choose(const Box& x) = 0;  // variable to split
};

class WidestBisector : public Bisector {
  public:
    int choose(const Box& x) override;
};

// Smear-sum-relative (IBEX): the variable with the largest sum over equations of the relative
// impact |dg_e/dx_j| w(x_j) / sum_k |dg_e/dx_k| w(x_k).
class SmearBisector : public Bisector {
  public:
    explicit SmearBisector(const Problem& pb) : pb_(pb) {}
    int choose(const Box& x) override;

  private:
    const Problem& pb_;
};

// "smear" or "widest" (anything else is widest): the one place that reads the option string.
std::unique_ptr<Bisector> make_bisector(const std::string& name, const Problem& pb);

// The boxes waiting to be processed, in one vector that keeps its capacity between solves (the
// reserved pool of a SolveWorkspace): LIFO pops the back, FIFO advances a head index.
class Buffer {
  public:
    explicit Buffer(bool lifo) : lifo_(lifo) {}
    // "lifo" (depth first) or "fifo" (breadth first); anything else is LIFO.
    static Buffer named(const std::string& name) { return Buffer(name != "fifo"); }
    void push(const Box& b) { items_.push_back(b); }
    Box pop() {
        Box b;
        if (lifo_) {
            b = items_.back();
            items_.pop_back();
        } else {
            b = items_[head_++];
        }
        if (head_ == items_.size()) clear();
        return b;
    }
    bool empty() const { return head_ == items_.size(); }
    std::size_t size() const { return items_.size() - head_; }
    void clear() {
        items_.clear();
        head_ = 0;
    }
    void reserve(std::size_t n) { items_.reserve(n); }
    // The boxes still waiting, oldest first.
    std::vector<Box> remaining() const { return {items_.begin() + static_cast<long>(head_), items_.end()}; }

  private:
    bool lifo_;
    std::vector<Box> items_;
    std::size_t head_ = 0;  // FIFO: items before it are taken
};

// Outcome of one proof attempt.
struct Proof {
    enum Kind { failed, solution, empty, unknown } kind = failed;
    Box domain;   // Y: the subsystem has exactly one zero in Y for every target value
    Box box;      // E: encloses every solution of the full system in Y
    Box nominal;  // E0: encloses the subsystem zero for the nominal lengths
    // Parametric: for every target value of the subsystem `rows`, exactly one of its zeros lies in
    // `domain`; the domain can then be widened by injectivity alone (Prover::widen).
    bool parametric = false;
    Rows rows;
};

// Existence and uniqueness by Krawczyk with epsilon inflation around a point Newton iterate
// started at the middle of x. `region` is the search region (the Newton point must lie in it);
// no proof is attempted when the Newton point lies in one of the `known` domains.
class Prover {
  public:
    Prover(const Problem& pb, const SolverParams& params);
    Proof prove(const Box& x, const Box& region, const std::vector<Box>& known = {});
    // Proof around a given point (no Newton step); exposed for tests.
    Proof prove_at(const double* xt, double radius, const Box& region);
    // Proof on exactly the domain x (xt in x, no inflation): failed unless Krawczyk maps x into its
    // interior, i.e. unless the whole of x is a uniqueness domain.
    // rows: the square subsystem to use (chosen at xt when null); Y (with rows): its preconditioner,
    // an approximate inverse of the subsystem's Jacobian near xt (J(xt)^-1 computed here when null).
    Proof prove_domain(const double* xt, const Box& x, const Rows* rows = nullptr, const double* Y = nullptr);
    // Proofs on boxes around xt that hold x, 1.5x, 3x, ... the farthest distance from xt to x, up
    // to half the prove size: for a length tolerance whose poses spread beyond x. The first
    // solution wins; a box shown empty is returned unless a wider one holds a solution.
    Proof prove_around(const double* xt, const Box& x, const Rows* rows = nullptr, const double* Y = nullptr);
    // Point Newton iterations on a square subsystem (chosen at the start, returned in rows_used)
    // from x (n values, in place); false when they do not converge. Y (n x n, optional): the inverse
    // of the last iteration's Jacobian, a preconditioner for proofs around the result.
    bool newton(double* x, Rows* rows_used = nullptr, double* Y = nullptr);
    // newton, first on the model's subsystem (model_rows) when the option is on: the fast path's.
    bool newton_fast(double* x, Rows* rows_used, double* Y);
    // Whether `rows` is the model's subsystem (model_rows): the fast path then tries the greedy
    // choice at the Newton start too before anything wider, since one choice for the whole
    // workspace fails the one-box test where the local one may not.
    bool is_model_rows(const Rows& rows) const {
        return !model_rows_.empty() && rows.size() == model_rows_.size() &&
               std::equal(rows.begin(), rows.end(), model_rows_.begin());
    }
    // A parametric proof's domain grown to hull(domain, x) when its subsystem is injective there
    // (subsystem_injective): the zero it holds for every target value is then the only one of the
    // hull, so the hull is a uniqueness domain and S in it lies in the proof's box. False (p
    // unchanged) when the test fails or p is not parametric.
    bool widen(Proof& p, const Box& x) const;
    // The wide-box proof of a region whose Krawczyk test fails (off-centre Newton point, box wider
    // than a Krawczyk domain): Krawczyk on a small box around the Newton point xt (existence and
    // uniqueness there for every target value), then widened over `x` by injectivity. Failed when
    // either step fails; a proof that could not be widened is still returned (its domain is the
    // small box).
    Proof prove_wide(const double* xt, const Box& x, const Rows& rows);

  private:
    enum class NewtonEnd { converged, failed, poor_rows };
    void choose_model_rows();  // model_rows_ and model_quality_, at construction
    // Newton on the given rows from x (in place). min_quality: the first factorisation's pivot
    // ratio (min / max |U_ii|) below which it stops with poor_rows; quality (optional): that ratio.
    // With Y (the preconditioner out, n x n) the steps after the first are chord steps with the
    // first factorisation's inverse, which Y then is.
    NewtonEnd newton_on(const Rows& rows, double* x, double* Y, double min_quality, double* quality);
    // Newton on a kept subsystem (the model's, or the last solve's) while the first LU's pivot ratio
    // stays at least half `quality`, the ratio it had when chosen; false (x restored) otherwise.
    bool newton_kept(const Rows& kept, double quality, double* x, Rows* rows_used, double* Y);
    // narrow[rows] := g_rows at the weighted least-squares fit `fit` (n values) of all equations
    // (from start).
    bool least_squares_targets(const Rows& rows, const double* start, std::vector<Interval>& narrow, double* fit);
    // Existence when the least-squares targets miss (thin S: every length at the edge of its
    // tolerance): the minimax rigid pose from xt, when its reference points (enclosed) lie in the
    // domain and fit every equation; witness := that enclosure.
    bool rigid_witness(const double* xt, const Box& domain, Box& witness);
    // Enclosures and the existence test on a proven uniqueness domain; K = Krawczyk image of it.
    // parametric: K proved the subsystem's uniqueness for every target value (else injectivity of
    // all equations proved at most one pose per length vector, and existence is checked apart).
    // b (or null): K's constant term at xt, for a tight start of the refinement; at_xt (or null):
    // K's matrix around xt, which serves that start's Krawczyk test as well.
    Proof finish(const Rows& rows, const double* Y, const double* xt, const Box& domain, const Box& K,
                 bool parametric, const KrawczykConstant* b = nullptr, const KrawczykMatrix* at_xt = nullptr);
    const Problem& pb_;
    const SolverParams& params_;
    HC4 hc4_;
    FixPoint hc4_fix_;
    OrientationFilter orient_;
    double around_limit_ = 0.0;  // largest half-width prove_around tries
    // Per-equation scratch of finish (M values each), sized once: a proof allocates nothing.
    std::vector<Interval> narrow_;
    std::vector<double> weights_;
    std::vector<char> in_rows_;
    PoseCables cables_;          // for rigid_witness
    Rows last_rows_;             // reuse_rows: the last chosen subsystem, and its pivot ratio then
    double last_quality_ = 0.0;
    Rows model_rows_;            // model_rows: the subsystem chosen at the home pose (empty: none), its pivot ratio there
    double model_quality_ = 0.0;
};

// The enclose path (length tolerance): about S, the rigid poses u = (r, XYZ angles) in a searched
// pose box U whose cable equations all lie in their targets (lengths within eps_i). A weighted
// least-squares pose, or where it misses the minimax pose (minimax.hpp), is a witness when its
// interval-evaluated equations lie in the targets: then S is not empty. The enclosure is U contracted by linear (mean-value) forms of the cable equations
// around that pose, g(u) - g(u0) in J(Y)(u - u0), each preconditioned by a left inverse Z of
// J(u0) (least squares, and the inverses of the square subsets of 6 cables, whose intersection
// approaches the linearised S's own extent), and by the interval equations themselves, in turns:
// it holds all of S, and when it is empty S is (inconsistent). U is centred on the fit, holds the
// pose of the region's middle (the guess) and reaches `growth` times the spread that the tolerance
// allows (|Z| times the target radii) beyond it on every side; while the enclosure touches its
// boundary, the enclosure is split into parts contracted apart (their hull kept), and then U grows
// again (twice as much, up to three times).
class ToleranceProver {
  public:
    struct Outcome {
        enum Kind { witness, empty, unknown } kind = unknown;
        Box searched;                 // U (6 intervals: position, XYZ angles)
        Box pose;                     // enclosure of S in U (6 intervals), empty for `empty`
        Box box;                      // enclosure of the reference points of every pose in `pose`
        std::vector<double> fit;      // reference points of the witness, else of the least-squares pose
        bool injective = false;       // at most one pose in `pose` for every exact length vector
    };
    // pb: bound to its model; its targets are read by run (they may change between runs).
    ToleranceProver(const Problem& pb, const SolverParams& params);
    // The outcome stays in the prover until the next run: after the first run on a model, a run
    // allocates nothing (its scratch is sized for the model's cables at construction).
    const Outcome& run(const Box& region);
    // The last run's preconditioners (preconditioner_count() of 6 x m, row-major: least squares,
    // the best rows, then the square subsets where the inconsistency proof needed them) and its
    // least-squares pose (6 coordinates): for the tests.
    const std::vector<double>& preconditioners() const { return inverses_; }
    std::size_t preconditioner_count() const { return count_; }
    const double* fit_coordinates() const { return u_; }
    // Runs on consecutive samples of one trajectory (a tracker's): the best rows are sought among
    // the subsets that won the last run and a rotating share of the rest (stream_turns runs visit
    // every subset), not among all of them. Any left inverse makes a valid preconditioner: this
    // can only make an enclosure wider, and between samples a millisecond apart the winners
    // rarely change.
    void set_streaming(bool on) { streaming_ = on; }
    static constexpr int stream_turns = 8;

  private:
    // Weighted Gauss-Newton in pose coordinates, in place; scale: extra weights per cable (or null).
    bool fit_pose(double* u, const double* scale = nullptr) const;
    // Contract Y (pose box) by the linear forms around u0 and the equations; empty when S misses Y.
    // count: how many of the preconditioners to use.
    Box enclose(Box Y, const double* u0, std::size_t count, bool& injective) const;
    // The hull of the parts of Y that `enclose` does not empty, Y split breadth first (each part on
    // its widest coordinate in units of `unit`) with at most `budget` contractions in all; with U,
    // it stops after the first level whose hull lies in the interior of U.
    Box enclose_split(const Box& Y, const double* u0, std::size_t count, const double* unit, int budget,
                      const Box* U = nullptr) const;
    // Square-subset left inverses from the least-squares one (set first) and the projector onto
    // the left null space of J at the fit (null_projector, into scratch P).
    void null_projector();
    // C := the cables a subset leaves out, inv := (P_CC)^{-1}; false when the subset is singular.
    bool left_out(const int* rows, int* C, double* inv) const;
    void subset_row(int a, const int* C, const double* inv, double* y) const;  // row a of its left inverse
    // sum_i |y_a,i| rad_i for the six rows y_a of that left inverse, with subset_row's sums (the
    // same bits), all rows at once: the inner loops run over the six coordinates (scratch ZT holds
    // the least-squares left inverse transposed).
    void subset_scores(const int* C, const double* inv, const double* rad, double* score) const;
    void add_subset_preconditioners();  // every valid subset's, after LS and the best rows
    const Problem& pb_;
    const SolverParams& params_;
    PoseCables cables_;
    std::vector<double> weights_;             // 1 / target radius, per cable
    std::vector<double> inverses_;  // the preconditioners Z (6 x m each, one after the other), set at the fit
    std::size_t count_ = 0;         // how many
    double u_[6] = {};              // the least-squares pose of the last run
    bool streaming_ = false;
    int winners_[6] = {-1, -1, -1, -1, -1, -1};  // streaming: the subset behind each best row, -1: least squares
    bool have_winners_ = false;
    int turn_ = 0;  // streaming: the subsets s with s % stream_turns == turn_ are scored this run
    // Per-run data (Pinocchio's Data): m values, m x 6 Jacobians, the split's parts.
    struct Scratch {
        std::vector<Interval> gc, rhs, gw;
        std::vector<double> Jm, Jr, W, rm, rr, gd, Jd, WJ, P;
        std::vector<double> ZT;  // the least-squares left inverse transposed (m x 6), for subset_scores
        std::vector<midrad::Ball> gb, Jb;  // enclose: g and its Jacobian over the box, as balls
        std::vector<Box> parts;  // enclose_split's queue
        bool gc_at_fit = false;  // gc holds g at this run's fit (u0)
    };
    mutable Scratch scratch_;
    Outcome out_;
};

// certified's rule for a length tolerance: the enclose path (it fits the six pose coordinates, so
// robots with fewer cables keep the branch and bound). Python (fk/certified.py) and the C++
// library (Bundle) both ask this.
inline bool encloses(int cables, double tolerance) { return tolerance > 0.0 && cables >= 6; }

// The enclose path's figures at its pose (the witness, or the least-squares pose): per-cable
// residuals are l_i(pose) - l_i (kinematics.hpp). worst_cable names the cable that fits worst: the
// largest standardised residual |r_k| / sqrt(1 - h_kk), h the hat matrix of the length Jacobian
// (position, and a small rotation applied on the left). For one outlier cable that is the most
// likely one (r = (I - h) e_k times the error, and |P_jk| <= sqrt(P_jj P_kk)); the plain residual is
// not, since the fit moves towards the outlier. Where the Jacobian is rank deficient (a Cholesky
// pivot of J^T J below 1e-12 of its largest diagonal entry) it is the largest |r_k|. anchors and
// platform: m x 3; rotation row-major. No allocation.
int worst_cable(int m, const double* anchors, const double* platform, const double* position, const double* rotation,
                const double* residuals);

// ---- the search ------------------------------------------------------------------------------------

// What the search has found (the solution side of IBEX's solver): the domains whose solutions are
// accounted for (proofs, including domains shown to hold none), the solution boxes found in them,
// and the boxes at the accuracy that could be neither excluded nor proven.
class SolutionSet {
  public:
    explicit SolutionSet(Box searched) : searched_(std::move(searched)) {}
    // Empty again, about `searched` (the vectors keep their capacity for the next solve).
    void reset(const Box& searched) {
        searched_ = searched;
        domains_.clear();
        found_.clear();
        leaves_.clear();
        kept_.clear();
        ambiguous_ = false;
        proofs_ = 0;
    }
    // The box the statuses are about: the region, or a proven domain around it (the fast path).
    const Box& searched() const { return searched_; }
    void search(Box searched) { searched_ = std::move(searched); }
    // x lies inside a domain already accounted for: nothing in it is left to find.
    bool covers(const Box& x) const;
    // A proof's domain is accounted for; a solution in it is merged with the one it duplicates or
    // recorded (proven when it exists inside the searched box). Two distinct enclosures that
    // overlap make the result ambiguous.
    void accept(const Proof& p);
    // A box at the accuracy that could be neither excluded nor proven.
    void keep(Box leaf) { leaves_.push_back(std::move(leaf)); }
    // Grow an accepted parametric proof's domain over x (Prover::widen); true when x is then
    // covered. Tried on the proofs in the order they were accepted.
    bool widen(const Prover& prover, const Box& x);

    const std::vector<Box>& domains() const { return domains_; }
    const std::vector<SolutionBox>& found() const { return found_; }
    const std::vector<Box>& leaves() const { return leaves_; }
    bool ambiguous() const { return ambiguous_; }
    long proofs() const { return proofs_; }

  private:
    Box searched_;
    std::vector<Box> domains_;
    std::vector<SolutionBox> found_;
    std::vector<Box> leaves_;
    // The parametric proofs, for widen: the proof, its index in domains_, and in found_ (-1: none).
    struct Kept {
        Proof proof;
        std::size_t domain;
        long found;
    };
    std::vector<Kept> kept_;
    bool ambiguous_ = false;
    long proofs_ = 0;
};

struct Limits {
    long max_boxes = 2000000;
    double max_time_s = 60.0;
    std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();  // of the solve
};

// The loop: start(region) contracts the region and buffers it; each next() takes one box from
// the buffer, drops it when the solution set covers it, contracts it, tries the prover on small
// boxes, and bisects it or keeps it as undecided at the accuracy. next() returns false when the
// buffer is empty or a limit stopped the search (stop_reason() then says which).
class BranchAndBound {
  public:
    // prove_width: boxes at most this wide go to the prover (negative: never).
    BranchAndBound(Contractor& contractor, Bisector& bisector, Buffer& buffer, Prover& prover, SolutionSet& solutions,
                   double prove_width, double accuracy, Limits limits)
        : contractor_(contractor), bisector_(bisector), buffer_(buffer), prover_(prover), solutions_(solutions),
          prove_width_(prove_width), accuracy_(accuracy), limits_(limits) {}
    void start(const Box& region);
    // The same from the region already contracted (the fast path did it).
    void start_contracted(const Box& region, const Box& contracted);
    bool next();
    long boxes() const { return boxes_; }          // boxes taken from the buffer
    const std::string& stop_reason() const { return stop_reason_; }
    // The boxes still in the buffer (after a limit): unexplored, so possibly holding solutions.
    std::vector<Box> unexplored() const { return buffer_.remaining(); }

  private:
    Contractor& contractor_;
    Bisector& bisector_;
    Buffer& buffer_;
    Prover& prover_;
    SolutionSet& solutions_;
    double prove_width_, accuracy_;
    Limits limits_;
    Box region_;
    long boxes_ = 0;
    std::string stop_reason_;
    bool bisect_first_ = false;  // start_contracted: its box goes straight to the bisector
    void bisect(Box x);          // x's two halves onto the buffer
};

// The status of a finished search: every box of the solution set, proven first, then the undecided
// ones (leaves and unexplored boxes not covered by a proof, merged where they touch), with the
// position enclosures. stop_reason: why a limit stopped the search (empty if none did).
SolveResult summarize(const FKModel& md, const SolutionSet& solutions, std::vector<Box> unexplored,
                      const std::string& stop_reason);
// The same into `result` (its vectors keep their capacity); open: scratch for the undecided boxes.
void summarize(const FKModel& md, const SolutionSet& solutions, const std::vector<Box>& unexplored,
               const std::string& stop_reason, SolveResult& result, std::vector<Box>& open);

// ---- entry points ------------------------------------------------------------------------------------

// Box of reference points enclosing every pose of a position box and XYZ angle box (radians).
Box pose_region_box(const FKModel& md, const double* pos_lo, const double* pos_hi, const double* ang_lo,
                    const double* ang_hi, int split);

// What one solve needs besides its inputs, kept from solve to solve (Pinocchio's Data): the
// problem's targets, the strategy objects, the enclose path's ToleranceProver, the buffer (a
// reserved pool of boxes) and the solution set, built on the first solve and rebuilt only when the
// model or the options they read change. After the first solve a solve allocates nothing on the
// heap, with exact lengths or a tolerance, unless it needs more boxes or solutions than any before
// it, or gives a reason (undecided, invalid_input). One per thread: not shared between concurrent
// solves.
class SolveWorkspace {
  public:
    SolveWorkspace();
    ~SolveWorkspace();
    SolveWorkspace(SolveWorkspace&&) noexcept;
    SolveWorkspace& operator=(SolveWorkspace&&) noexcept;
    // For the consecutive samples of one trajectory (PoseTracker's): the enclose path carries its
    // choice of preconditioner rows from solve to solve (ToleranceProver::set_streaming).
    void set_streaming(bool on);
    struct Impl;

  private:
    friend void solve_interval(const FKModel&, const double*, const Box&, const SolverParams&, SolveWorkspace&,
                               SolveResult&);
    std::unique_ptr<Impl> impl_;
};

// Solve for lengths (m values) in the reference-point box `region` (3f intervals). Never throws on
// bad lengths or boxes: it returns status invalid_input with a reason.
SolveResult solve_interval(const FKModel& md, const double* lengths, const Box& region, const SolverParams& params);
// The same with a workspace kept by the caller, into `out` (whose vectors keep their capacity).
void solve_interval(const FKModel& md, const double* lengths, const Box& region, const SolverParams& params,
                    SolveWorkspace& workspace, SolveResult& out);

// Many solves: lengths (count x m), regions (count boxes, or one box shared by all); results in
// input order. threads <= 0 uses the hardware concurrency.
std::vector<SolveResult> solve_interval_batch(const FKModel& md, const double* lengths, std::size_t count,
                                              const std::vector<Box>& regions, const SolverParams& params,
                                              int threads);

}  // namespace cdprkit
