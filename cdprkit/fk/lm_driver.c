/* Levenberg-Marquardt loop around the casadi-generated residual and Jacobian of equation (2).
 *
 * Compiled at run time together with the generated source (`cdprkit_lm_rj`, defined there), so
 * that one shared library holds the whole solver and each pose is timed inside compiled code.
 * CDPRKIT_M (the cable count) and the work sizes of the generated function (LM_SZ_*) are defined
 * by cdprkit/solvers/lm.py in front of this file.
 *
 * Unknowns x = (r, XYZ angles). Each iteration evaluates psi and J once, solves
 *   (J^T J + mu diag(J^T J) + mu 1e-9 I) dx = -J^T psi
 * by Cholesky, and accepts the step when it lowers ||psi||^2 (mu / 3), else rejects it (mu * 4).
 * Converged: every cable's length error |psi_i| / (2 l_i) is below `tol` metres.
 */
#include <math.h>
#include <string.h>
#include <time.h>

#define N 6
#define M CDPRKIT_M

/* Status codes (mirrored in cdprkit/solvers/lm.py). */
#define LM_CONVERGED 0
#define LM_MAX_ITERATIONS 1
#define LM_STALLED 2
#define LM_INVALID 3

static int evaluate(const double* x, const double* l, double* psi, double* jac) {
    const casadi_real* arg[LM_SZ_ARG];
    casadi_real* res[LM_SZ_RES];
    casadi_real w[LM_SZ_W];
    casadi_int iw[LM_SZ_IW];
    arg[0] = x;
    arg[1] = l;
    res[0] = psi;
    res[1] = jac; /* dense, column-major: jac[i + M * j] = d psi_i / d x_j */
    return cdprkit_lm_rj(arg, res, iw, w, 0);
}

static double cost_of(const double* psi) {
    double c = 0.0;
    for (int i = 0; i < M; ++i) c += psi[i] * psi[i];
    return c;
}

static double length_error(const double* psi, const double* l) {
    double worst = 0.0;
    for (int i = 0; i < M; ++i) {
        double e = fabs(psi[i]) / (2.0 * l[i]);
        if (!(e <= worst)) worst = e; /* NaN propagates */
    }
    return worst;
}

/* Solve A x = b for symmetric positive definite A (N x N, row-major), in place; 0 on success. */
static int cholesky_solve(double* a, double* b) {
    for (int j = 0; j < N; ++j) {
        double d = a[j * N + j];
        for (int k = 0; k < j; ++k) d -= a[j * N + k] * a[j * N + k];
        if (!(d > 0.0)) return 1;
        d = sqrt(d);
        a[j * N + j] = d;
        for (int i = j + 1; i < N; ++i) {
            double s = a[i * N + j];
            for (int k = 0; k < j; ++k) s -= a[i * N + k] * a[j * N + k];
            a[i * N + j] = s / d;
        }
    }
    for (int i = 0; i < N; ++i) {
        double s = b[i];
        for (int k = 0; k < i; ++k) s -= a[i * N + k] * b[k];
        b[i] = s / a[i * N + i];
    }
    for (int i = N - 1; i >= 0; --i) {
        double s = b[i];
        for (int k = i + 1; k < N; ++k) s -= a[k * N + i] * b[k];
        b[i] = s / a[i * N + i];
    }
    return 0;
}

static int solve_one(const double* l, double* x, int max_iterations, double tol, int* iterations,
                     double* error) {
    double psi[M], jac[M * N], trial_psi[M], trial_jac[M * N], trial[N];
    double mu = 1e-3;
    int status = LM_MAX_ITERATIONS;
    *iterations = 0;
    for (int i = 0; i < M; ++i)
        if (!(l[i] > 0.0) || !isfinite(l[i])) {
            *error = NAN;
            return LM_INVALID;
        }
    evaluate(x, l, psi, jac);
    double cost = cost_of(psi);
    while (*iterations < max_iterations) {
        if (length_error(psi, l) < tol) {
            status = LM_CONVERGED;
            break;
        }
        double a[N * N], g[N];
        for (int p = 0; p < N; ++p) {
            double s = 0.0;
            for (int i = 0; i < M; ++i) s += jac[i + M * p] * psi[i];
            g[p] = -s;
            for (int q = 0; q <= p; ++q) {
                double h = 0.0;
                for (int i = 0; i < M; ++i) h += jac[i + M * p] * jac[i + M * q];
                a[p * N + q] = a[q * N + p] = h;
            }
        }
        for (int p = 0; p < N; ++p) a[p * N + p] += mu * a[p * N + p] + mu * 1e-9;
        ++*iterations;
        if (cholesky_solve(a, g)) {
            mu *= 4.0;
            continue;
        }
        double step = 0.0;
        for (int p = 0; p < N; ++p) {
            trial[p] = x[p] + g[p];
            step = fmax(step, fabs(g[p]));
        }
        evaluate(trial, l, trial_psi, trial_jac);
        double trial_cost = cost_of(trial_psi);
        if (trial_cost < cost) {
            memcpy(x, trial, sizeof trial);
            memcpy(psi, trial_psi, sizeof psi);
            memcpy(jac, trial_jac, sizeof jac);
            cost = trial_cost;
            mu = fmax(mu / 3.0, 1e-12);
        } else {
            mu *= 4.0;
        }
        if (step < 1e-15 || mu > 1e12) { /* no further progress possible */
            status = length_error(psi, l) < tol ? LM_CONVERGED : LM_STALLED;
            break;
        }
    }
    if (status == LM_MAX_ITERATIONS && length_error(psi, l) < tol) status = LM_CONVERGED;
    *error = length_error(psi, l);
    return status;
}

static double now_s(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* Solve n problems: lengths (n x M), x (n x 6, start in, solution out), all row-major. */
int cdprkit_lm_batch(int n, const double* lengths, double* x, int max_iterations, double tol,
                     int* status, int* iterations, double* error, double* time_s) {
    for (int k = 0; k < n; ++k) {
        double start = now_s();
        status[k] = solve_one(lengths + (long)k * M, x + (long)k * N, max_iterations, tol,
                              iterations + k, error + k);
        time_s[k] = now_s() - start;
    }
    return 0;
}

int cdprkit_lm_cables(void) { return M; }
