// cdprkit for C++ controllers: load a solver bundle, solve one pose at a time, track a trajectory.
//
//   #include <cdprkit/cdprkit.hpp>
//   cdprkit::Bundle bundle = cdprkit::Bundle::load("bundles/ipanema3");   // throws cdprkit::Error
//   cdprkit::Result result;
//   bundle.solve(lengths, result);   // lengths: bundle.num_cables() values, metres
//   if (result.status == cdprkit::Status::unique) use(result.position, result.rotation);
//
// Noisy lengths (real encoders): load with a length tolerance, Bundle::load(path, {0.004}); then
// unique means some pose fits every length within it and all that fit lie in the enclosure, and
// inconsistent (a slipped cable, an outlier) comes with the unproven least-squares pose and the
// cable that fits worst (docs/interval.md, the enclose path).
//
// The certified method of Python's bundle.solve, in the same compiled code, so both give the same
// status and pose. Link the CMake target cdprkit::cdprkit (find_package(cdprkit CONFIG REQUIRED);
// Python's cdprkit.cmake_dir() is the folder to put on CMAKE_PREFIX_PATH). This header is the whole
// API: the solver's own headers stay inside the compiled library, which is built with the IEEE
// settings its interval arithmetic needs (no fast-math, no FMA contraction) whatever the
// controller's flags are. docs/user-guide.md, "From a C++ controller".
#pragma once

#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include "cdprkit/status.hpp"

namespace cdprkit {

// A bundle that cannot be used: the message names the file and the problem, word for word as
// Python's cdprkit.BundleError does.
class Error : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

// One solved pose. The fields without a pose (status none, invalid_input) are NaN; with a
// tolerance, inconsistent has the least-squares pose (unproven) and a NaN enclosure.
struct Result {
    Status status = Status::invalid_input;
    double position[3];       // platform position, metres
    double rotation[9];       // platform rotation, row-major: world = rotation * body + position
    double position_min[3];   // certified enclosure of the position (interval solver)
    double position_max[3];
    double time_s = 0.0;          // the whole solve of this pose (network, solves, rigid fit), measured inside the library
    double network_time_s = 0.0;  // the network's share
    double max_residual = 0.0;    // largest |l_i(pose) - l_i| over the cables, metres
    long boxes = 0;               // boxes the branch and bound processed (1 on the enclose path)
    bool has_pose = false;        // position and rotation are set (and the enclosure, unless NaN)
    bool tracked = false;         // Tracker: decided in the box around the previous pose
    // Proven too: at most one pose of the enclosure for every exact length vector within the
    // tolerance (a separate flag: unique does not need it).
    bool injective = false;
    // With a tolerance (the enclose path): the cable that fits worst at the reported pose, 0-based
    // (largest standardised residual; for inconsistent, the likely broken encoder); -1 without.
    int worst_cable = -1;
    std::string reason;           // why undecided / invalid_input; empty otherwise
};

// How the certified method solves (Bundle::load).
struct Options {
    // Every measured length may be off by up to this (metres, finite, >= 0); unset: the robot's
    // cable_length_tolerance. > 0 on a robot with at least 6 cables: the enclose path
    // (docs/interval.md), statuses unique, inconsistent or undecided, never a bisection.
    std::optional<double> tolerance;
};

inline bool certifies(Status s) { return status_info(s).certifies; }

class Tracker;
namespace detail {
struct BundleData;
struct TrackerData;
}  // namespace detail

class Bundle {
  public:
    // Reads a bundle folder written by `cdprkit train`: checks the manifest, the format version and
    // the sha256 of every listed file, then builds the network and the solver. Throws Error (also
    // for a tolerance that is negative or not finite).
    static Bundle load(const std::string& path, const Options& options = {});

    // The certified method for one length vector (num_cables() values): network guess, calibrated
    // box, certified solve, widening x4 towards the workspace while the box holds no pose; with a
    // tolerance, the enclose path in the box around the guess. Thread-safe (const). Lengths that
    // are NaN, infinite or negative give invalid_input.
    void solve(const double* lengths, Result& out) const;

    // A streaming solver from the previous certified pose (Python's bundle.tracker): max_speed in
    // m/s, max_angular_speed in rad/s. It shares the bundle's solver; one tracker per thread.
    Tracker tracker(double max_speed, double max_angular_speed) const;

    int num_cables() const;
    double tolerance() const;  // the length tolerance solve and the trackers use (metres)
    int reference_points() const;
    const std::string& name() const;  // the robot's name
    const std::string& path() const;  // the folder it was loaded from

  private:
    explicit Bundle(std::shared_ptr<const detail::BundleData> data) : data_(std::move(data)) {}
    std::shared_ptr<const detail::BundleData> data_;
};

class Tracker {
  public:
    Tracker(Tracker&&) noexcept;
    Tracker& operator=(Tracker&&) noexcept;
    ~Tracker();

    // Lengths at time t (seconds, non-decreasing; going back starts afresh from the network). The
    // box around the previous unique pose is sized from the elapsed time and the speed limits
    // (exact lengths: the box searched is the smallest one centred on the predicted pose that
    // holds it, docs/solvers.md); where it does not give unique, the solve falls back to Bundle::solve, so the certificate is
    // never weaker than the certified method's. With a tolerance the enclose path runs from the
    // middle of that box instead of the network's guess.
    void solve(const double* lengths, double t, Result& out);
    // Forget the previous pose: the next solve starts from the network's guess.
    void reset();

  private:
    friend class Bundle;
    explicit Tracker(std::unique_ptr<detail::TrackerData> data);
    std::unique_ptr<detail::TrackerData> data_;
};

// hex sha256 of a file, as Python's hashlib gives it (the bundle checksums). Throws Error.
std::string file_sha256(const std::string& path);

}  // namespace cdprkit
