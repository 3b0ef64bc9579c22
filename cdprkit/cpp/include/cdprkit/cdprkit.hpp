// cdprkit for C++ controllers: load a solver bundle, solve one pose at a time, track a trajectory.
//
//   #include <cdprkit/cdprkit.hpp>
//   cdprkit::Bundle bundle = cdprkit::Bundle::load("bundles/ipanema3");   // throws cdprkit::Error
//   cdprkit::Result result;
//   bundle.solve(lengths, result);   // lengths: bundle.num_cables() values, metres
//   if (result.status == cdprkit::Status::unique) use(result.position, result.rotation);
//
// The certified method of Python's bundle.solve, in the same compiled code, so both give the same
// status and pose. Link the CMake target cdprkit::cdprkit (find_package(cdprkit CONFIG REQUIRED);
// Python's cdprkit.cmake_dir() is the folder to put on CMAKE_PREFIX_PATH). This header is the whole
// API: the solver's own headers stay inside the compiled library, which is built with the IEEE
// settings its interval arithmetic needs (no fast-math, no FMA contraction) whatever the
// controller's flags are. docs/user-guide.md, "From a C++ controller".
#pragma once

#include <memory>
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

// One solved pose. The fields without a pose (status none, invalid_input) are NaN.
struct Result {
    Status status = Status::invalid_input;
    double position[3];       // platform position, metres
    double rotation[9];       // platform rotation, row-major: world = rotation * body + position
    double position_min[3];   // certified enclosure of the position (interval solver)
    double position_max[3];
    double time_s = 0.0;          // network + every solve of this pose, measured inside the library
    double network_time_s = 0.0;  // the network's share
    double max_residual = 0.0;    // largest |l_i(pose) - l_i| over the cables, metres
    long boxes = 0;               // boxes the branch and bound processed
    bool has_pose = false;        // position, rotation and the enclosure are set
    bool tracked = false;         // Tracker: decided in the box around the previous pose
    std::string reason;           // why undecided / invalid_input; empty otherwise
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
    // the sha256 of every listed file, then builds the network and the solver. Throws Error.
    static Bundle load(const std::string& path);

    // The certified method for one length vector (num_cables() values): network guess, calibrated
    // box, certified solve, widening x4 towards the workspace while the box holds no pose.
    // Thread-safe (const). Lengths that are NaN, infinite or negative give invalid_input.
    void solve(const double* lengths, Result& out) const;

    // A streaming solver from the previous certified pose (Python's bundle.tracker): max_speed in
    // m/s, max_angular_speed in rad/s. It shares the bundle's solver; one tracker per thread.
    Tracker tracker(double max_speed, double max_angular_speed) const;

    int num_cables() const;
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
    // box around the previous unique pose is sized from the elapsed time and the speed limits;
    // where it does not give unique, the solve falls back to Bundle::solve, so the certificate is
    // never weaker than the certified method's.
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
