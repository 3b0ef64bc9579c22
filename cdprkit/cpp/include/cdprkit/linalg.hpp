// Small dense linear algebra in plain double precision (row-major), for preconditioners and
// point Newton steps. Nothing here needs to be rigorous: a preconditioner only has to be some
// matrix, and every enclosure built with it is computed in interval arithmetic afterwards.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

namespace cdprkit {
namespace linalg {

// Inverse of the n x n matrix A by Gauss-Jordan elimination with partial pivoting. Returns false
// when a pivot is (relatively) negligible: the matrix is numerically singular.
inline bool inverse(int n, const double* A, double* inv, double rel_tol = 1e-13) {
    std::vector<double> a(A, A + n * n);
    std::fill(inv, inv + n * n, 0.0);
    for (int i = 0; i < n; ++i) inv[i * n + i] = 1.0;
    double scale = 0.0;
    for (int i = 0; i < n * n; ++i) scale = std::max(scale, std::fabs(a[i]));
    if (!(scale > 0.0) || !std::isfinite(scale)) return false;
    for (int col = 0; col < n; ++col) {
        int piv = col;
        for (int r = col + 1; r < n; ++r)
            if (std::fabs(a[r * n + col]) > std::fabs(a[piv * n + col])) piv = r;
        double p = a[piv * n + col];
        if (!(std::fabs(p) > rel_tol * scale)) return false;
        if (piv != col) {
            for (int c = 0; c < n; ++c) {
                std::swap(a[piv * n + c], a[col * n + c]);
                std::swap(inv[piv * n + c], inv[col * n + c]);
            }
        }
        double ip = 1.0 / p;
        for (int c = 0; c < n; ++c) {
            a[col * n + c] *= ip;
            inv[col * n + c] *= ip;
        }
        for (int r = 0; r < n; ++r) {
            if (r == col) continue;
            double factor = a[r * n + col];
            if (factor == 0.0) continue;
            for (int c = 0; c < n; ++c) {
                a[r * n + c] -= factor * a[col * n + c];
                inv[r * n + c] -= factor * inv[col * n + c];
            }
        }
    }
    for (int i = 0; i < n * n; ++i)
        if (!std::isfinite(inv[i])) return false;
    return true;
}

// y = A x for an n x n matrix.
inline void matvec(int n, const double* A, const double* x, double* y) {
    for (int i = 0; i < n; ++i) {
        double s = 0.0;
        for (int j = 0; j < n; ++j) s += A[i * n + j] * x[j];
        y[i] = s;
    }
}

inline double norm_inf(int n, const double* x) {
    double s = 0.0;
    for (int i = 0; i < n; ++i) s = std::max(s, std::fabs(x[i]));
    return s;
}

// Choose n well-conditioned rows of the M x n matrix J: first every row in `forced` (in order),
// then greedily the row whose normalised direction has the largest component orthogonal to the
// rows chosen so far (Gram-Schmidt with row pivoting). Returns false if fewer than n independent
// rows exist. `rows` receives the chosen row indices.
inline bool select_rows(int M, int n, const double* J, const std::vector<int>& forced,
                        std::vector<int>& rows, double rel_tol = 1e-10) {
    rows.clear();
    std::vector<double> basis;  // orthonormal rows, n each
    basis.reserve(n * n);
    std::vector<char> used(M, 0);
    std::vector<double> v(n);
    auto residual = [&](int r, std::vector<double>& out) {
        double norm = 0.0;
        for (int j = 0; j < n; ++j) norm += J[r * n + j] * J[r * n + j];
        norm = std::sqrt(norm);
        if (!(norm > 0.0)) return 0.0;
        for (int j = 0; j < n; ++j) out[j] = J[r * n + j] / norm;
        std::size_t nb = basis.size() / n;
        for (int pass = 0; pass < 2; ++pass) {  // twice is enough (Kahan-Parlett)
            for (std::size_t b = 0; b < nb; ++b) {
                double dot = 0.0;
                for (int j = 0; j < n; ++j) dot += basis[b * n + j] * out[j];
                for (int j = 0; j < n; ++j) out[j] -= dot * basis[b * n + j];
            }
        }
        double res = 0.0;
        for (int j = 0; j < n; ++j) res += out[j] * out[j];
        return std::sqrt(res);
    };
    auto take = [&](int r, double res, const std::vector<double>& dir) {
        rows.push_back(r);
        used[r] = 1;
        for (int j = 0; j < n; ++j) basis.push_back(dir[j] / res);
    };
    for (int r : forced) {
        if (static_cast<int>(rows.size()) == n) break;
        double res = residual(r, v);
        if (!(res > rel_tol)) return false;
        take(r, res, v);
    }
    std::vector<double> best_dir(n);
    while (static_cast<int>(rows.size()) < n) {
        int best = -1;
        double best_res = rel_tol;
        for (int r = 0; r < M; ++r) {
            if (used[r]) continue;
            double res = residual(r, v);
            if (res > best_res) {
                best_res = res;
                best = r;
                best_dir = v;
            }
        }
        if (best < 0) return false;
        take(best, best_res, best_dir);
    }
    return true;
}

}  // namespace linalg
}  // namespace cdprkit
