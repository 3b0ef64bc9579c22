// Shared pieces of the Python bindings (bindings.cpp, bindings_testing.cpp): array types, boxes
// to and from (n, 2) arrays, and the size checks done at the entry points.
#pragma once

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include <algorithm>
#include <cstddef>
#include <initializer_list>
#include <stdexcept>
#include <string>
#include <vector>

#include "cdprkit/fk_model.hpp"
#include "cdprkit/interval.hpp"

namespace cdprkit::bindings {

namespace nb = nanobind;

using Vector = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Matrix = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using Tensor3 = nb::ndarray<const double, nb::ndim<3>, nb::c_contig, nb::device::cpu>;
using AnyArray = nb::ndarray<const double, nb::c_contig, nb::device::cpu>;
using Owned = nb::ndarray<nb::numpy, double>;

inline Owned make_array(const double* values, std::size_t count, std::initializer_list<std::size_t> shape) {
    double* out = new double[count ? count : 1];
    std::copy(values, values + count, out);
    nb::capsule owner(out, [](void* p) noexcept { delete[] static_cast<double*>(p); });
    return Owned(out, shape.size(), shape.begin(), owner);
}

inline Owned make_array(const std::vector<double>& values, std::initializer_list<std::size_t> shape) {
    return make_array(values.data(), values.size(), shape);
}

template <class Intervals>  // lo, hi of each interval, in order
std::vector<double> interval_bounds(const Intervals& b) {
    std::vector<double> v;
    v.reserve(2 * b.size());
    for (const Interval& i : b) {
        v.push_back(i.lo);
        v.push_back(i.hi);
    }
    return v;
}

template <class Intervals>  // a Box, or a vector of M intervals: (size, 2)
Owned box_array(const Intervals& b) {
    return make_array(interval_bounds(b), {b.size(), 2});
}

template <class Intervals>  // rows x cols intervals, row-major: (rows, cols, 2)
Owned interval_matrix_array(const Intervals& b, std::size_t rows, std::size_t cols) {
    return make_array(interval_bounds(b), {rows, cols, 2});
}

inline Box array_box(const double* data, std::size_t n) {
    Box b(n);
    for (std::size_t i = 0; i < n; ++i) b[i] = Interval(data[2 * i], data[2 * i + 1]);
    return b;
}

inline Box box_argument(const Matrix& a, int n, const char* what) {
    if (a.shape(0) != static_cast<std::size_t>(n) || a.shape(1) != 2)
        throw std::invalid_argument(std::string(what) + " must have shape (" + std::to_string(n) + ", 2)");
    return array_box(a.data(), a.shape(0));
}

inline void check_lengths(const FKModel& md, const Vector& lengths) {
    if (lengths.shape(0) != static_cast<std::size_t>(md.m))
        throw std::invalid_argument("expected " + std::to_string(md.m) + " cable lengths, got " +
                                    std::to_string(lengths.shape(0)));
}

// The test-only functions, in the submodule cdprkit._core._testing (bindings_testing.cpp).
void bind_testing(nb::module_& m);

}  // namespace cdprkit::bindings
