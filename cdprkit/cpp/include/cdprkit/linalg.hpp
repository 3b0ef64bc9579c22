// Small dense linear algebra in plain double precision (row-major), for preconditioners and
// point Newton steps. Nothing here needs to be rigorous: a preconditioner only has to be some
// matrix, and every enclosure built with it is computed in interval arithmetic afterwards.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>
#include <vector>

#include "cdprkit/simd.hpp"  // CDPRKIT_VECTOR_KERNEL

namespace cdprkit {
namespace linalg {

// n values of T: on the stack up to N, else on the heap (sizes that grow with the number of
// cables: the solver's hot paths allocate nothing for robots of up to 26 cables).
template <class T, std::size_t N>
class Scratch {
  public:
    explicit Scratch(std::size_t n) {
        if (n > N) heap_.resize(n);
        data_ = n > N ? heap_.data() : stack_;
    }
    Scratch(const Scratch&) = delete;
    Scratch& operator=(const Scratch&) = delete;
    T* data() { return data_; }
    T& operator[](std::size_t i) { return data_[i]; }

  private:
    T stack_[N];
    std::vector<T> heap_;
    T* data_;
};

// Sizes up to this are worked on the stack (3 f with f <= 4, and the 6 pose coordinates: every
// caller's), so the hot paths allocate nothing here.
constexpr int stack_dim = 12;

// The largest |a_i| over count values, NaN ignored (as std::max(s, |a_i|) in a loop gives), with
// four independent running maxima instead of one chain of dependent comparisons.
inline double max_abs(int count, const double* a) {
    double s[4] = {0.0, 0.0, 0.0, 0.0};
    int i = 0;
    for (; i + 4 <= count; i += 4)
        for (int k = 0; k < 4; ++k) s[k] = std::max(s[k], std::fabs(a[i + k]));
    for (; i < count; ++i) s[0] = std::max(s[0], std::fabs(a[i]));
    return std::max(std::max(s[0], s[1]), std::max(s[2], s[3]));
}

inline double dot(int n, const double* a, const double* b) {
    double s = 0.0;
    for (int j = 0; j < n; ++j) s += a[j] * b[j];
    return s;
}

// The bodies below take their size as `Size`: an int, or std::integral_constant<int, 12> for the
// 12 unknowns of four reference points (every robot with f = 4), where a size known at compile time
// lets the compiler unroll and vectorise the row loops. The same operations in the same order
// either way: the same bits.
using Twelve = std::integral_constant<int, 12>;

// y = A x for an n x n matrix.
template <class Size>
inline void matvec_body(Size n, const double* A, const double* x, double* y) {
    for (int i = 0; i < n; ++i) {
        double s = 0.0;
        for (int j = 0; j < n; ++j) s += A[i * n + j] * x[j];
        y[i] = s;
    }
}
inline void matvec(int n, const double* A, const double* x, double* y) {
    n == 12 ? matvec_body(Twelve{}, A, x, y) : matvec_body(n, A, x, y);
}

inline double norm_inf(int n, const double* x) {
    double s = 0.0;
    for (int i = 0; i < n; ++i) s = std::max(s, std::fabs(x[i]));
    return s;
}


// Choose n well-conditioned rows of the M x n matrix J: first every row in `forced` (in order),
// then greedily the row whose normalised direction has the largest component orthogonal to the
// rows chosen so far (Gram-Schmidt with row pivoting). Returns false if fewer than n independent
// rows exist. `rows` receives the chosen row indices. The residuals of all candidate rows are
// updated once per chosen row (modified Gram-Schmidt, each projection done twice for stability).
template <class RowList>  // std::vector<int> or cdprkit::Rows
bool select_rows(int M, int n, const double* J, const RowList& forced, RowList& rows, double rel_tol = 1e-10) {
    rows.clear();
    Scratch<double, 32 * 12> res(std::size_t(M) * n);  // residual of each row, normalised to unit length
    std::copy(J, J + M * n, res.data());
    Scratch<char, 32> used(M);
    std::fill(used.data(), used.data() + M, 0);
    for (int r = 0; r < M; ++r) {
        double norm = std::sqrt(dot(n, res.data() + r * n, res.data() + r * n));
        for (int j = 0; j < n; ++j) res[r * n + j] = norm > 0.0 ? res[r * n + j] / norm : 0.0;
    }
    auto take = [&](int r) {  // r's residual becomes the next basis vector
        double* q = res.data() + r * n;
        double norm = std::sqrt(dot(n, q, q));
        if (!(norm > rel_tol)) return false;
        for (int j = 0; j < n; ++j) q[j] /= norm;
        rows.push_back(r);
        used[r] = 1;
        // The remaining rows four at a time: four independent dot products in flight instead of
        // one chain (each row's own operations, in the same order: the same bits).
        Scratch<int, 32> rest(M);
        int count = 0;
        for (int o = 0; o < M; ++o)
            if (!used[o]) rest[count++] = o;
        int k = 0;
        for (; k + 4 <= count; k += 4) {
            double* v[4] = {res.data() + rest[k] * n, res.data() + rest[k + 1] * n, res.data() + rest[k + 2] * n,
                            res.data() + rest[k + 3] * n};
            for (int pass = 0; pass < 2; ++pass) {
                double d[4] = {0.0, 0.0, 0.0, 0.0};
                for (int j = 0; j < n; ++j)
                    for (int b = 0; b < 4; ++b) d[b] += q[j] * v[b][j];
                for (int b = 0; b < 4; ++b)
                    for (int j = 0; j < n; ++j) v[b][j] -= d[b] * q[j];
            }
        }
        for (; k < count; ++k) {
            double* v = res.data() + rest[k] * n;
            for (int pass = 0; pass < 2; ++pass) {
                double d = dot(n, q, v);
                for (int j = 0; j < n; ++j) v[j] -= d * q[j];
            }
        }
        return true;
    };
    for (int r : forced) {
        if (static_cast<int>(rows.size()) == n) break;
        if (used[r] || !take(r)) return false;
    }
    while (static_cast<int>(rows.size()) < n) {
        int best = -1;
        double best_norm = rel_tol * rel_tol;
        for (int r = 0; r < M; ++r) {
            if (used[r]) continue;
            double s = dot(n, res.data() + r * n, res.data() + r * n);
            if (s > best_norm) {
                best_norm = s;
                best = r;
            }
        }
        if (best < 0 || !take(best)) return false;
    }
    return true;
}

// row -= l src over n values, skipped where l is 0 (the sparse Jacobian's LU has many).
template <class Size>
inline void row_minus(Size n, double* __restrict row, double l, const double* __restrict src) {
    if (l != 0.0)
        for (int j = 0; j < n; ++j) row[j] -= l * src[j];
}

// The end of a Gauss-Jordan inverse: the row interchanges (piv) undone as column interchanges,
// last first; then the check that every entry is finite, and min / max |pivot| (lo / hi).
template <class Size>
CDPRKIT_INLINE bool finish_inverse(Size n, double* a, const int* piv, double lo, double hi, double* pivot_ratio) {
    for (int k = n - 1; k >= 0; --k)
        if (piv[k] != k)
            for (int r = 0; r < n; ++r) std::swap(a[r * n + k], a[r * n + piv[k]]);
    if (!all_finite(n * n, a)) return false;
    if (pivot_ratio) *pivot_ratio = lo / hi;
    return true;
}

// Inverse of the n x n matrix a in place, by Gauss-Jordan elimination with partial pivoting: each
// pivot row is scaled and subtracted from every other row, whose pivot-column entry becomes that
// of the inverse (row interchanges are undone as column interchanges at the end). Whole-row
// operations only (inverse_12 below does them as vectors). Returns false when a pivot is
// (relatively) negligible or something is not finite. pivot_ratio: min / max |pivot|, the pivots
// being those of an LU factorisation with partial pivoting (its |U_ii|, up to rounding): how well
// conditioned a subsystem is, compared between points for the same rows.
template <class Size>
CDPRKIT_INLINE bool inverse_body(Size n, double* a, double rel_tol, double* pivot_ratio) {
    const double scale = max_abs(n * n, a);
    if (!(scale > 0.0) || !std::isfinite(scale)) return false;
    Scratch<int, stack_dim> piv(n);
    double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
    for (int k = 0; k < n; ++k) {
        int p = k;
        for (int r = k + 1; r < n; ++r)
            if (std::fabs(a[r * n + k]) > std::fabs(a[p * n + k])) p = r;
        piv[k] = p;
        const double pivot = a[p * n + k];
        if (!(std::fabs(pivot) > rel_tol * scale)) return false;
        lo = std::min(lo, std::fabs(pivot));
        hi = std::max(hi, std::fabs(pivot));
        if (p != k)
            for (int j = 0; j < n; ++j) std::swap(a[p * n + j], a[k * n + j]);
        double* pivot_row = a + k * n;
        const double ip = 1.0 / pivot;
        pivot_row[k] = 1.0;
        for (int j = 0; j < n; ++j) pivot_row[j] *= ip;
        auto eliminate = [&](int r) {
            double* row = a + r * n;
            const double l = row[k];
            row[k] = 0.0;
            row_minus(n, row, l, pivot_row);
        };
        for (int r = 0; r < k; ++r) eliminate(r);
        for (int r = k + 1; r < n; ++r) eliminate(r);
    }
    return finish_inverse(n, a, piv.data(), lo, hi, pivot_ratio);
}

#ifdef CDPRKIT_VECTOR4
// The same elimination for n = 12 with the rows held as vectors: each row is read and written
// whole (three vectors), its pivot-column entry set by a lane select. Writing that one entry to
// memory and then reading the row as vectors stalls every row update on store forwarding
// (inverse_body takes 2.3x as long for n = 12). The same operations on every entry: the same bits.
typedef long long mask4 __attribute__((vector_size(32)));

CDPRKIT_INLINE bool inverse_12(double* a, double rel_tol, double* pivot_ratio) {
    constexpr int n = 12;
    const double scale = max_abs(n * n, a);
    if (!(scale > 0.0) || !std::isfinite(scale)) return false;
    vector4 row[n][3];
    for (int r = 0; r < n; ++r)
        for (int c = 0; c < 3; ++c) row[r][c] = load4(a + n * r + 4 * c);
    int piv[n];
    double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
    const vector4 lanes = {0.0, 1.0, 2.0, 3.0};
    for (int k = 0; k < n; ++k) {
        const int kb = k / 4, kl = k % 4;  // the pivot column's vector and lane
        int p = k;
        double largest = std::fabs(row[k][kb][kl]);
        for (int r = k + 1; r < n; ++r) {
            const double v = std::fabs(row[r][kb][kl]);
            if (v > largest) {
                largest = v;
                p = r;
            }
        }
        piv[k] = p;
        const double pivot = row[p][kb][kl];
        if (!(largest > rel_tol * scale)) return false;
        lo = std::min(lo, largest);
        hi = std::max(hi, largest);
        for (int c = 0; c < 3; ++c) std::swap(row[p][c], row[k][c]);
        const double ip = 1.0 / pivot;
        const mask4 at_k = lanes == double(kl);
        const vector4 one = {1.0, 1.0, 1.0, 1.0};
        row[k][kb] = at_k ? one : row[k][kb];
        for (int c = 0; c < 3; ++c) row[k][c] *= ip;
        for (int r = 0; r < n; ++r) {
            if (r == k) continue;
            const double l = row[r][kb][kl];
            const double v = 0.0 - l * ip;  // the inverse's entry: 0 - l (1 / pivot), as inverse_body
            const vector4 entry = {v, v, v, v};
            for (int c = 0; c < 3; ++c) row[r][c] -= l * row[k][c];
            row[r][kb] = at_k ? entry : row[r][kb];
        }
    }
    for (int r = 0; r < n; ++r)
        for (int c = 0; c < 3; ++c) store4(a + n * r + 4 * c, row[r][c]);
    return finish_inverse(Twelve{}, a, piv, lo, hi, pivot_ratio);
}
#endif

CDPRKIT_VECTOR_KERNEL
inline bool inverse(int n, const double* A, double* inv, double rel_tol = 1e-13, double* pivot_ratio = nullptr) {
    if (inv != A) std::copy(A, A + n * n, inv);
#ifdef CDPRKIT_VECTOR4
    if (n == 12) return inverse_12(inv, rel_tol, pivot_ratio);
#endif
    return n == 12 ? inverse_body(Twelve{}, inv, rel_tol, pivot_ratio) : inverse_body(n, inv, rel_tol, pivot_ratio);
}

// LU factorisation with partial pivoting of the n x n matrix A (in place), for the Gauss-Newton
// and minimax steps.
// Returns false when a pivot is (relatively) negligible.
template <class Size>
inline bool lu_factor_body(Size n, double* A, int* piv, double rel_tol) {
    const double scale = max_abs(n * n, A);
    if (!(scale > 0.0) || !std::isfinite(scale)) return false;
    for (int c = 0; c < n; ++c) {
        int p = c;
        for (int r = c + 1; r < n; ++r)
            if (std::fabs(A[r * n + c]) > std::fabs(A[p * n + c])) p = r;
        piv[c] = p;
        if (!(std::fabs(A[p * n + c]) > rel_tol * scale)) return false;
        if (p != c)
            for (int j = 0; j < n; ++j) std::swap(A[p * n + j], A[c * n + j]);
        const double inv = 1.0 / A[c * n + c];
        for (int r = c + 1; r < n; ++r) {
            const double l = A[r * n + c] *= inv;
            row_minus(n - c - 1, A + r * n + c + 1, l, A + c * n + c + 1);
        }
    }
    return true;
}

CDPRKIT_VECTOR_KERNEL
inline bool lu_factor(int n, double* A, int* piv, double rel_tol = 1e-13) {
    return n == 12 ? lu_factor_body(Twelve{}, A, piv, rel_tol) : lu_factor_body(n, A, piv, rel_tol);
}

// Solves A x = b with the factors of lu_factor; b is overwritten by x.
template <class Size>
inline void lu_solve_body(Size n, const double* LU, const int* piv, double* b) {
    for (int c = 0; c < n; ++c) std::swap(b[c], b[piv[c]]);  // all interchanges first: L is stored
    for (int c = 0; c < n; ++c)                                 // in the final row order
        for (int r = c + 1; r < n; ++r) b[r] -= LU[r * n + c] * b[c];
    for (int r = n - 1; r >= 0; --r) {
        double s = b[r];
        for (int j = r + 1; j < n; ++j) s -= LU[r * n + j] * b[j];
        b[r] = s / LU[r * n + r];
    }
}

inline void lu_solve(int n, const double* LU, const int* piv, double* b) {
    n == 12 ? lu_solve_body(Twelve{}, LU, piv, b) : lu_solve_body(n, LU, piv, b);
}

}  // namespace linalg
}  // namespace cdprkit
