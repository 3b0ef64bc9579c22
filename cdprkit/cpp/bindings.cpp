// Python bindings of the compiled core. Private module: the public API is re-exported by cdprkit.
// Test-only hooks live in the submodule cdprkit._core._testing (bindings_testing.cpp).
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include <nanobind/stl/optional.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <mutex>
#include <optional>
#include <tuple>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

// The NumPy C API, for the one-pose results' small arrays (numpy_copy below). Built against NumPy 2
// (a build requirement), the module runs with NumPy 1.23 and later.
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#define NPY_TARGET_VERSION NPY_1_23_API_VERSION
#include <numpy/arrayobject.h>

#include "bindings_common.hpp"
#include "cdprkit/fk_model.hpp"
#include "cdprkit/interval.hpp"
#include "cdprkit/kinematics.hpp"
#include "cdprkit/network.hpp"
#include "cdprkit/pose_solver.hpp"
#include "cdprkit/solver.hpp"
#include "cdprkit/status.hpp"

namespace nb = nanobind;
using namespace cdprkit::bindings;
using cdprkit::Box;
using cdprkit::FKModel;
using cdprkit::SolverParams;

namespace {

using Output = nb::ndarray<nb::numpy, double, nb::ndim<2>>;
using Flat = nb::ndarray<const double, nb::c_contig, nb::device::cpu>;
using Indices = nb::ndarray<const std::int64_t, nb::ndim<1>, nb::c_contig, nb::device::cpu>;

Output inverse_kinematics(Matrix anchors, Matrix platform, Matrix positions, Tensor3 rotations) {
    const std::size_t m = anchors.shape(0), n = positions.shape(0);
    if (anchors.shape(1) != 3 || platform.shape(0) != m || platform.shape(1) != 3)
        throw std::invalid_argument("anchors and platform points must both be (m, 3)");
    if (positions.shape(1) != 3 || rotations.shape(0) != n || rotations.shape(1) != 3 || rotations.shape(2) != 3)
        throw std::invalid_argument("positions must be (n, 3) and rotations (n, 3, 3)");
    double* out = new double[n * m];
    nb::capsule owner(out, [](void* p) noexcept { delete[] static_cast<double*>(p); });
    {
        nb::gil_scoped_release release;
        cdprkit::inverse_kinematics(anchors.data(), platform.data(), m, positions.data(), rotations.data(), n, out);
    }
    return Output(out, {n, m}, owner);
}

// The enclose path's worst cable (solver.hpp) of n poses: residuals (n, m) at positions (n, 3) and
// rotations (n, 3, 3); int64 (n,), -1 where every residual is NaN.
nb::ndarray<nb::numpy, std::int64_t, nb::ndim<1>> worst_cables(Matrix anchors, Matrix platform, Matrix positions,
                                                              Tensor3 rotations, Matrix residuals) {
    const std::size_t m = anchors.shape(0), n = positions.shape(0);
    if (anchors.shape(1) != 3 || platform.shape(0) != m || platform.shape(1) != 3)
        throw std::invalid_argument("anchors and platform points must both be (m, 3)");
    if (positions.shape(1) != 3 || rotations.shape(0) != n || rotations.shape(1) != 3 || rotations.shape(2) != 3 ||
        residuals.shape(0) != n || residuals.shape(1) != m)
        throw std::invalid_argument("positions must be (n, 3), rotations (n, 3, 3) and residuals (n, m)");
    auto* out = new std::int64_t[n ? n : 1];
    nb::capsule owner(out, [](void* p) noexcept { delete[] static_cast<std::int64_t*>(p); });
    for (std::size_t k = 0; k < n; ++k)
        out[k] = cdprkit::worst_cable(static_cast<int>(m), anchors.data(), platform.data(), positions.data() + 3 * k,
                                      rotations.data() + 9 * k, residuals.data() + m * k);
    return nb::ndarray<nb::numpy, std::int64_t, nb::ndim<1>>(out, {n}, owner);
}

// ---- statuses: names, meanings and the certifying set, all from status_table --------------------

void bind_statuses(nb::module_& mod) {
    nb::enum_<cdprkit::Status> e(mod, "Status", "Solve status (cdprkit/cpp/include/cdprkit/status.hpp).");
    nb::list names, certifying;
    nb::dict meanings;
    for (const cdprkit::StatusInfo& s : cdprkit::status_table) {
        e.value(s.name, s.status, s.meaning);
        names.append(s.name);
        meanings[s.name] = s.meaning;
        if (s.certifies) certifying.append(s.name);
    }
    mod.attr("STATUS_NAMES") = nb::tuple(names);             // index = status code
    mod.attr("CERTIFYING_STATUSES") = nb::tuple(certifying);  // proven statements about the region
    mod.attr("STATUS_MEANINGS") = meanings;
}

// ---- solver options: each field bound once; FIELDS lists them for Python's option checks --------

template <class T>
void field(nb::class_<SolverParams>& cls, nb::list& names, const char* name, T SolverParams::*member,
           const char* doc) {
    cls.def_rw(name, member, doc);
    names.append(name);
}

void choice(nb::class_<SolverParams>& cls, nb::list& names, const char* name, std::string SolverParams::*member,
            std::vector<std::string> allowed, const char* doc) {
    cls.def_prop_rw(
        name, [member](const SolverParams& p) { return p.*member; },
        [member, allowed, name](SolverParams& p, const std::string& value) {
            for (const std::string& a : allowed)
                if (a == value) {
                    p.*member = value;
                    return;
                }
            std::string list;
            for (const std::string& a : allowed) list += (list.empty() ? "'" : " or '") + a + "'";
            throw std::invalid_argument(std::string(name) + " must be " + list + ", got '" + value + "'");
        },
        doc);
    names.append(name);
}

void bind_solver_params(nb::module_& mod) {
    nb::class_<SolverParams> cls(mod, "SolverParams",
                                 "Options of the branch and bound (cdprkit/solver.hpp; docs/interval.md, Options).");
    cls.def(nb::init<>());
    nb::list names;
    field(cls, names, "accuracy", &SolverParams::accuracy, "boxes narrower than this are not bisected (m)");
    field(cls, names, "tolerance", &SolverParams::tolerance, "cable length tolerance (m)");
    field(cls, names, "min_tolerance", &SolverParams::min_tolerance, "floor of the tolerance (m)");
    field(cls, names, "hc4_ratio", &SolverParams::hc4_ratio, "HC4 repeats while a variable shrinks by more");
    field(cls, names, "hc4_max_iter", &SolverParams::hc4_max_iter, "HC4 fix point iteration limit");
    field(cls, names, "newton", &SolverParams::newton, "interval Newton on small boxes");
    field(cls, names, "newton_size", &SolverParams::newton_size, "interval Newton below this x platform size");
    field(cls, names, "prove", &SolverParams::prove, "existence and uniqueness proofs on small boxes");
    field(cls, names, "prove_size", &SolverParams::prove_size, "proofs below this x platform size");
    field(cls, names, "newton_iterations", &SolverParams::newton_iterations, "point Newton steps before a proof");
    choice(cls, names, "bisector", &SolverParams::bisector, {"smear", "widest"}, "'smear' or 'widest'");
    choice(cls, names, "buffer", &SolverParams::buffer, {"lifo", "fifo"}, "'lifo' (depth first) or 'fifo'");
    field(cls, names, "max_boxes", &SolverParams::max_boxes, "boxes before giving up (undecided)");
    field(cls, names, "max_time_s", &SolverParams::max_time_s, "wall time before giving up (undecided)");
    field(cls, names, "fast_proof", &SolverParams::fast_proof, "Newton from the middle and one Krawczyk test first");
    field(cls, names, "widen", &SolverParams::widen,
          "proven domains grown over wide boxes by injectivity (an H-matrix test), instead of bisecting");
    field(cls, names, "reuse_rows", &SolverParams::reuse_rows, "fast proof: the last solve's square subsystem while it stays well conditioned");
    field(cls, names, "model_rows", &SolverParams::model_rows,
          "fast proof: the square subsystem chosen once per model (home pose) while it stays well conditioned");
    field(cls, names, "enclose", &SolverParams::enclose, "length tolerance: witness and enclosure, no branching");
    field(cls, names, "growth", &SolverParams::growth, "enclose: pose box reach beyond the fit, in spreads");
    field(cls, names, "enclose_ratio", &SolverParams::enclose_ratio, "enclose: contract again below this fraction");
    field(cls, names, "enclose_splits", &SolverParams::enclose_splits,
          "enclose: parts of the enclosure contracted apart when it touches the searched box (0: none)");
    field(cls, names, "fit_only", &SolverParams::fit_only, "enclose: only the least-squares pose");
    field(cls, names, "prove_inconsistent", &SolverParams::prove_inconsistent,
          "enclose: without a witness, prove that no pose fits (else stop: undecided)");
    cls.attr("FIELDS") = nb::tuple(names);
    cls.def("__repr__", [](nb::handle self) {
        std::string out = "SolverParams(";
        bool first = true;
        for (nb::handle name : self.type().attr("FIELDS")) {
            out += (first ? "" : ", ") + nb::cast<std::string>(name) + "=" +
                   nb::cast<std::string>(nb::repr(self.attr(name)));
            first = false;
        }
        return out + ")";
    });
}

// ---- the guess network ----------------------------------------------------------------------------

std::vector<double> flat(const Flat& a) { return std::vector<double>(a.data(), a.data() + a.size()); }

// arrays: the network's float64 arrays by their safetensors names (cdprkit/nn.py, weight_names);
// monomials: (parent, last) per level of the skip term's monomials (nn.py, _monomial_steps).
cdprkit::Network make_network(int inputs, int outputs, int groups, bool squared, const std::string& activation,
                              std::vector<int> widths, const nb::dict& arrays,
                              const std::vector<std::pair<Indices, Indices>>& monomials) {
    auto array = [&](const std::string& name) {
        if (!arrays.contains(name.c_str())) throw std::invalid_argument("network array '" + name + "' is missing");
        return flat(nb::cast<Flat>(arrays[name.c_str()]));
    };
    cdprkit::Network net;
    net.inputs = inputs;
    net.outputs = outputs;
    net.groups = groups;
    net.squared = squared;
    net.activation = cdprkit::Network::activation_named(activation);
    net.widths = std::move(widths);
    for (std::size_t j = 0; j + 1 < net.widths.size(); ++j) {
        net.weights.push_back(array("layers." + std::to_string(j) + ".weight"));
        net.biases.push_back(array("layers." + std::to_string(j) + ".bias"));
    }
    net.low = array("input.low");
    net.high = array("input.high");
    net.mean = array("output.mean");
    net.std = array("output.std");
    int columns = inputs + 1;  // level 1: [1, x]
    for (const auto& [parent, last] : monomials) {
        if (parent.size() != last.size()) throw std::invalid_argument("monomial tables do not match");
        std::vector<int> p(parent.size()), q(last.size());
        for (std::size_t c = 0; c < p.size(); ++c) {
            p[c] = static_cast<int>(parent.data()[c]);
            q[c] = static_cast<int>(last.data()[c]);
            if (p[c] < 0 || p[c] >= columns || q[c] < 0 || q[c] > inputs)
                throw std::invalid_argument("monomial table index out of range");
        }
        columns = static_cast<int>(p.size());
        net.parent.push_back(std::move(p));
        net.last.push_back(std::move(q));
    }
    if (arrays.contains("skip.weight")) {
        net.skip = array("skip.weight");
        net.residual_scale = array("residual.scale");
    }
    net.check();
    return net;
}

void bind_network(nb::module_& mod) {
    nb::class_<cdprkit::Network>(mod, "Network", "Compiled forward pass of a guess network (see cdprkit.nn).")
        .def(
            "__init__",
            [](cdprkit::Network* self, int inputs, int outputs, int groups, bool squared, const std::string& activation,
               std::vector<int> widths, const nb::dict& arrays, std::vector<std::pair<Indices, Indices>> monomials) {
                new (self) cdprkit::Network(
                    make_network(inputs, outputs, groups, squared, activation, std::move(widths), arrays, monomials));
            },
            nb::kw_only(), nb::arg("inputs"), nb::arg("outputs"), nb::arg("groups"), nb::arg("squared"),
            nb::arg("activation"), nb::arg("widths"), nb::arg("arrays"),
            nb::arg("monomials") = std::vector<std::pair<Indices, Indices>>(),
            "arrays: float64 arrays by their bundle names (layers.J.weight, layers.J.bias, input.low, input.high, "
            "output.mean, output.std, and skip.weight, residual.scale for a skip term); monomials: (parent, last) "
            "int64 tables per monomial level of the skip term.")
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

}

// ---- the interval model and its solves ------------------------------------------------------------

nb::dict result_dict(const cdprkit::SolveResult& r) {
    nb::dict d;
    d["status"] = std::string(cdprkit::status_name(r.status));
    d["reason"] = r.reason;
    d["boxes"] = r.boxes;
    d["proofs"] = r.proofs;
    d["time_s"] = r.time_s;
    d["injective"] = r.injective;
    if (!r.fit.empty()) d["fit"] = make_array(r.fit, {r.fit.size()});
    d["searched"] = box_array(r.searched);
    if (!r.pose_box.empty()) d["pose_box"] = box_array(r.pose_box);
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

void bind_model(nb::module_& mod) {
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
        .def("pose_region_box",
             [](const FKModel& md, Vector pos_lo, Vector pos_hi, Vector ang_lo, Vector ang_hi, int split) {
                 for (const Vector* v : {&pos_lo, &pos_hi, &ang_lo, &ang_hi})
                     if (v->shape(0) != 3) throw std::invalid_argument("position and angle bounds must have 3 values");
                 return box_array(cdprkit::pose_region_box(md, pos_lo.data(), pos_hi.data(), ang_lo.data(),
                                                           ang_hi.data(), split));
             },
             nb::arg("position_min"), nb::arg("position_max"), nb::arg("angles_min"), nb::arg("angles_max"),
             nb::arg("split") = 4, "Box (3f, 2) of reference points enclosing a pose region (angles in radians).")
        .def("solve",
             [](const FKModel& md, Vector lengths, Matrix region, const SolverParams& params) {
                 check_lengths(md, lengths);
                 Box x = box_argument(region, md.n, "region");
                 cdprkit::SolveResult r;
                 const SolverParams p = params;  // a copy: the Python object may change while the GIL is free
                 {
                     nb::gil_scoped_release release;
                     r = cdprkit::solve_interval(md, lengths.data(), x, p);
                 }
                 return result_dict(r);
             },
             nb::arg("lengths"), nb::arg("region"), nb::arg("params"),
             "Branch-and-bound solve over a reference-point box (3f, 2); returns a dict.")
        .def("solve_batch",
             [](const FKModel& md, Matrix lengths, AnyArray regions, const SolverParams& params, int threads) {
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
                 std::vector<cdprkit::SolveResult> rs;
                 const SolverParams p = params;  // a copy: the Python object may change while the GIL is free
                 {
                     nb::gil_scoped_release release;
                     rs = cdprkit::solve_interval_batch(md, lengths.data(), count, boxes, p, threads);
                 }
                 nb::list out;
                 for (const auto& r : rs) out.append(result_dict(r));
                 return out;
             },
             nb::arg("lengths"), nb::arg("regions"), nb::arg("params"), nb::arg("threads") = 1,
             "Solve many length vectors (N, m) over one region (3f, 2) or one per sample (N, 3f, 2), "
             "with the GIL released and `threads` worker threads; results in input order.")
        .def("solve_batch_arrays",
             [](const FKModel& md, Matrix lengths, Tensor3 regions, const SolverParams& params, int threads) {
                 const std::size_t count = lengths.shape(0), n = md.n;
                 if (lengths.shape(1) != static_cast<std::size_t>(md.m)) throw std::invalid_argument("lengths must be (N, m)");
                 if (regions.shape(0) != count || regions.shape(1) != n || regions.shape(2) != 2)
                     throw std::invalid_argument("regions must be (N, 3f, 2)");
                 std::vector<Box> boxes(count);
                 for (std::size_t i = 0; i < count; ++i) boxes[i] = array_box(regions.data() + i * 2 * n, n);
                 std::vector<cdprkit::SolveResult> rs;
                 const SolverParams p = params;  // a copy: the Python object may change while the GIL is free
                 {
                     nb::gil_scoped_release release;
                     rs = cdprkit::solve_interval_batch(md, lengths.data(), count, boxes, p, threads);
                 }
                 // From here on the time is the results' handling, charged to the poses (post_s) as
                 // Python charges its own share.
                 const auto post = std::chrono::steady_clock::now();
                 std::vector<double> status(count), nboxes(count), time_s(count), nsol(count), box(count * n * 2, NAN),
                     position(count * 6, NAN), injective(count), fit(count * n, NAN), pose_box(count * 12, NAN),
                     pose_position(count * 3, NAN), pose_rotation(count * 9, NAN);
                 nb::list reasons;
                 for (std::size_t i = 0; i < count; ++i) {
                     const cdprkit::SolveResult& r = rs[i];
                     status[i] = static_cast<double>(r.status);
                     nboxes[i] = static_cast<double>(r.boxes);
                     time_s[i] = r.time_s;
                     nsol[i] = static_cast<double>(r.solutions.size());
                     reasons.append(r.reason);
                     injective[i] = r.injective ? 1.0 : 0.0;
                     for (std::size_t j = 0; j < r.fit.size() && j < n; ++j) fit[i * n + j] = r.fit[j];
                     if (r.pose_box.size() == 6 && !cdprkit::is_empty(r.pose_box))
                         for (int j = 0; j < 6; ++j) {
                             pose_box[i * 12 + 2 * j] = r.pose_box[j].lo;
                             pose_box[i * 12 + 2 * j + 1] = r.pose_box[j].hi;
                         }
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
                     if (cdprkit::reports_pose(r.status))  // as the one-pose path reports it
                         cdprkit::box_pose(md, s.box, &pose_position[3 * i], &pose_rotation[9 * i]);
                 }
                 nb::dict d;
                 d["status"] = make_array(status, {count});
                 d["boxes"] = make_array(nboxes, {count});
                 d["time_s"] = make_array(time_s, {count});
                 d["solutions"] = make_array(nsol, {count});
                 d["box"] = make_array(box, {count, n, 2});
                 d["position"] = make_array(position, {count, 3, 2});
                 d["reason"] = reasons;
                 d["injective"] = make_array(injective, {count});
                 d["fit"] = make_array(fit, {count, n});
                 d["pose_box"] = make_array(pose_box, {count, 6, 2});
                 d["pose_position"] = make_array(pose_position, {count, 3});
                 d["pose_rotation"] = make_array(pose_rotation, {count, 3, 3});
                 d["post_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - post).count();
                 return d;
             },
             nb::arg("lengths"), nb::arg("regions"), nb::arg("params"), nb::arg("threads") = 1,
             "solve_batch with array results: status codes (index into STATUS_NAMES), boxes, time_s, the "
             "number of solution boxes, the first solution box (N, 3f, 2) and its position enclosure "
             "(N, 3, 2) (NaN without one), the reasons (list of str); enclose: injective (N,), the fit's "
             "reference points (N, 3f) and the pose enclosure (N, 6, 2) (NaN without); pose_position (N, 3) and "
             "pose_rotation (N, 3, 3): the rigid fit of the first solution box's middle where the status reports a "
             "pose (unique, multiple, undecided; NaN elsewhere); post_s: seconds spent making these results.");
}

// ---- one pose at a time (pose_solver.hpp) -----------------------------------------------------------

// A new float64 array of `shape` holding a copy of `values`, made with the NumPy C API. A
// nanobind-exported array goes through numpy.asarray and the buffer protocol, several times
// slower: with the three to five arrays of a one-pose result that was most of the call's cost
// outside the solver.
nb::object numpy_copy(const double* values, std::initializer_list<npy_intp> shape) {
    PyObject* a = PyArray_SimpleNew(static_cast<int>(shape.size()), const_cast<npy_intp*>(shape.begin()), NPY_DOUBLE);
    if (!a) throw nb::python_error();
    std::memcpy(PyArray_DATA(reinterpret_cast<PyArrayObject*>(a)), values,
                PyArray_NBYTES(reinterpret_cast<PyArrayObject*>(a)));
    return nb::steal(a);
}

// The Python class the one-pose calls return (cdprkit.fk.results.Result, a frozen dataclass),
// registered once by cdprkit/fk/pose_solver.py (set_result_type).
nb::object& result_type() {
    static nb::object* type = new nb::object();  // never destroyed: it may outlive the interpreter's teardown
    return *type;
}

// A Result whose __dict__ is `state` (every field, by name): what Result.from_state does in
// Python, without its frame and calls (object.__new__, then the dict set as object.__setattr__
// would, past the frozen dataclass's __setattr__).
nb::object result_of(nb::dict state) {
    const nb::object& type = result_type();
    if (!type.is_valid()) throw std::runtime_error("cdprkit._core: no result type registered (set_result_type)");
    static nb::object no_args = nb::tuple();
    PyTypeObject* cls = reinterpret_cast<PyTypeObject*>(type.ptr());
    nb::object result = nb::steal(PyBaseObject_Type.tp_new(cls, no_args.ptr(), nullptr));
    if (!result.is_valid() || PyObject_GenericSetDict(result.ptr(), state.ptr(), nullptr) != 0) throw nb::python_error();
    return result;
}

// Every field of Python's Result (cdprkit/fk/results.py), by name, for one pose: result_of makes
// the Result from this dict as it is, without small-array or keyword work. The
// enclose path's pose without an enclosure (inconsistent: the least-squares pose, unproven) comes
// with a NaN position_box, as solve_many gives it; its residuals, worst cable and angle box are
// None on the exact-lengths path.
nb::dict pose_state(const cdprkit::PoseResult& r, double tolerance) {
    enum { status, method, position, rotation, position_box, boxes, iterations, time_s, max_residual, reason,
           solutions, proofs, region, residuals, worst_cable, angle_box, injective, tolerance_, count };
    static const char* const names[count] = {
        "status", "method", "position", "rotation", "position_box", "boxes", "iterations", "time_s", "max_residual",
        "reason", "solutions", "proofs", "region", "residuals", "worst_cable", "angle_box", "injective", "tolerance"};
    static PyObject* keys[count] = {};  // interned once, kept for the process
    if (!keys[0])
        for (int i = 0; i < count; ++i) keys[i] = PyUnicode_InternFromString(names[i]);
    static nb::object certified = nb::str("certified"), empty = nb::tuple();
    nb::object values[count];
    for (nb::object& v : values) v = nb::none();
    const double nan = std::nan("");
    values[status] = nb::str(cdprkit::status_name(r.status));
    values[method] = certified;
    if (r.has_pose || r.has_fit) {
        values[position] = numpy_copy(r.position, {3});
        values[rotation] = numpy_copy(r.rotation, {3, 3});
        const double none[6] = {nan, nan, nan, nan, nan, nan};
        values[position_box] = numpy_copy(r.has_pose ? r.position_box : none, {3, 2});
    }
    values[boxes] = nb::int_(r.boxes);
    values[time_s] = nb::float_(r.time_s);
    values[max_residual] = nb::float_(r.max_residual);
    values[reason] = nb::str(r.reason.c_str(), r.reason.size());
    values[solutions] = empty;
    if (r.enclosed) {
        if (r.has_fit) values[residuals] = numpy_copy(r.residuals.data(), {static_cast<npy_intp>(r.residuals.size())});
        if (r.worst_cable >= 0) values[worst_cable] = nb::int_(r.worst_cable);
        if (r.has_pose && !std::isnan(r.angle_box[0])) values[angle_box] = numpy_copy(r.angle_box, {3, 2});
    }
    values[injective] = nb::bool_(r.injective);
    values[tolerance_] = nb::float_(tolerance);
    nb::dict d;
    for (int i = 0; i < count; ++i)
        if (PyDict_SetItem(d.ptr(), keys[i], values[i].ptr()) != 0) throw nb::python_error();
    return d;
}

void check_pose_lengths(const cdprkit::PoseSolver& s, const Vector& lengths) {
    if (lengths.shape(0) != static_cast<std::size_t>(s.model().m))
        throw std::invalid_argument("expected " + std::to_string(s.model().m) + " cable lengths, got shape (" +
                                    std::to_string(lengths.shape(0)) + ",)");  // numpy's words, as Python's check
}

// A tracker carries state from call to call and solves with the GIL released: the lock keeps two
// Python threads sharing one tracker from racing on it.
struct LockedTracker {
    LockedTracker(std::shared_ptr<const cdprkit::PoseSolver> solver, double max_speed, double max_angular_speed,
                  bool predict)
        : tracker(std::move(solver), max_speed, max_angular_speed, predict) {}
    cdprkit::PoseTracker tracker;
    std::mutex lock;
};

// A read-only counter of the tracker, read under its lock (a solve may be running on another thread).
auto tracker_count(long (cdprkit::PoseTracker::*count)() const) {
    return [count](LockedTracker& tr) {
        std::lock_guard<std::mutex> hold(tr.lock);
        return (tr.tracker.*count)();
    };
}

void bind_pose_solver(nb::module_& mod) {
    using cdprkit::PoseSolver;
    using cdprkit::PoseTracker;
    nb::class_<PoseSolver>(mod, "PoseSolver",
                           "The certified method for one pose at a time: network, box, solve, widening, rigid fit.")
        .def(
            "__init__",
            [](PoseSolver* self, const FKModel& model, const cdprkit::Network& network, Matrix platform, Vector bound,
               Matrix workspace, double widening, std::optional<std::tuple<Vector, Vector, std::vector<int>, Vector>> cells) {
                cdprkit::CellBound grid;
                if (cells) {
                    const auto& [lower, upper, shape, half] = *cells;
                    if (lower.shape(0) != 3 || upper.shape(0) != 3 || shape.size() != 3)
                        throw std::invalid_argument("cell bound: lower, upper and shape must have 3 values");
                    for (int d = 0; d < 3; ++d) {
                        grid.lower[d] = lower.data()[d];
                        grid.upper[d] = upper.data()[d];
                        grid.shape[d] = shape[d];
                    }
                    grid.bound.assign(half.data(), half.data() + half.size());
                }
                if (platform.shape(0) != static_cast<std::size_t>(model.m) || platform.shape(1) != 3)
                    throw std::invalid_argument("platform points must be (m, 3)");
                if (bound.shape(0) != static_cast<std::size_t>(model.n))
                    throw std::invalid_argument("bound must have 3f values");
                Box ws = box_argument(workspace, model.n, "workspace box");
                new (self) PoseSolver(model, network, std::vector<double>(platform.data(), platform.data() + platform.size()),
                                      std::vector<double>(bound.data(), bound.data() + bound.size()), std::move(ws),
                                      widening, std::move(grid));
            },
            nb::arg("model"), nb::arg("network"), nb::arg("platform"), nb::arg("bound"), nb::arg("workspace"),
            nb::arg("widening") = 4.0, nb::arg("cells") = nb::none(),
            "cells: the bundle's per-cell bound as (lower (3,), upper (3,), shape [3], bound (cells,), NaN: none), "
            "or None.")
        .def(
            "solve",
            [](const PoseSolver& s, Vector lengths, const SolverParams& params) {
                check_pose_lengths(s, lengths);
                const SolverParams p = params;  // a copy: the Python object may change while the GIL is free
                cdprkit::PoseResult r;
                {
                    nb::gil_scoped_release release;
                    r = s.solve(lengths.data(), p);
                }
                return result_of(pose_state(r, p.tolerance));
            },
            nb::arg("lengths"), nb::arg("params"),
            "Certified solve of one length vector (m,): a Result (the registered result type) with every field.");

    nb::class_<LockedTracker>(mod, "Tracker", "Streaming solves from the previous certified pose (pose_solver.hpp).")
        .def(
            "__init__",
            [](LockedTracker* self, const PoseSolver& solver, double max_speed, double max_angular_speed, bool predict) {
                // Not owning: keep_alive below keeps the Python PoseSolver alive as long as the tracker.
                std::shared_ptr<const PoseSolver> view(&solver, [](const PoseSolver*) {});
                new (self) LockedTracker(std::move(view), max_speed, max_angular_speed, predict);
            },
            nb::arg("solver"), nb::arg("max_speed"), nb::arg("max_angular_speed"), nb::arg("predict") = true,
            nb::keep_alive<1, 2>())
        .def(
            "solve",
            [](LockedTracker& tr, Vector lengths, double t, const SolverParams& params) {
                check_pose_lengths(tr.tracker.solver(), lengths);
                const SolverParams p = params;
                cdprkit::PoseResult r;
                {
                    nb::gil_scoped_release release;
                    std::lock_guard<std::mutex> hold(tr.lock);
                    r = tr.tracker.solve(lengths.data(), t, p);
                }
                return result_of(pose_state(r, p.tolerance));
            },
            nb::arg("lengths"), nb::arg("t"), nb::arg("params"),
            "Solve lengths (m,) at time t (s); a Result, as PoseSolver.solve.")
        .def(
            "reset",
            [](LockedTracker& tr) {
                nb::gil_scoped_release release;
                std::lock_guard<std::mutex> hold(tr.lock);
                tr.tracker.reset();
            },
            "Forget the previous pose: the next solve starts from the network.")
        .def_prop_ro("tracked", tracker_count(&PoseTracker::tracked),
                     "Solves decided (unique) in the box around the previous pose.")
        .def_prop_ro("fallbacks", tracker_count(&PoseTracker::fallbacks),
                     "Solves that needed the network's box (first sample, limits exceeded, time going back, no "
                     "unique pose).")
        .def_prop_ro("at_once", tracker_count(&PoseTracker::at_once),
                     "Tracked solves (exact lengths) decided by the one-box Krawczyk test, without the branch and "
                     "bound.");
}

}  // namespace

NB_MODULE(_core, mod) {
    mod.doc() = "cdprkit compiled core";
    if (_import_array() < 0) throw nb::python_error();
    mod.def("inverse_kinematics", &inverse_kinematics, nb::arg("anchors"), nb::arg("platform"), nb::arg("positions"),
            nb::arg("rotations"), "Cable lengths (n, m) for n poses: ||a_i - r - R b_i||.");
    mod.def("worst_cable", &worst_cables, nb::arg("anchors"), nb::arg("platform"), nb::arg("positions"),
            nb::arg("rotations"), nb::arg("residuals"),
            "The cable that fits worst (largest standardised residual) at each of n poses (solver.hpp).");
    mod.def(
        "rigid_fit",
        [](Matrix body, Tensor3 points) {
            const std::size_t f = body.shape(0), n = points.shape(0);
            if (body.shape(1) != 3 || points.shape(1) != f || points.shape(2) != 3)
                throw std::invalid_argument("need body (f, 3) and points (N, f, 3)");
            std::vector<double> position(3 * n), rotation(9 * n);
            {
                nb::gil_scoped_release release;
                for (std::size_t i = 0; i < n; ++i)
                    cdprkit::rigid_fit(int(f), body.data(), points.data() + 3 * f * i, position.data() + 3 * i,
                                       rotation.data() + 9 * i);
            }
            return nb::make_tuple(make_array(position, {n, 3}), make_array(rotation, {n, 3, 3}));
        },
        nb::arg("body"), nb::arg("points"),
        "The least-squares rigid fit of the one-pose path (Horn's quaternion method): positions (N, 3) and "
        "rotations (N, 3, 3) mapping the body points onto each set of world points.");
    mod.def(
        "set_result_type", [](nb::type_object cls) { result_type() = cls; }, nb::arg("cls"),
        "The class (a dataclass with a __dict__) whose instances PoseSolver.solve and Tracker.solve return.");
    mod.def("encloses", &cdprkit::encloses, nb::arg("cables"), nb::arg("tolerance"),
            "Whether the certified method takes the enclose path (a tolerance > 0 and >= 6 cables).");
    bind_statuses(mod);
    bind_solver_params(mod);
    bind_network(mod);
    bind_model(mod);
    bind_pose_solver(mod);
    nb::module_ testing = mod.def_submodule("_testing");
    bind_testing(testing);
}
