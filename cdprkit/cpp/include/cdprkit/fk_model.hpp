// The distance-equation model of the forward kinematics (paper, equations 4-6) over the 3f
// world coordinates x = (P_1, ..., P_f) of the reference points, P_k = x[3k .. 3k+2].
//
//   cable i (i < m):          g_i(x) = || sum_k C_ik P_k - a_i ||^2          in T_i = [l_i - e_i, l_i + e_i]^2
//   pair  (p, q) (index m+j): g_{m+j}(x) = || P_p - P_q ||^2                 in T_{m+j} = ||b_p - b_q||^2
//   handedness (f = 4):       h * det[P2 - P1, P3 - P1, P4 - P1] = |det[b2 - b1, b3 - b1, b4 - b1]|
//
// Equations (4) are the cable rows whose C row is a unit vector. The model is immutable after
// construction (Pinocchio style); everything that depends on one solve (the targets) is separate.
// The residual code is written once, templated on the scalar (double or Interval).
#pragma once

#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "cdprkit/interval.hpp"

namespace cdprkit {

inline double square(double v) { return v * v; }
inline Interval square(const Interval& v) { return sqr(v); }
inline midrad::Ball square(const midrad::Ball& v) { return midrad::sqr(v); }
#ifdef CDPRKIT_VECTOR4
inline midrad::Ball4 square(const midrad::Ball4& v) { return midrad::sqr(v); }
#endif

constexpr int max_unknowns = 12;  // 3 f with f <= 4: fixed-size scratch arrays
static_assert(max_unknowns <= box_capacity, "a Box holds every unknown");

struct FKModel {
    int m = 0;       // cables
    int f = 0;       // reference points (3 planar, 4 spatial)
    int n = 0;       // unknowns, 3 f
    int npairs = 0;  // f (f - 1) / 2
    int M = 0;       // equations, m + npairs
    std::vector<double> anchors;  // m x 3
    std::vector<double> C;        // m x f
    std::vector<double> body;     // f x 3, reference points in the platform frame
    std::vector<std::array<int, 2>> pairs;
    std::vector<std::vector<std::pair<int, double>>> terms;  // per cable: (k, C_ik) with C_ik != 0
    std::vector<std::vector<int>> columns;  // per equation: the unknowns it depends on (Jacobian sparsity)
    std::vector<Interval> pair_targets;  // ||b_p - b_q||^2, enclosed
    std::vector<double> model_error;     // per cable: bound of the body-frame error of C (metres)
    std::vector<double> affine_defect;   // per cable: bound of |1 - sum_k C_ik|
    int handedness = 0;                  // sign of det[b2-b1, b3-b1, b4-b1] (f = 4), 0 for f = 3
    Interval det_body;                   // |det[b2-b1, b3-b1, b4-b1]| enclosed (f = 4)
    // platform origin o = b1 + alpha (b2 - b1) + beta (b3 - b1) + gamma (b2-b1)x(b3-b1) + defect
    double origin[3] = {0, 0, 0};
    double origin_defect = 0.0;  // upper bound of |defect| (metres)

