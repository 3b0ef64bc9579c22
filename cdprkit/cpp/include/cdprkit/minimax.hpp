// One step of a discrete Chebyshev (minimax) fit: minimise t subject to |r_i + A_i d| <= t for
// i < m, over d in R^n and t (A: m x n, row-major). Plain double precision, like linalg.hpp: the
// pose it leads to is checked in interval arithmetic afterwards, so it only has to be good.
//
// Solved as its dual, a standard-form LP with n + 1 rows and 2m columns (lambda_i, mu_i >= 0):
//   minimise sum_i r_i (mu_i - lambda_i)  s.t.  sum_i (lambda_i - mu_i) A_i = 0,  sum_i (lambda_i + mu_i) = 1,
// by a dense two-phase tableau simplex with Bland's rule: degenerate vertices are the rule here (at
// the edge of a tolerance every residual is the same). The optimal basis names n + 1 active
// constraints, r_i + A_i d = +-t; d and t are then solved from them by LU, which is more accurate
// than reading them off the tableau.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include "cdprkit/linalg.hpp"

namespace cdprkit {

// False when the LP or the active set is (numerically) degenerate: no step then.
inline bool chebyshev_step(int m, int n, const double* r, const double* A, double* d, double& t) {
    const int rows = n + 1, cols = 2 * m + rows, width = cols + 1;  // structural, artificial, right-hand side
    // rows 0..n: constraints; row rows: phase-1 cost; row rows + 1: phase-2 cost
    // On the stack up to 32 cables (no heap allocation on the real-time path; linalg::Scratch).
    linalg::Scratch<double, 9 * 72> T(std::size_t(rows + 2) * width);
    std::fill(T.data(), T.data() + std::size_t(rows + 2) * width, 0.0);
    linalg::Scratch<int, 16> basis(rows);
    auto at = [&](int row, int col) -> double& { return T[std::size_t(row) * width + col]; };
    double scale = 1.0;
    for (int i = 0; i < m; ++i) {
        for (int a = 0; a < n; ++a) {
            at(a, i) = A[i * n + a];
            at(a, m + i) = -A[i * n + a];
            scale = std::max(scale, std::fabs(A[i * n + a]));
        }
        at(n, i) = at(n, m + i) = 1.0;
    }
    at(n, cols) = 1.0;
    for (int k = 0; k < rows; ++k) {
        at(k, 2 * m + k) = 1.0;
        basis[k] = 2 * m + k;
    }
    for (int j = 0; j < 2 * m; ++j) {
        double s = 0.0;
        for (int k = 0; k < rows; ++k) s += at(k, j);
        at(rows, j) = -s;  // reduced costs of phase 1 (artificials cost 1)
        at(rows + 1, j) = j < m ? -r[j] : r[j - m];
    }
    at(rows, cols) = -1.0;
    const double tol = 1e-12 * scale;
    auto pivot = [&](int pr, int pc) {
        const double p = at(pr, pc);
        for (int c = 0; c < width; ++c) at(pr, c) /= p;
        for (int k = 0; k < rows + 2; ++k) {
            const double f = at(k, pc);
            if (k == pr || f == 0.0) continue;
            for (int c = 0; c < width; ++c) at(k, c) -= f * at(pr, c);
        }
        basis[pr] = pc;
    };
    // Bland: the first improving column enters; the smallest ratio leaves, ties to the smallest index.
    auto run = [&](int cost, int allowed) {
        for (int iteration = 0; iteration < 50 * rows * m; ++iteration) {
            int pc = -1;
            for (int j = 0; j < allowed && pc < 0; ++j)
                if (at(cost, j) < -1e-12) pc = j;
            if (pc < 0) return true;
            int pr = -1;
            double best = 0.0;
            for (int k = 0; k < rows; ++k) {
                if (!(at(k, pc) > tol)) continue;
                const double ratio = at(k, cols) / at(k, pc);
                if (pr < 0 || ratio < best || (ratio == best && basis[k] < basis[pr])) pr = k, best = ratio;
            }
            if (pr < 0) return false;  // unbounded: cannot happen for this LP, but never loop
            pivot(pr, pc);
        }
        return false;
    };
    if (!run(rows, 2 * m) || at(rows, cols) < -1e-9) return false;  // phase 1: a feasible basis
    for (int k = 0; k < rows; ++k) {  // artificials left at level zero leave for a structural column
        if (basis[k] < 2 * m) continue;
        int pc = -1;
        for (int j = 0; j < 2 * m && pc < 0; ++j)
            if (std::fabs(at(k, j)) > tol) pc = j;
        if (pc < 0) return false;  // a redundant row: A lacks full column rank
        pivot(k, pc);
    }
    if (!run(rows + 1, 2 * m)) return false;
    // Active constraints of the basis: A_i d - t = -r_i (lambda_i), A_i d + t = -r_i (mu_i).
    double S[(linalg::stack_dim + 1) * (linalg::stack_dim + 1)], x[linalg::stack_dim + 1];
    int piv[linalg::stack_dim + 1];
    if (rows > linalg::stack_dim + 1) return false;
    for (int k = 0; k < rows; ++k) {
        const int i = basis[k] % m;
        for (int a = 0; a < n; ++a) S[k * rows + a] = A[i * n + a];
        S[k * rows + n] = basis[k] < m ? -1.0 : 1.0;
        x[k] = -r[i];
    }
    if (!linalg::lu_factor(rows, S, piv, 1e-14)) return false;
    linalg::lu_solve(rows, S, piv, x);
    t = 0.0;
    for (int a = 0; a < n; ++a) d[a] = x[a];
    for (int i = 0; i < m; ++i) {
        double v = r[i];
        for (int a = 0; a < n; ++a) v += A[i * n + a] * d[a];
        t = std::max(t, std::fabs(v));
    }
    return std::isfinite(t);
}

}  // namespace cdprkit
