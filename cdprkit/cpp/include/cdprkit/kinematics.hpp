// Inverse kinematics of a cable robot with point anchors (paper, equation 1):
//   l_i = || a_i - r - R b_i ||.
// Written once on a generic scalar so that the interval solver can reuse the same residual code.
#pragma once

#include <cmath>
#include <cstddef>

namespace cdprkit {

// Squared length of cable i for one pose. `a`, `b`, `r` are 3-vectors, `R` is row-major 3x3.
template <class T, class P>
T cable_length_squared(const double* a, const double* b, const P* r, const P* R) {
    T sum = T(0);
    for (int row = 0; row < 3; ++row) {
        T d = T(a[row]) - T(r[row]);
        for (int col = 0; col < 3; ++col) d = d - T(R[3 * row + col]) * T(b[col]);
        sum = sum + d * d;
    }
    return sum;
}

// Batched lengths: anchors, platform (m x 3), positions (n x 3), rotations (n x 3 x 3), all
// row-major and contiguous; writes n x m lengths.
inline void inverse_kinematics(const double* anchors, const double* platform, std::size_t m,
                               const double* positions, const double* rotations, std::size_t n,
                               double* lengths) {
    for (std::size_t k = 0; k < n; ++k) {
        const double* r = positions + 3 * k;
        const double* R = rotations + 9 * k;
        for (std::size_t i = 0; i < m; ++i) {
            lengths[k * m + i] =
                std::sqrt(cable_length_squared<double>(anchors + 3 * i, platform + 3 * i, r, R));
        }
    }
}

}  // namespace cdprkit
