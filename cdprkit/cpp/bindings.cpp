// Python bindings of the compiled core. Private module: the public API is re-exported by cdprkit.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include <stdexcept>

#include "cdprkit/kinematics.hpp"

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

NB_MODULE(_core, mod) {
    mod.doc() = "cdprkit compiled core";
    mod.def("inverse_kinematics", &inverse_kinematics, nb::arg("anchors"), nb::arg("platform"),
            nb::arg("positions"), nb::arg("rotations"),
            "Cable lengths (n, m) for n poses: ||a_i - r - R b_i||.");
}