    // anchors, platform: m x 3; C: m x f; body: f x 3 (the reference points b_k).
    static FKModel build(int m, int f, const double* anchors, const double* platform, const double* C,
                         const double* body, int handedness);
};

namespace detail {
inline void cross(const Interval* a, const Interval* b, Interval* out) {
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}
inline Interval det3(const Interval* c0, const Interval* c1, const Interval* c2) {
    Interval x[3];
    cross(c1, c2, x);
    return c0[0] * x[0] + c0[1] * x[1] + c0[2] * x[2];
}
}  // namespace detail

inline FKModel FKModel::build(int m, int f, const double* anchors, const double* platform,
                              const double* C, const double* body, int handedness) {
    if (f != 3 && f != 4) throw std::invalid_argument("need 3 (planar) or 4 (spatial) reference points");
    if (m < f) throw std::invalid_argument("need at least as many cables as reference points");
    FKModel md;
    md.m = m;
    md.f = f;
    md.n = 3 * f;
    md.npairs = f * (f - 1) / 2;
    md.M = m + md.npairs;
    md.anchors.assign(anchors, anchors + 3 * m);
    md.C.assign(C, C + m * f);
    md.body.assign(body, body + 3 * f);
    for (double v : md.anchors)
        if (!std::isfinite(v)) throw std::invalid_argument("anchors must be finite");
    for (double v : md.C)
        if (!std::isfinite(v)) throw std::invalid_argument("conversion matrix must be finite");
    for (double v : md.body)
        if (!std::isfinite(v)) throw std::invalid_argument("reference points must be finite");
    for (int i = 0; i < 3 * m; ++i)
        if (!std::isfinite(platform[i])) throw std::invalid_argument("platform points must be finite");
    for (int p = 0; p < f; ++p)
        for (int q = p + 1; q < f; ++q) md.pairs.push_back({p, q});
    md.terms.resize(m);
    md.model_error.resize(m);
    md.affine_defect.resize(m);
    for (int i = 0; i < m; ++i) {
        Interval sum(0.0);
        for (int k = 0; k < f; ++k) {
            double c = C[i * f + k];
            if (c != 0.0) md.terms[i].push_back({k, c});
            sum += Interval(c);
        }
        if (md.terms[i].empty()) throw std::invalid_argument("a row of the conversion matrix is zero");
        md.affine_defect[i] = (Interval(1.0) - sum).mag();
        // | sum_k C_ik b_k - b_i |: how far the double C misses the platform point in the body frame.
        Interval err2(0.0);
        for (int d = 0; d < 3; ++d) {
            Interval v = Interval(-platform[3 * i + d]);
            for (int k = 0; k < f; ++k) v += Interval(C[i * f + k]) * Interval(body[3 * k + d]);
            err2 += sqr(v);
        }
        md.model_error[i] = sqrt(err2).hi;
    }
    for (int i = 0; i < m; ++i) {
        md.columns.emplace_back();
        for (const auto& t : md.terms[i])
            for (int d = 0; d < 3; ++d) md.columns.back().push_back(3 * t.first + d);
    }
    for (const auto& pq : md.pairs) {
        md.columns.push_back({3 * pq[0], 3 * pq[0] + 1, 3 * pq[0] + 2, 3 * pq[1], 3 * pq[1] + 1, 3 * pq[1] + 2});
        Interval s(0.0);
        for (int d = 0; d < 3; ++d) s += sqr(Interval(body[3 * pq[0] + d]) - Interval(body[3 * pq[1] + d]));
        md.pair_targets.push_back(s);
    }
    md.handedness = (f == 4) ? (handedness >= 0 ? 1 : -1) : 0;
    Interval d1[3], d2[3], d3[3], nb[3];
    for (int d = 0; d < 3; ++d) {
        d1[d] = Interval(body[3 + d]) - Interval(body[d]);
        d2[d] = Interval(body[6 + d]) - Interval(body[d]);
    }
    if (f == 4) {
        for (int d = 0; d < 3; ++d) d3[d] = Interval(body[9 + d]) - Interval(body[d]);
        Interval det = detail::det3(d1, d2, d3);
        md.det_body = det.lo > 0 ? det : -det;
        if (md.det_body.contains_zero()) throw std::invalid_argument("reference points are coplanar");
    }
    // Platform origin in the frame (b1; b2 - b1, b3 - b1, n) with n = (b2 - b1) x (b3 - b1).
    detail::cross(d1, d2, nb);
    double Mx[9], rhs[3];
    for (int d = 0; d < 3; ++d) {
        Mx[3 * d + 0] = d1[d].mid();
        Mx[3 * d + 1] = d2[d].mid();
        Mx[3 * d + 2] = nb[d].mid();
        rhs[d] = -body[d];
    }
    // Cramer's rule in double (any coefficients are fine: the defect below is bounded rigorously).
    auto det9 = [](const double* a) {
        return a[0] * (a[4] * a[8] - a[5] * a[7]) - a[1] * (a[3] * a[8] - a[5] * a[6]) +
               a[2] * (a[3] * a[7] - a[4] * a[6]);
    };
    double D = det9(Mx);
    if (!(std::fabs(D) > 0.0)) throw std::invalid_argument("reference points are collinear");
    for (int c = 0; c < 3; ++c) {
        double tmp[9];
        std::copy(Mx, Mx + 9, tmp);
        for (int r = 0; r < 3; ++r) tmp[3 * r + c] = rhs[r];
        md.origin[c] = det9(tmp) / D;
    }
    Interval defect2(0.0);
    for (int d = 0; d < 3; ++d) {
        Interval o = Interval(body[d]) + md.origin[0] * d1[d] + md.origin[1] * d2[d] + md.origin[2] * nb[d];
        defect2 += sqr(o);
    }
    md.origin_defect = sqrt(defect2).hi;
    return md;
}

// ---- equations, written once for double and Interval -------------------------------------------

// u_d = sum_k C_ik P_k,d - a_i,d : world position of cable i's platform point minus its anchor.
template <class T>
CDPRKIT_INLINE T cable_offset(const FKModel& md, int i, int d, const T* x) {
    T u = T(-md.anchors[3 * i + d]);
    for (const auto& t : md.terms[i]) u = u + t.second * x[3 * t.first + d];
    return u;
}

template <class T>
CDPRKIT_INLINE T equation_value(const FKModel& md, int e, const T* x) {
    T s = T(0.0);
    if (e < md.m) {
        for (int d = 0; d < 3; ++d) s = s + square(cable_offset(md, e, d, x));
    } else {
        const auto& pq = md.pairs[e - md.m];
        for (int d = 0; d < 3; ++d) s = s + square(x[3 * pq[0] + d] - x[3 * pq[1] + d]);
    }
    return s;
}

// Row e of the Jacobian (n entries, zeros included).
template <class T>
CDPRKIT_INLINE void equation_gradient(const FKModel& md, int e, const T* x, T* grad) {
    for (int j = 0; j < md.n; ++j) grad[j] = T(0.0);
    if (e < md.m) {
        for (int d = 0; d < 3; ++d) {
            T u = cable_offset(md, e, d, x);
            for (const auto& t : md.terms[e]) grad[3 * t.first + d] = (2.0 * t.second) * u;
        }
    } else {
        const auto& pq = md.pairs[e - md.m];
        for (int d = 0; d < 3; ++d) {
            T u = x[3 * pq[0] + d] - x[3 * pq[1] + d];
            grad[3 * pq[0] + d] = 2.0 * u;
            grad[3 * pq[1] + d] = -2.0 * u;
        }
    }
}

// ---- the same in midpoint-radius form (the Krawczyk test's hot path) -----------------------------
//
// The distance equations are quadratic, so their gradient is affine in x: over a box xm +- xr each
// entry of row e is an exact factor (2 C_ik, or +-2) times one affine form of the box (u_d, the
// offset of cable e or of the pair), enclosed by midrad::affine and midrad::scale (interval.hpp,
// where their rounding is bounded). The same ranges as equation_gradient over the box, without
// interval arithmetic's per-operation rounding, branches and the splitting of each entry after.

// The bounds equation_gradient_midrad and equation_value_midrad need for md (sums of at most
// f + 1 terms, and of 3 squares).
inline const midrad::SumBound& equation_sum_bound(const FKModel& md) { return midrad::sum_bound(std::max(md.f + 1, 3)); }

// u_d of equation e (cable offset, or P_p - P_q for a pair) over xm +- xr, into um +- ur.
CDPRKIT_INLINE void equation_offset_midrad(const FKModel& md, int e, int d, const double* xm, const double* xr,
                                           const midrad::SumBound& b, double& um, double& ur) {
    double c[4], vm[4], vr[4];
    int count = 0;
    double offset = 0.0;
    if (e < md.m) {
        for (const auto& t : md.terms[e]) {  // at most f <= 4 terms
            c[count] = t.second;
            vm[count] = xm[3 * t.first + d];
            vr[count++] = xr[3 * t.first + d];
        }
        offset = -md.anchors[3 * e + d];
    } else {
        const auto& pq = md.pairs[e - md.m];
        c[0] = 1.0, c[1] = -1.0;
        vm[0] = xm[3 * pq[0] + d], vm[1] = xm[3 * pq[1] + d];
        vr[0] = xr[3 * pq[0] + d], vr[1] = xr[3 * pq[1] + d];
        count = 2;
    }
    midrad::affine(count, c, vm, vr, offset, b, um, ur);
}

// Row e of the Jacobian (n entries, zeros included) over the box xm +- xr: gm +- gr.
CDPRKIT_INLINE void equation_gradient_midrad(const FKModel& md, int e, const double* xm, const double* xr,
                                             const midrad::SumBound& b, double* gm, double* gr) {
    for (int j = 0; j < md.n; ++j) gm[j] = gr[j] = 0.0;
    for (int d = 0; d < 3; ++d) {
        double um, ur;
        equation_offset_midrad(md, e, d, xm, xr, b, um, ur);
        if (e < md.m) {
            for (const auto& t : md.terms[e])
                midrad::scale(2.0 * t.second, um, ur, gm[3 * t.first + d], gr[3 * t.first + d]);
        } else {
            const auto& pq = md.pairs[e - md.m];
            midrad::scale(2.0, um, ur, gm[3 * pq[0] + d], gr[3 * pq[0] + d]);
            midrad::scale(-2.0, um, ur, gm[3 * pq[1] + d], gr[3 * pq[1] + d]);
        }
    }
}

// g_e over xm +- xr (at a point: xr = 0): gm +- gr.
CDPRKIT_INLINE void equation_value_midrad(const FKModel& md, int e, const double* xm, const double* xr,
                                          const midrad::SumBound& b, double& gm, double& gr) {
    double um[3], ur[3];
    for (int d = 0; d < 3; ++d) equation_offset_midrad(md, e, d, xm, xr, b, um[d], ur[d]);
    midrad::sum_squares(3, um, ur, b, gm, gr);
}

// u_c of equation e at the point x, into um +- ur: midrad::affine with radius 0 (the sum, and the
// bound of its rounding from the sum of the terms' magnitudes), without the radius terms.
CDPRKIT_INLINE void equation_offset_point(const FKModel& md, int e, int c, const double* x, const midrad::SumBound& b,
                                          double& um, double& ur) {
    double size;
    if (e < md.m) {
        um = -md.anchors[3 * e + c];
        size = std::fabs(um);
        for (const auto& t : md.terms[e]) {
            const double v = t.second * x[3 * t.first + c];
            um += v;
            size += std::fabs(v);
        }
    } else {
        const auto& pq = md.pairs[e - md.m];
        um = x[3 * pq[0] + c] - x[3 * pq[1] + c];
        size = std::fabs(x[3 * pq[0] + c]) + std::fabs(x[3 * pq[1] + c]);
    }
    ur = midrad::radius_up_row(b.g * size, b);
}

// g_e from its three offsets at a point (equation_offset_point): gm +- gr.
CDPRKIT_INLINE void equation_value_from_offsets(const double* um, const double* ur, const midrad::SumBound& b,
                                                double& gm, double& gr) {
    midrad::sum_squares(3, um, ur, b, gm, gr);
}

// g_e at the point x: gm +- gr (equation_value_midrad with radius 0, the same bits).
CDPRKIT_INLINE void equation_value_point(const FKModel& md, int e, const double* x, const midrad::SumBound& b,
                                         double& gm, double& gr) {
    double um[3], ur[3];
    for (int c = 0; c < 3; ++c) equation_offset_point(md, e, c, x, b, um[c], ur[c]);
    equation_value_from_offsets(um, ur, b, gm, gr);
}

// Row e of the Jacobian in plain double (gm, n entries, zeros included) from its three offsets
// um at a point (equation_offset_point, whose radii ur go with it): each entry is an exact factor
// (2 C_ek, or +-2) times one offset, so |J_e(x) - gm| <= |factor| ur_c + u |gm| (one rounding of
// the product; row_deviation_bound and linear_part_radius bound the two parts).
CDPRKIT_INLINE void equation_gradient_from_offsets(const FKModel& md, int e, const double* um, double* gm) {
    for (int j = 0; j < md.n; ++j) gm[j] = 0.0;
    for (int c = 0; c < 3; ++c) {
        if (e < md.m) {
            for (const auto& t : md.terms[e]) gm[3 * t.first + c] = (2.0 * t.second) * um[c];
        } else {
            const auto& pq = md.pairs[e - md.m];
            gm[3 * pq[0] + c] = 2.0 * um[c];
            gm[3 * pq[1] + c] = -2.0 * um[c];
        }
    }
}

// An upper bound of |J_e(x) - gm| d over every x with |x - xt| <= d (d >= 0, n values), for ur
// from equation_offset_point at xt and gm from equation_gradient_from_offsets, except the
// products' rounding u |gm| d (the caller's): g_e is quadratic, so J_e(x) - J_e(xt) =
// H_e (x - xt) with the constant Hessian H_e, and
//   |J_e(x) - gm| d <= d^T |H_e| d + sum_c ur_c |factors of u_c| d + u |gm| d.
// For a cable H_e = 2 (c c^T) (x) I_3 with c_k = C_ek, for a pair 2 [I -I; -I I] on its two points,
// so with w_c = sum_k |C_ek| d_k,c (or d_p,c + d_q,c) the first two terms are 2 sum_c w_c (w_c + ur_c).
// At most 11 roundings on each term's path, which b's safety factor covers (b = equation_sum_bound:
// k >= 3, gamma_{k+8} >= gamma_11).
CDPRKIT_INLINE double row_deviation_bound(const FKModel& md, int e, const double* d, const double* ur,
                                          const midrad::SumBound& b) {
    double s = 0.0;
    for (int c = 0; c < 3; ++c) {
        double w = 0.0;
        if (e < md.m) {
            for (const auto& t : md.terms[e]) w += std::fabs(t.second) * d[3 * t.first + c];
        } else {
            const auto& pq = md.pairs[e - md.m];
            w = d[3 * pq[0] + c] + d[3 * pq[1] + c];
        }
        s += w * (w + ur[c]);
    }
    return midrad::radius_up_row(2.0 * s, b);
}

// h * det[P2 - P1, P3 - P1, P4 - P1] over a box (f = 4).
inline Interval orientation(const FKModel& md, const Interval* x) {
    Interval c[3][3];
    for (int k = 1; k < 4; ++k)
        for (int d = 0; d < 3; ++d) c[k - 1][d] = x[3 * k + d] - x[d];
    Interval det = detail::det3(c[0], c[1], c[2]);
    return md.handedness > 0 ? det : -det;
}

// ---- targets of one solve ----------------------------------------------------------------------

// Targets T_e of every equation: cable i must have a length in [l_i - e_i, l_i + e_i] with
// e_i = tolerance + model_error_i + affine_defect_i * position_bound (the last two make the
// double-precision C exact for the real platform; they are of the order of 1e-15 m), and the
// distance of each pair must lie within pair_slack of the platform's ||b_p - b_q|| (pair_slack = 0:
// exactly the platform's distance, enclosed).
// make_targets fills T (resized to M: no allocation once it has the capacity); cable_targets and
// pair_targets fill its two parts, T[0 .. m) and T[m .. M), the second depending on the model and
// pair_slack only (a workspace computes it once: fill_problem).
inline void cable_targets(const FKModel& md, const double* lengths, double tolerance, double position_bound,
                          Interval* T) {
    const Interval positive(0.0, std::numeric_limits<double>::infinity());
    for (int i = 0; i < md.m; ++i) {
        Interval eps = Interval(tolerance) + Interval(md.model_error[i]) +
                       Interval(md.affine_defect[i]) * Interval(position_bound);
        Interval L(lengths[i]);
        Interval range = hull(L - Interval(eps.hi), L + Interval(eps.hi));
        T[i] = sqr(intersect(range, positive));
    }
}

inline void pair_targets(const FKModel& md, double pair_slack, Interval* T) {
    const Interval positive(0.0, std::numeric_limits<double>::infinity());
    for (int j = 0; j < md.npairs; ++j) {
        if (pair_slack > 0.0) {
            Interval d = sqrt(md.pair_targets[j]);
            T[md.m + j] = sqr(intersect(hull(d - Interval(pair_slack), d + Interval(pair_slack)), positive));
        } else {
            T[md.m + j] = md.pair_targets[j];
        }
    }
}

inline void make_targets(const FKModel& md, const double* lengths, double tolerance, double pair_slack,
                         double position_bound, std::vector<Interval>& T) {
    T.resize(md.M);
    cable_targets(md, lengths, tolerance, position_bound, T.data());
    pair_targets(md, pair_slack, T.data());
}

inline std::vector<Interval> make_targets(const FKModel& md, const double* lengths, double tolerance,
                                          double pair_slack, double position_bound) {
    std::vector<Interval> T;
    make_targets(md, lengths, tolerance, pair_slack, position_bound, T);
    return T;
}

// ---- region of poses -> box of reference points --------------------------------------------------

// Interval rotation Rx(a) Ry(b) Rz(c) (row-major) over an angle box.
inline void rotation_xyz(const Interval* ang, Interval* R) {
    Interval ca = cos(ang[0]), cb = cos(ang[1]), cc = cos(ang[2]);
    Interval sa = sin(ang[0]), sb = sin(ang[1]), sc = sin(ang[2]);
    R[0] = cb * cc;
    R[1] = -(cb * sc);
    R[2] = sb;
    R[3] = ca * sc + sa * sb * cc;
    R[4] = ca * cc - sa * sb * sc;
    R[5] = -(sa * cb);
    R[6] = sa * sc - ca * sb * cc;
    R[7] = sa * cc + ca * sb * sc;
    R[8] = ca * cb;
}

// Enclosure of P_k = r + R(angles) b_k over a position box and an XYZ angle box (radians). The
// angle box is split into `split`^3 parts to reduce the overestimation of the rotation.
inline Box region_box(const FKModel& md, const double* pos_lo, const double* pos_hi, const double* ang_lo,
                      const double* ang_hi, int split = 4) {
    Box out(md.n, Interval::empty());
    split = std::max(1, split);
    Interval r[3];
    for (int d = 0; d < 3; ++d) r[d] = Interval(pos_lo[d], pos_hi[d]);
    for (int ia = 0; ia < split; ++ia)
        for (int ib = 0; ib < split; ++ib)
            for (int ic = 0; ic < split; ++ic) {
                int idx[3] = {ia, ib, ic};
                Interval ang[3];
                for (int d = 0; d < 3; ++d) {
                    double w = (ang_hi[d] - ang_lo[d]) / split;
                    double lo = idx[d] == 0 ? ang_lo[d] : ang_lo[d] + idx[d] * w;
                    double hi = idx[d] == split - 1 ? ang_hi[d] : ang_lo[d] + (idx[d] + 1) * w;
                    ang[d] = Interval(lo, hi);  // overlapping or not, the parts cover the box
                    if (idx[d] > 0) ang[d].lo = rounding::next_down(ang[d].lo);
                }
                Interval R[9];
                rotation_xyz(ang, R);
                for (int k = 0; k < md.f; ++k)
                    for (int d = 0; d < 3; ++d) {
                        Interval v = r[d];
                        for (int j = 0; j < 3; ++j) v += R[3 * d + j] * Interval(md.body[3 * k + j]);
                        out[3 * k + d] = hull(out[3 * k + d], v);
                    }
            }
    return out;
}

// Enclosure of the platform position r over a box of reference points (the map from reference
// points to the origin uses the cross product, so it holds for any proper rigid placement).
inline void position_enclosure(const FKModel& md, const Box& x, Interval* r) {
    Interval d1[3], d2[3], nw[3];
    for (int d = 0; d < 3; ++d) {
        d1[d] = x[3 + d] - x[d];
        d2[d] = x[6 + d] - x[d];
    }
    detail::cross(d1, d2, nw);
    for (int d = 0; d < 3; ++d) {
        r[d] = x[d] + md.origin[0] * d1[d] + md.origin[1] * d2[d] + md.origin[2] * nw[d];
        r[d] = r[d] + Interval(-md.origin_defect, md.origin_defect);
    }
}

// ---- rigid poses: the cable equations over (position, XYZ angles) --------------------------------

// Cable i's platform point in the reference-point form, for a rigid pose (r, R):
// sum_k C_ik (r + R b_k) = s_i r + R q_i with s_i = sum_k C_ik, q_i = sum_k C_ik b_k (enclosed), so
// g_i(u) = || s_i r + R(angles) q_i - a_i ||^2 is equation i of the model at that pose. u = (r, angles).
struct PoseCables {
    std::vector<Interval> s;  // m
    std::vector<Interval> q;  // m x 3
    // The same as balls, with the anchors, four cables a group (the last padded with its last
    // cable), for pose_equations' four-cable loop: per group s, q (3) and a (3), each as its four
    // midpoints then its four radii (56 doubles; plain doubles, so that no allocation needs more
    // than the default alignment).
    std::vector<double> by_four;
};

inline PoseCables pose_cables(const FKModel& md) {
    PoseCables pc;
    pc.s.assign(md.m, Interval(0.0));
    pc.q.assign(3 * md.m, Interval(0.0));
    for (int i = 0; i < md.m; ++i)
        for (const auto& t : md.terms[i]) {
            pc.s[i] += Interval(t.second);
            for (int d = 0; d < 3; ++d) pc.q[3 * i + d] += Interval(t.second) * Interval(md.body[3 * t.first + d]);
        }
    pc.by_four.assign(56 * std::size_t((md.m + 3) / 4), 0.0);
    for (int first = 0; first < md.m; first += 4) {
        double* group = pc.by_four.data() + 56 * (first / 4);
        auto put = [&](int value, int lane, const midrad::Ball& b) {
            group[8 * value + lane] = b.m;
            group[8 * value + 4 + lane] = b.r;
        };
        for (int lane = 0; lane < 4; ++lane) {
            const int i = std::min(first + lane, md.m - 1);
            put(0, lane, midrad::Ball(pc.s[i]));
            for (int d = 0; d < 3; ++d) {
                put(1 + d, lane, midrad::Ball(pc.q[3 * i + d]));
                put(4 + d, lane, midrad::Ball(md.anchors[3 * i + d]));
            }
        }
    }
    return pc;
}

namespace detail {
inline double sin_of(double v) { return std::sin(v); }
inline double cos_of(double v) { return std::cos(v); }
inline Interval sin_of(const Interval& v) { return sin(v); }
inline Interval cos_of(const Interval& v) { return cos(v); }
inline midrad::Ball sin_of(const midrad::Ball& v) { return midrad::Ball(sin(v.interval())); }
inline midrad::Ball cos_of(const midrad::Ball& v) { return midrad::Ball(cos(v.interval())); }

// R = Rx(a) Ry(b) Rz(c) (row-major 3 x 3) from the sines and cosines of the angles, written out:
// no product with the zeros and ones of the three factors (each would cost an interval product and
// widen by an ulp). cs: cos a, sin a, cos b, sin b, cos c, sin c.
template <class T>
void rotation_from(const T* cs, T* R) {
    const T &ca = cs[0], &sa = cs[1], &cb = cs[2], &sb = cs[3], &cc = cs[4], &sc = cs[5];
    const T sa_sb = sa * sb, ca_sb = ca * sb;
    R[0] = cb * cc;
    R[1] = -(cb * sc);
    R[2] = sb;
    R[3] = ca * sc + sa_sb * cc;
    R[4] = ca * cc - sa_sb * sc;
    R[5] = -(sa * cb);
    R[6] = sa * sc - ca_sb * cc;
    R[7] = sa * cc + ca_sb * sc;
    R[8] = ca * cb;
}

// Two enclosures of one real number: their intersection (in double, the first value).
inline double tighter(double a, double) { return a; }
inline Interval tighter(const Interval& a, const Interval& b) { return intersect(a, b); }
inline midrad::Ball tighter(const midrad::Ball& a, const midrad::Ball& b) { return midrad::intersect(a, b); }
#ifdef CDPRKIT_VECTOR4
inline midrad::Ball4 tighter(const midrad::Ball4& a, const midrad::Ball4& b) { return midrad::intersect(a, b); }
#endif

// dR/db for R = Rx(a) Ry(b) Rz(c), written out: Rx (dRy/db) Rz (R from rotation_from).
template <class T>
void rotation_dy(const T* cs, const T* R, T* D) {
    const T &ca = cs[0], &sa = cs[1], &sb = cs[3], &cc = cs[4], &sc = cs[5];
    D[0] = -(sb * cc);
    D[1] = sb * sc;
    D[2] = cs[2];
    D[3] = -(R[5] * cc);  // sa cb cc
    D[4] = R[5] * sc;     // -sa cb sc
    D[5] = sa * sb;
    D[6] = -(R[8] * cc);  // -ca cb cc
    D[7] = R[8] * sc;     // ca cb sc
    D[8] = -(ca * sb);
}

// dR_k q for the three angles: dR/da = [e_x]x R (so (0, -(Rq)_z, (Rq)_y)), dR/db = D (rotation_dy),
// dR/dc = R [e_z]x (columns R e_y, -R e_x, 0).
template <class T>
CDPRKIT_INLINE void rotation_derivatives_times(const T*, const T* R, const T* D, const T* q, const T* Rq, T (*out)[3]) {
    out[0][0] = T(0.0);
    out[0][1] = -Rq[2];
    out[0][2] = Rq[1];
    for (int d = 0; d < 3; ++d) {
        out[1][d] = D[3 * d] * q[0] + D[3 * d + 1] * q[1] + D[3 * d + 2] * q[2];
        out[2][d] = R[3 * d + 1] * q[0] - R[3 * d] * q[1];
    }
}

template <class T>
void sines_cosines(const T* ang, T* cs) {
    for (int k = 0; k < 3; ++k) {
        cs[2 * k] = cos_of(ang[k]);
        cs[2 * k + 1] = sin_of(ang[k]);
    }
}

// One cable's g_i and (when J is given) its Jacobian row (6 values), from the pose's position u
// (3 values), the sines and cosines cs, R and dR/db of its angles, and the cable's s_i, q_i and
// anchor a_i. T: a scalar type, or four balls (four cables at once, the same operations per lane).
template <class T>
CDPRKIT_INLINE void cable_pose_equation(const T* u, const T* cs, const T* R, const T* dRy, const T& s, const T* q,
                                        const T* a, T& g, T* J) {
    const T two(2.0);
    T p[3], Rq[3];
    for (int d = 0; d < 3; ++d) {
        p[d] = s * u[d] - a[d];
        Rq[d] = R[3 * d] * q[0] + R[3 * d + 1] * q[1] + R[3 * d + 2] * q[2];
    }
    const T w[3] = {p[0] + Rq[0], p[1] + Rq[1], p[2] + Rq[2]};
    g = square(w[0]) + square(w[1]) + square(w[2]);
    if (!J) return;
    const T s2 = two * s;
    for (int d = 0; d < 3; ++d) J[d] = s2 * w[d];
    // Two forms of the same real number, 2 n_k . (R q x p) and 2 w . (dR_k q): over a box each
    // loses to dependency differently, so the interval Jacobian is their intersection.
    const T c[3] = {Rq[1] * p[2] - Rq[2] * p[1], Rq[2] * p[0] - Rq[0] * p[2], Rq[0] * p[1] - Rq[1] * p[0]};
    T dq[3][3];
    rotation_derivatives_times(cs, R, dRy, q, Rq, dq);
    for (int k = 0; k < 3; ++k) {
        const T b = two * (w[0] * dq[k][0] + w[1] * dq[k][1] + w[2] * dq[k][2]);
        const T a = k == 0 ? two * c[0]
                    : k == 1 ? two * (cs[0] * c[1] + cs[1] * c[2])
                             : two * (R[2] * c[0] + R[5] * c[1] + R[8] * c[2]);
        J[3 + k] = tighter(a, b);
    }
}

#ifdef CDPRKIT_VECTOR4
// The cable loop of pose_equations<Ball> four cables at a time (pc.by_four; the padded lanes of
// the last group are dropped): the same bits as the scalar loop, about a third of its time. Its own AVX2 clone, as the kernels of interval.hpp.
CDPRKIT_VECTOR_KERNEL
inline void ball_cables_by_four(const FKModel& md, const PoseCables& pc, const midrad::Ball* u, const midrad::Ball* cs,
                                const midrad::Ball* R, const midrad::Ball* dRy, midrad::Ball* g, midrad::Ball* J) {
    using midrad::Ball;
    using midrad::Ball4;
    Ball4 u4[3], cs4[6], R4[9], dRy4[9];
    for (int d = 0; d < 3; ++d) u4[d] = u[d];
    for (int k = 0; k < 6; ++k) cs4[k] = cs[k];
    for (int k = 0; k < 9; ++k) R4[k] = R[k];
    if (J)
        for (int k = 0; k < 9; ++k) dRy4[k] = dRy[k];
    for (int first = 0; first < md.m; first += 4) {
        const double* group = pc.by_four.data() + 56 * (first / 4);  // s, q, a (pose_cables)
        Ball4 v[7], g4, J4[6];
        for (int k = 0; k < 7; ++k) v[k] = Ball4(load4(group + 8 * k), load4(group + 8 * k + 4));
        cable_pose_equation<Ball4>(u4, cs4, R4, dRy4, v[0], v + 1, v + 4, g4, J ? J4 : nullptr);
        for (int lane = 0; lane < 4 && first + lane < md.m; ++lane) {
            const int i = first + lane;
            g[i] = g4.lane(lane);
            if (J)
                for (int k = 0; k < 6; ++k) J[i * 6 + k] = J4[k].lane(lane);
        }
    }
}
#endif
}  // namespace detail

// g_i(u) for every cable (m values) and, when J is given, the Jacobian dg/du (m x 6, row-major),
// in double or over a box of poses (Interval, or midrad::Ball on the enclose path), in one pass
// with one rotation (and one dR/db) for all cables: w_i = p_i + R q_i with p_i = s_i r - a_i,
// dg/dr = 2 s_i w_i, dg/dangle_k = 2 w_i . (dR_k q_i) = 2 n_k . (R q_i x p_i) (dR_k = [n_k]x R,
// n = e_x, Rx e_y, Rx Ry e_z; the R q_i x R q_i term is zero). Every interval (or ball) value
// encloses its real value at every pose of the box, so the results enclose g and its Jacobian
// there (tests/test_pose_equations.py). Balls go four cables at a time where the compiler has
// vector types (by_four = false: one at a time, the same bits; for the tests).
template <class T, bool by_four = true>
void pose_equations(const FKModel& md, const PoseCables& pc, const T* u, T* g, T* J = nullptr) {
    auto val = [](const Interval& v) -> T {
        if constexpr (std::is_same_v<T, double>) return v.mid();
        else return T(v);  // an Interval, or the ball around it
    };
    T cs[6], R[9], dRy[9];
    detail::sines_cosines(u + 3, cs);
    detail::rotation_from(cs, R);
    if (J) detail::rotation_dy(cs, R, dRy);
#ifdef CDPRKIT_VECTOR4
    if constexpr (std::is_same_v<T, midrad::Ball> && by_four) {
        detail::ball_cables_by_four(md, pc, u, cs, R, dRy, g, J);
        return;
    }
#endif
    for (int i = 0; i < md.m; ++i) {
        T q[3], a[3];
        const T s = val(pc.s[i]);
        for (int d = 0; d < 3; ++d) {
            q[d] = val(pc.q[3 * i + d]);
            a[d] = T(md.anchors[3 * i + d]);
        }
        detail::cable_pose_equation<T>(u, cs, R, dRy, s, q, a, g[i], J ? J + i * 6 : nullptr);
    }
}

// Reference points P_k = r + R b_k (f x 3) of a pose, in double or over a box of poses.
template <class T>
void pose_points(const FKModel& md, const T* u, T* P) {
    T cs[6], R[9];
    detail::sines_cosines(u + 3, cs);
    detail::rotation_from(cs, R);
    for (int k = 0; k < md.f; ++k)
        for (int d = 0; d < 3; ++d) {
            T v = u[d];
            for (int j = 0; j < 3; ++j) v = v + R[3 * d + j] * T(md.body[3 * k + j]);
            P[3 * k + d] = v;
        }
}

// A pose (r, XYZ angles) near rigid reference points x (double; any pose near them will do as a
// starting point): R from the frames (P2 - P1, P3 - P1, normal) and (b2 - b1, b3 - b1, normal).
inline void points_pose(const FKModel& md, const double* x, double* u) {
    auto frame = [](const double* p1, const double* p2, const double* p3, double F[9]) {
        double e1[3], e2[3], e3[3];
        for (int d = 0; d < 3; ++d) e1[d] = p2[d] - p1[d];
        double n1 = std::sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]);
        for (double& v : e1) v /= n1;
        for (int d = 0; d < 3; ++d) e2[d] = p3[d] - p1[d];
        double dot = e1[0] * e2[0] + e1[1] * e2[1] + e1[2] * e2[2];
        for (int d = 0; d < 3; ++d) e2[d] -= dot * e1[d];
        double n2 = std::sqrt(e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2]);
        for (double& v : e2) v /= n2;
        e3[0] = e1[1] * e2[2] - e1[2] * e2[1];
        e3[1] = e1[2] * e2[0] - e1[0] * e2[2];
        e3[2] = e1[0] * e2[1] - e1[1] * e2[0];
        for (int d = 0; d < 3; ++d) F[3 * d] = e1[d], F[3 * d + 1] = e2[d], F[3 * d + 2] = e3[d];  // columns
    };
    double W[9], B[9], R[9];
    frame(x, x + 3, x + 6, W);
    frame(md.body.data(), md.body.data() + 3, md.body.data() + 6, B);
    for (int i = 0; i < 3; ++i)  // R = W B^T
        for (int j = 0; j < 3; ++j) R[3 * i + j] = W[3 * i] * B[3 * j] + W[3 * i + 1] * B[3 * j + 1] + W[3 * i + 2] * B[3 * j + 2];
    for (int d = 0; d < 3; ++d) {  // r = P1 - R b1
        u[d] = x[d];
        for (int j = 0; j < 3; ++j) u[d] -= R[3 * d + j] * md.body[j];
    }
    u[4] = std::asin(std::max(-1.0, std::min(1.0, R[2])));
    u[3] = std::atan2(-R[5], R[8]);
    u[5] = std::atan2(-R[1], R[0]);
}

}  // namespace cdprkit
