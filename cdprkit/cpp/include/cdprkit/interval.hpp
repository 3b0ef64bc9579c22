// Interval arithmetic with outward rounding. THE ONLY PLACE IN cdprkit WHERE ROUNDING IS HANDLED.
//
// Scheme: every operation is computed in the default IEEE round-to-nearest mode and the result is
// then widened by one ulp in each direction (next_down / next_up). IEEE 754 requires +, -, *, /
// and sqrt to be correctly rounded, so the exact real result lies strictly between the two
// neighbours of the rounded one: the widened interval always contains it. That holds in every
// rounding mode (a directed mode also returns one of the two doubles around the exact result), so
// nothing here depends on the FPU rounding mode, and the code must never be compiled with -ffast-math (which would let the
// compiler re-associate or contract operations); CMakeLists.txt adds -fno-fast-math and
// -ffp-contract=off for that reason.
//
// sin and cos (used only to enclose a pose region, never in the equations) rely on the C library
// being accurate to within one ulp (glibc documents <= 1 ulp for sin/cos on x86-64); the result is
// widened by two ulps and clamped to [-1, 1], and the extrema are added whenever a multiple of
// pi/2 might lie in the argument interval (a conservative test, so at worst the result is wider).
//
// Representation: [lo, hi] with lo <= hi; lo may be -inf and hi +inf. The empty set is any
// interval with !(lo <= hi) (canonically [+inf, -inf]); every operation maps empty to empty. An
// empty box is a normal result of a contractor and means "no solution here".
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include "cdprkit/simd.hpp"
#include "cdprkit/small_vector.hpp"

namespace cdprkit {

namespace rounding {

// The next double above x (x itself for +inf and NaN); bit arithmetic, same result as
// std::nextafter(x, +inf) but always inlined and without branches (it is on the hot path of every
// operation, where the signs of the bounds vary and a branch on them is often mispredicted).
CDPRKIT_INLINE double next_up(double x) {
    std::uint64_t bits;
    std::memcpy(&bits, &x, sizeof bits);
    // -0 becomes +0, whose successor is the smallest subnormal (a comparison, not x + 0, which
    // keeps -0 when rounding downwards).
    bits &= ~(std::uint64_t(x == 0.0) << 63);
    bits += 1 - ((bits >> 63) << 1);  // away from zero if positive (+1), towards it if negative (-1)
    double up;
    std::memcpy(&up, &bits, sizeof bits);
    return x < std::numeric_limits<double>::infinity() ? up : x;  // +inf and NaN stay
}

CDPRKIT_INLINE double next_down(double x) { return -next_up(-x); }

// next_up for a bound that is >= 0 or NaN (a radius), without branches: the double above |x|
// (denorm_min for 0). +inf gives NaN, which every user of a radius treats as "not finite" anyway.
CDPRKIT_INLINE double next_up_radius(double x) {
    x = std::fabs(x);  // -0 to +0
    std::uint64_t bits;
    std::memcpy(&bits, &x, sizeof bits);
    bits += 1;
    std::memcpy(&x, &bits, sizeof bits);
    return x;
}

}  // namespace rounding

struct Interval {
    double lo, hi;

    Interval() : lo(0.0), hi(0.0) {}
    Interval(double v) : lo(v), hi(v) {}  // NOLINT: a double is the point interval [v, v]
    Interval(double l, double h) : lo(l), hi(h) {}

    static Interval empty() {
        return {std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
    }
    static Interval entire() {
        return {-std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
    }
    // [lo, hi] widened by one ulp each way: encloses any real number whose rounded value is in [lo, hi].
    CDPRKIT_INLINE static Interval outward(double l, double h) { return {rounding::next_down(l), rounding::next_up(h)}; }

    bool is_empty() const { return !(lo <= hi); }
    double mid() const {
        if (lo == -hi) return 0.0;
        if (std::isinf(lo) || std::isinf(hi)) return std::isinf(lo) ? (std::isinf(hi) ? 0.0 : hi) : lo;
        double m = 0.5 * lo + 0.5 * hi;  // no overflow; may be off by an ulp, clamped into [lo, hi]
        return std::min(std::max(m, lo), hi);
    }
    // Width rounded upwards (an upper bound of hi - lo), used for decisions, never for enclosures.
    double width() const { return is_empty() ? 0.0 : rounding::next_up(hi - lo); }
    double rad() const { return 0.5 * width(); }
    double mag() const { return std::max(std::fabs(lo), std::fabs(hi)); }
    double mig() const { return (lo <= 0.0 && hi >= 0.0) ? 0.0 : std::min(std::fabs(lo), std::fabs(hi)); }
    bool contains(double v) const { return lo <= v && v <= hi; }
    bool contains_zero() const { return lo <= 0.0 && 0.0 <= hi; }
    bool subset_of(const Interval& o) const { return is_empty() || (o.lo <= lo && hi <= o.hi); }
    // Strict inclusion in the interior of o (for the existence and uniqueness tests).
    bool interior_of(const Interval& o) const { return is_empty() || (o.lo < lo && hi < o.hi); }
    bool disjoint(const Interval& o) const { return is_empty() || o.is_empty() || hi < o.lo || o.hi < lo; }
};

CDPRKIT_INLINE Interval intersect(const Interval& a, const Interval& b) {
    Interval r(std::max(a.lo, b.lo), std::min(a.hi, b.hi));
    return r.is_empty() ? Interval::empty() : r;
}
CDPRKIT_INLINE Interval hull(const Interval& a, const Interval& b) {
    if (a.is_empty()) return b;
    if (b.is_empty()) return a;
    return {std::min(a.lo, b.lo), std::max(a.hi, b.hi)};
}

CDPRKIT_INLINE Interval operator-(const Interval& a) {
    if (a.is_empty()) return a;
    return {-a.hi, -a.lo};  // exact
}

CDPRKIT_INLINE Interval operator+(const Interval& a, const Interval& b) {
    if (a.is_empty() || b.is_empty()) return Interval::empty();
    return Interval::outward(a.lo + b.lo, a.hi + b.hi);
}

CDPRKIT_INLINE Interval operator-(const Interval& a, const Interval& b) {
    if (a.is_empty() || b.is_empty()) return Interval::empty();
    return Interval::outward(a.lo - b.hi, a.hi - b.lo);
}

namespace detail {
// Product of two bounds with 0 * inf = 0 (the bound of a product of sets, IEEE 1788 convention).
CDPRKIT_INLINE double mul_bound(double x, double y) { return (x == 0.0 || y == 0.0) ? 0.0 : x * y; }
}  // namespace detail

CDPRKIT_INLINE Interval operator*(const Interval& a, const Interval& b) {
    if (a.is_empty() || b.is_empty()) return Interval::empty();
    if ((a.lo == 0.0 && a.hi == 0.0) || (b.lo == 0.0 && b.hi == 0.0))
        return Interval(0.0);  // an exact zero factor gives an exact zero
    double p1 = a.lo * b.lo, p2 = a.lo * b.hi, p3 = a.hi * b.lo, p4 = a.hi * b.hi;
    // Plain products unless one is 0 * inf (NaN: the sum shows it; so does inf - inf, harmlessly).
    // Where they differ from mul_bound's it is only in the sign of a zero, which outward rounds
    // the same way (next_up(+-0) = the smallest subnormal): the same result, with fewer branches.
    if (std::isnan(p1 + p2 + p3 + p4)) {
        p1 = detail::mul_bound(a.lo, b.lo), p2 = detail::mul_bound(a.lo, b.hi);
        p3 = detail::mul_bound(a.hi, b.lo), p4 = detail::mul_bound(a.hi, b.hi);
    }
    double l = std::min(std::min(p1, p2), std::min(p3, p4));
    double h = std::max(std::max(p1, p2), std::max(p3, p4));
    return Interval::outward(l, h);
}

// Scalar times interval (a double is exact, so only the two products are rounded).
CDPRKIT_INLINE Interval operator*(double s, const Interval& a) {
    if (a.is_empty()) return a;
    if (s == 0.0) return Interval(0.0);
    double l = detail::mul_bound(s, a.lo), h = detail::mul_bound(s, a.hi);
    return s > 0.0 ? Interval::outward(l, h) : Interval::outward(h, l);
}
inline Interval operator*(const Interval& a, double s) { return s * a; }

// Division. When the divisor contains 0 the result is the whole real line (sound, and the callers
// only divide by intervals that exclude 0 when they want a contraction).
inline Interval operator/(const Interval& a, const Interval& b) {
    if (a.is_empty() || b.is_empty()) return Interval::empty();
    if (b.contains_zero()) return Interval::entire();
    if (!(std::isfinite(a.lo) && std::isfinite(a.hi) && std::isfinite(b.lo) && std::isfinite(b.hi))) {
        // Unbounded operands only arise from entire() intermediate results; stay sound and simple.
        return Interval::entire();
    }
    double q1 = a.lo / b.lo, q2 = a.lo / b.hi, q3 = a.hi / b.lo, q4 = a.hi / b.hi;
    return Interval::outward(std::min(std::min(q1, q2), std::min(q3, q4)),
                             std::max(std::max(q1, q2), std::max(q3, q4)));
}
// Interval divided by a nonzero double (the whole line when s is 0 or a is unbounded).
CDPRKIT_INLINE Interval div(const Interval& a, double s) {
    if (a.is_empty()) return a;
    if (s == 0.0 || !(std::isfinite(a.lo) && std::isfinite(a.hi))) return Interval::entire();
    double l = a.lo / s, h = a.hi / s;
    return s > 0.0 ? Interval::outward(l, h) : Interval::outward(h, l);
}
inline Interval operator/(const Interval& a, double s) { return div(a, s); }

inline Interval& operator+=(Interval& a, const Interval& b) { return a = a + b; }
inline Interval& operator-=(Interval& a, const Interval& b) { return a = a - b; }
inline Interval& operator*=(Interval& a, const Interval& b) { return a = a * b; }

CDPRKIT_INLINE Interval sqr(const Interval& a) {
    if (a.is_empty()) return a;
    double m = a.mig(), M = a.mag();
    double l = m * m, h = M * M;
    return {m == 0.0 ? 0.0 : std::max(0.0, rounding::next_down(l)), rounding::next_up(h)};
}

// Square root of the non-negative part (empty if a < 0 entirely).
CDPRKIT_INLINE Interval sqrt(const Interval& a) {
    Interval p = intersect(a, Interval(0.0, std::numeric_limits<double>::infinity()));
    if (p.is_empty()) return p;
    double l = std::sqrt(p.lo), h = std::sqrt(p.hi);
    return {l == 0.0 ? 0.0 : std::max(0.0, rounding::next_down(l)), rounding::next_up(h)};
}

// Backward projection of z = x^2: the part of x compatible with z (both square-root branches).
inline Interval sqr_backward(const Interval& z, const Interval& x) {
    Interval r = sqrt(z);
    if (r.is_empty()) return r;
    Interval pos = intersect(x, r), neg = intersect(x, -r);
    return hull(pos, neg);
}

namespace detail {
// Widen a libm sin/cos value by two ulps each way and clamp to [-1, 1].
inline Interval trig_point(double v) {
    double l = rounding::next_down(rounding::next_down(v)), h = rounding::next_up(rounding::next_up(v));
    return {std::max(-1.0, l), std::min(1.0, h)};
}
// Whether an integer k with k*pi/2 (k = 4j + phase) could lie in [a, b]. Conservative: the
// quotient a/(pi/2) is computed in double and the range is widened, so a "maybe" answers true.
inline bool may_contain_quarter_turn(double a, double b, int phase) {
    const double half_pi = 1.5707963267948966;
    double qa = a / half_pi, qb = b / half_pi;
    double slack = 1e-9 * (1.0 + std::max(std::fabs(qa), std::fabs(qb)));
    double k = std::ceil((qa - slack - phase) / 4.0);
    return 4.0 * k + phase <= qb + slack;
}
}  // namespace detail

inline Interval cos(const Interval& a) {
    if (a.is_empty()) return a;
    if (!(std::isfinite(a.lo) && std::isfinite(a.hi)) || a.hi - a.lo >= 6.0) return {-1.0, 1.0};
    Interval r = hull(detail::trig_point(std::cos(a.lo)), detail::trig_point(std::cos(a.hi)));
    if (detail::may_contain_quarter_turn(a.lo, a.hi, 0)) r.hi = 1.0;   // cos(2 pi j) = 1
    if (detail::may_contain_quarter_turn(a.lo, a.hi, 2)) r.lo = -1.0;  // cos(pi + 2 pi j) = -1
    return r;
}

inline Interval sin(const Interval& a) {
    if (a.is_empty()) return a;
    if (!(std::isfinite(a.lo) && std::isfinite(a.hi)) || a.hi - a.lo >= 6.0) return {-1.0, 1.0};
    Interval r = hull(detail::trig_point(std::sin(a.lo)), detail::trig_point(std::sin(a.hi)));
    if (detail::may_contain_quarter_turn(a.lo, a.hi, 1)) r.hi = 1.0;   // sin(pi/2 + 2 pi j) = 1
    if (detail::may_contain_quarter_turn(a.lo, a.hi, 3)) r.lo = -1.0;  // sin(3 pi/2 + 2 pi j) = -1
    return r;
}

// ---- boxes ------------------------------------------------------------------------------------

// Inline storage (no heap allocation): 3f <= 12 reference-point coordinates, or 6 pose coordinates.
constexpr int box_capacity = 12;
using Box = SmallVector<Interval, box_capacity>;

inline bool is_empty(const Box& x) {
    for (const Interval& v : x)
        if (v.is_empty()) return true;
    return false;
}
inline void set_empty(Box& x) {
    for (Interval& v : x) v = Interval::empty();
}
inline double max_width(const Box& x) {
    double w = 0.0;
    for (const Interval& v : x) w = std::max(w, v.width());
    return w;
}
inline double sum_width(const Box& x) {
    double w = 0.0;
    for (const Interval& v : x) w += v.width();
    return w;
}
inline bool subset_of(const Box& a, const Box& b) {
    for (std::size_t i = 0; i < a.size(); ++i)
        if (!a[i].subset_of(b[i])) return false;
    return true;
}
inline bool interior_of(const Box& a, const Box& b) {
    for (std::size_t i = 0; i < a.size(); ++i)
        if (!a[i].interior_of(b[i])) return false;
    return true;
}
inline bool disjoint(const Box& a, const Box& b) {
    for (std::size_t i = 0; i < a.size(); ++i)
        if (a[i].disjoint(b[i])) return true;
    return false;
}
inline bool contains(const Box& a, const double* x) {
    for (std::size_t i = 0; i < a.size(); ++i)
        if (!a[i].contains(x[i])) return false;
    return true;
}
inline Box intersect(const Box& a, const Box& b) {
    Box r(a.size());
    for (std::size_t i = 0; i < a.size(); ++i) r[i] = intersect(a[i], b[i]);
    return r;
}
inline Box hull(const Box& a, const Box& b) {
    Box r(a.size());
    for (std::size_t i = 0; i < a.size(); ++i) r[i] = hull(a[i], b[i]);
    return r;
}


// ---- dense products in midpoint-radius form -------------------------------------------------------
//
// The Krawczyk operator needs Y * J(X) (a point matrix times an interval matrix) and (I - A) * d (an
// interval matrix times an interval vector). Element by element that is n^3 interval products,
// each with branches and two ulp steps. In midpoint-radius form it is plain double products in
// round-to-nearest, and the rounding errors are bounded a priori (Rump, "Fast and parallel interval
// arithmetic", BIT 39, 1999; Higham, "Accuracy and Stability of Numerical Algorithms", sec. 3.1):
//
//   a dot product of length k computed in any order satisfies |fl(x.y) - x.y| <= gamma_k |x|.|y| + k eta
//   with gamma_k = k u / (1 - k u) and eta = 2^-1074 (underflow). u = 2^-53 in round-to-nearest;
//   we take u = 2^-52, which holds in every IEEE rounding mode: other libraries in the same
//   process may leave the FPU rounding upwards (importing codac does), and the scalar operations
//   above stay sound in any mode too (they only get one ulp wider);
//   a sum of k non-negative products computed in round to nearest is at least (1 - u)^(k+2) times
//   the exact one, less k eta.
//
// Every radius below is the computed sum times a factor (1 + 2 gamma_{k+8}) >= (1 - u)^-(k+8),
// plus (2k + 8) times the smallest normal number (far above any underflow error), each step
// rounded up with next_up. Non-finite inputs give non-finite outputs; callers treat those as
// "no enclosure" (see `finite`).
namespace midrad {

constexpr double unit_roundoff = 0x1p-52;  // one ulp: any rounding mode (see above)
constexpr double smallest_normal = 0x1p-1022;
constexpr int max_vector = 64;  // longest row the products take (k for times_vector, p for point_times)

// gamma_k rounded upwards.
inline double gamma(int k) {
    double ku = rounding::next_up(k * unit_roundoff);
    return rounding::next_up(ku / rounding::next_down(1.0 - ku));
}
// Safety factor for a radius made of sums of k non-negative terms of a few roundings each.
inline double safety(int k) { return rounding::next_up(1.0 + 2.0 * gamma(k + 8)); }
// (Branch-free: a radius is >= 0, and a non-finite one, +inf or NaN, means "no enclosure" to every
// caller.)
CDPRKIT_INLINE double radius_up(double computed, int k, double factor) {
    return rounding::next_up_radius(rounding::next_up_radius(computed + (2 * k + 8) * smallest_normal) * factor);
}

// x is contained in m +- r.
CDPRKIT_INLINE void split(const Interval& x, double& m, double& r) {
    m = x.mid();
    // A point (often an exact zero of the sparse Jacobian) has radius 0, not one subnormal ulp:
    // subnormal operands make every later product slow.
    r = x.lo == x.hi ? 0.0 : rounding::next_up(std::max(x.hi - m, m - x.lo));
}
// An interval containing m +- r.
CDPRKIT_INLINE Interval join(double m, double r) { return Interval::outward(m - r, m + r); }

// CDPRKIT_VECTOR_KERNEL (simd.hpp): the kernels below also get an AVX2 clone; no FMA is formed
// (-ffp-contract=off) and the error bounds above hold for any order of the sums.

// Om +- Or contains Y M for every M in Mm +- Mr: Y is a point n x k matrix, M k x p, row-major.
// W is scratch of k * p values. The radius is |Y| Mr + g (|Y| |Mm|): g multiplies the finished
// sum, never a single entry, so that it cannot underflow while the rounding it covers does not.
// The bodies are inlined into each clone; the tests also compile them for one target each
// (cdprkit._core midrad_* with kernel="default" / "avx2") to check that the clones agree.
// The same sums for P columns known at compile time (12: the Jacobian, 1: a vector, 6: poses), each
// in the same order as below, so the same bits: the accumulators of a row stay in registers.
template <int P>
CDPRKIT_INLINE void point_times_fixed(int n, int k, const double* __restrict Y, const double* __restrict Mm,
                                      const double* __restrict Mr, double* __restrict Om, double* __restrict Or) {
    const double g = gamma(k), factor = safety(k);
    for (int i = 0; i < n; ++i) {
        double om[P] = {}, spread[P] = {}, size[P] = {};
        for (int j = 0; j < k; ++j) {
            const double y = Y[i * k + j], ay = std::fabs(y);
            const double* __restrict mm = Mm + j * P;
            const double* __restrict mr = Mr + j * P;
            for (int l = 0; l < P; ++l) {
                om[l] += y * mm[l];
                spread[l] += ay * mr[l];
                size[l] += ay * std::fabs(mm[l]);
            }
        }
        for (int l = 0; l < P; ++l) {
            Om[i * P + l] = om[l];
            Or[i * P + l] = radius_up(spread[l] + g * size[l], k, factor);
        }
    }
}

CDPRKIT_INLINE void point_times_body(int n, int k, int p, const double* __restrict Y, const double* __restrict Mm,
                                     const double* __restrict Mr, double* __restrict Om, double* __restrict Or,
                                     double* __restrict W) {
    if (p == 12) return point_times_fixed<12>(n, k, Y, Mm, Mr, Om, Or);
    if (p == 6) return point_times_fixed<6>(n, k, Y, Mm, Mr, Om, Or);
    if (p == 1) return point_times_fixed<1>(n, k, Y, Mm, Mr, Om, Or);
    const double g = gamma(k), factor = safety(k);
    double spread[max_vector], size[max_vector];  // one row of |Y| Mr and of |Y| |Mm|
    for (int i = 0; i < k * p; ++i) W[i] = std::fabs(Mm[i]);
    for (int i = 0; i < n * p; ++i) Om[i] = 0.0;
    for (int i = 0; i < n; ++i) {
        double* __restrict om = Om + i * p;
        for (int l = 0; l < p; ++l) spread[l] = size[l] = 0.0;
        for (int j = 0; j < k; ++j) {
            const double y = Y[i * k + j], ay = std::fabs(y);
            const double* __restrict mm = Mm + j * p;
            const double* __restrict mr = Mr + j * p;
            const double* __restrict am = W + j * p;
            for (int l = 0; l < p; ++l) {
                om[l] += y * mm[l];
                spread[l] += ay * mr[l];
                size[l] += ay * am[l];
            }
        }
        for (int l = 0; l < p; ++l) Or[i * p + l] = radius_up(spread[l] + g * size[l], k, factor);
    }
}

CDPRKIT_VECTOR_KERNEL
inline void point_times(int n, int k, int p, const double* __restrict Y, const double* __restrict Mm,
                        const double* __restrict Mr, double* __restrict Om, double* __restrict Or,
                        double* __restrict W) {
    point_times_body(n, k, p, Y, Mm, Mr, Om, Or, W);
}

// om +- or contains A v for every A in Am +- Ar (n x k) and v in vm +- vr (k).
CDPRKIT_INLINE void times_vector_body(int n, int k, const double* __restrict Am, const double* __restrict Ar,
                                      const double* __restrict vm, const double* __restrict vr, double* __restrict om,
                                      double* __restrict orad) {
    const double g = gamma(k), factor = safety(k);
    double av[max_vector], mv[max_vector];
    for (int j = 0; j < k; ++j) {
        mv[j] = std::fabs(vm[j]);
        av[j] = mv[j] + vr[j];  // |v| over the interval
    }
    for (int i = 0; i < n; ++i) {
        double s = 0.0, spread = 0.0, size = 0.0;
        for (int j = 0; j < k; ++j) {
            const double a = Am[i * k + j], aa = std::fabs(a);
            s += a * vm[j];
            spread += aa * vr[j] + Ar[i * k + j] * av[j];
            size += aa * mv[j];
        }
        om[i] = s;
        orad[i] = radius_up(spread + g * size, k, factor);
    }
}

CDPRKIT_VECTOR_KERNEL
inline void times_vector(int n, int k, const double* __restrict Am, const double* __restrict Ar,
                         const double* __restrict vm, const double* __restrict vr, double* __restrict om,
                         double* __restrict orad) {
    times_vector_body(n, k, Am, Ar, vm, vr, om, orad);
}

// Bounds for the sums below of at most k terms (gamma and the safety factor; any k at least the
// actual count is sound, gamma being increasing). sum_bound(k): computed once for small k.
struct SumBound {
    explicit SumBound(int terms = 1) : k(terms), g(gamma(terms)), factor(safety(terms)) {}
    int k;
    double g, factor;
};
constexpr int max_sum_bound = 16;
inline const SumBound& sum_bound(int k) {
    static const struct Table {
        SumBound b[max_sum_bound + 1];
        Table() {
            for (int i = 0; i <= max_sum_bound; ++i) b[i] = SumBound(i);
        }
    } table;
    return table.b[k];  // 0 <= k <= max_sum_bound
}
// radius_up for the one-row sums below (a non-negative computed sum), branch-free.
CDPRKIT_INLINE double radius_up_row(double computed, const SumBound& b) {
    return rounding::next_up_radius(rounding::next_up_radius(computed + (2 * b.k + 8) * smallest_normal) * b.factor);
}

// m +- r contains offset + sum_j c_j x_j for every x_j in xm_j +- xr_j (j < count, count + 1 <= b.k):
// the sums of point_times for one row, the offset a term with coefficient 1 and radius 0. c and
// offset are exact doubles. An affine function of a box is enclosed this way without the
// dependency or the per-operation rounding of interval arithmetic.
CDPRKIT_INLINE void affine(int count, const double* c, const double* xm, const double* xr, double offset,
                           const SumBound& b, double& m, double& r) {
    double sum = offset, spread = 0.0, size = std::fabs(offset);
    for (int j = 0; j < count; ++j) {
        const double ac = std::fabs(c[j]);
        sum += c[j] * xm[j];
        spread += ac * xr[j];
        size += ac * std::fabs(xm[j]);
    }
    m = sum;
    r = radius_up_row(spread + b.g * size, b);
}

// om +- orad contains s * x for every x in m +- r (s a double). One rounding of s m, at most one ulp
// of the result in any rounding mode (bounded by twice that), plus the underflow error; each bound
// is rounded up (next_up of a computed sum or product is at least the exact one in every mode).
CDPRKIT_INLINE void scale(double s, double m, double r, double& om, double& orad) {
    om = s * m;
    orad = rounding::next_up_radius(rounding::next_up_radius(std::fabs(s) * r) +
                                    rounding::next_up_radius(2.0 * unit_roundoff * std::fabs(om) + smallest_normal));
}

// om +- orad contains x - t for every x in m +- r and t in T. One rounding of m - mid T (at most
// 2 u |om| in any rounding mode; a subnormal difference is exact), each bound rounded up.
CDPRKIT_INLINE void minus(double m, double r, const Interval& T, double& om, double& orad) {
    double tm, tr;
    split(T, tm, tr);
    om = m - tm;
    orad = rounding::next_up_radius(rounding::next_up_radius(r + tr) +
                                    rounding::next_up_radius(2.0 * unit_roundoff * std::fabs(om) + smallest_normal));
}

// m +- r contains sum_d x_d^2 for every x_d in xm_d +- xr_d (d < count <= b.k): x^2 = xm^2 + 2 xm e +
// e^2 with |e| <= xr, so the spread is sum (2 |xm| xr + xr^2), and the midpoint's rounding is bounded
// as a dot product's (each spread term has three roundings, within the safety factor's k + 8).
CDPRKIT_INLINE void sum_squares(int count, const double* xm, const double* xr, const SumBound& b, double& m,
                                double& r) {
    double sum = 0.0, spread = 0.0;
    for (int d = 0; d < count; ++d) {
        sum += xm[d] * xm[d];
        spread += 2.0 * std::fabs(xm[d]) * xr[d] + xr[d] * xr[d];
    }
    m = sum;
    r = radius_up_row(spread + b.g * sum, b);
}

// ---- balls: m +- r as a scalar type ---------------------------------------------------------------
// A real number enclosed as m +- r, for code templated on its scalar (pose_equations on the
// enclose path, fk_model.hpp). Over the narrow boxes it sees, sums and products of balls are as
// tight as interval ones up to terms in r^2 (|a| b.r + a.r |b| + a.r b.r is the exact spread of a
// product when neither ball holds 0) and cost about half. Each result's radius covers its operands'
// and the rounding of its midpoint (at most 2 u |m| in any rounding mode, plus an underflow error
// below smallest_normal): radius_up_row makes the computed sum of those non-negative terms an upper
// bound (its safety factor and its (2k + 8) smallest normals, with k = 4). A non-finite midpoint or
// radius means "no enclosure" to the callers (they check `finite`).
struct Ball {
    double m = 0.0, r = 0.0;
    Ball() = default;
    Ball(double v) : m(v) {}  // NOLINT: a double is the exact ball v +- 0
    Ball(double mid, double rad) : m(mid), r(rad) {}
    explicit Ball(const Interval& x) { split(x, m, r); }
    Interval interval() const { return join(m, r); }
};

// The bound of every ball operation (k = 4), built once at load time: a plain load per operation
// (a function-local static would test its guard every time).
inline const SumBound ball_bound_4(4);
CDPRKIT_INLINE const SumBound& ball_bound() { return ball_bound_4; }

CDPRKIT_INLINE Ball operator-(const Ball& a) { return {-a.m, a.r}; }  // exact

CDPRKIT_INLINE Ball operator+(const Ball& a, const Ball& b) {
    const double m = a.m + b.m;
    return {m, radius_up_row(a.r + b.r + 2.0 * unit_roundoff * std::fabs(m), ball_bound())};
}

CDPRKIT_INLINE Ball operator-(const Ball& a, const Ball& b) {
    const double m = a.m - b.m;
    return {m, radius_up_row(a.r + b.r + 2.0 * unit_roundoff * std::fabs(m), ball_bound())};
}

// x y - a.m b.m = a.m (y - b.m) + (x - a.m) y: at most |a.m| b.r + a.r (|b.m| + b.r).
CDPRKIT_INLINE Ball operator*(const Ball& a, const Ball& b) {
    const double m = a.m * b.m;
    const double spread = std::fabs(a.m) * b.r + a.r * (std::fabs(b.m) + b.r);
    return {m, radius_up_row(spread + 2.0 * unit_roundoff * std::fabs(m), ball_bound())};
}

// x^2 - a.m^2 = (x - a.m)(x + a.m): at most a.r (2 |a.m| + a.r).
CDPRKIT_INLINE Ball sqr(const Ball& a) {
    const double m = a.m * a.m;
    const double spread = a.r * (2.0 * std::fabs(a.m) + a.r);
    return {m, radius_up_row(spread + 2.0 * unit_roundoff * m, ball_bound())};
}

// Both enclose the same real number: the ball around the intersection of their intervals.
inline Ball intersect(const Ball& a, const Ball& b) {
    const Interval i = cdprkit::intersect(a.interval(), b.interval());
    return i.is_empty() ? a : Ball(i);  // (empty only if one of them were wrong: a then still holds)
}

#ifdef CDPRKIT_VECTOR4
// Four balls as one value: the enclose path's cable equations four cables at a time
// (pose_equations, fk_model.hpp). Each lane gets the operations of Ball above in the same order,
// so the same bits as four scalar balls.
typedef unsigned long long bits4 __attribute__((vector_size(32)));

CDPRKIT_INLINE vector4 abs4(vector4 v) { return (vector4)((bits4)v & (~0ull >> 1)); }
// next_up_radius lane by lane: the double above |x|.
CDPRKIT_INLINE vector4 next_up_radius4(vector4 x) { return (vector4)((bits4)abs4(x) + 1ull); }
CDPRKIT_INLINE vector4 radius_up_row4(vector4 computed, const SumBound& b) {
    return next_up_radius4(next_up_radius4(computed + (2 * b.k + 8) * smallest_normal) * b.factor);
}

struct Ball4 {
    vector4 m = {0.0, 0.0, 0.0, 0.0}, r = {0.0, 0.0, 0.0, 0.0};
    Ball4() = default;
    Ball4(double v) : m{v, v, v, v} {}  // NOLINT: the exact ball v +- 0 in every lane
    Ball4(const Ball& b) : m{b.m, b.m, b.m, b.m}, r{b.r, b.r, b.r, b.r} {}  // NOLINT: b in every lane
    Ball4(vector4 mid, vector4 rad) : m(mid), r(rad) {}
    Ball lane(int k) const { return {m[k], r[k]}; }
    void set(int k, const Ball& b) {
        m[k] = b.m;
        r[k] = b.r;
    }
};

CDPRKIT_INLINE Ball4 operator-(const Ball4& a) { return {-a.m, a.r}; }
CDPRKIT_INLINE Ball4 operator+(const Ball4& a, const Ball4& b) {
    const vector4 m = a.m + b.m;
    return {m, radius_up_row4(a.r + b.r + 2.0 * unit_roundoff * abs4(m), ball_bound())};
}
CDPRKIT_INLINE Ball4 operator-(const Ball4& a, const Ball4& b) {
    const vector4 m = a.m - b.m;
    return {m, radius_up_row4(a.r + b.r + 2.0 * unit_roundoff * abs4(m), ball_bound())};
}
CDPRKIT_INLINE Ball4 operator*(const Ball4& a, const Ball4& b) {
    const vector4 m = a.m * b.m;
    const vector4 spread = abs4(a.m) * b.r + a.r * (abs4(b.m) + b.r);
    return {m, radius_up_row4(spread + 2.0 * unit_roundoff * abs4(m), ball_bound())};
}
CDPRKIT_INLINE Ball4 sqr(const Ball4& a) {
    const vector4 m = a.m * a.m;
    const vector4 spread = a.r * (2.0 * abs4(a.m) + a.r);
    return {m, radius_up_row4(spread + 2.0 * unit_roundoff * m, ball_bound())};
}
inline Ball4 intersect(const Ball4& a, const Ball4& b) {
    Ball4 out;
    for (int k = 0; k < 4; ++k) out.set(k, intersect(a.lane(k), b.lane(k)));
    return out;
}
#endif

// Om +- Or contains I - A for every A in Am +- Ar (n x n).
inline void identity_minus(int n, const double* Am, const double* Ar, double* Om, double* Or) {
    for (int i = 0; i < n * n; ++i) {
        Om[i] = -Am[i];  // exact
        Or[i] = Ar[i];
    }
    for (int i = 0; i < n; ++i) {
        double& m = Om[i * n + i];
        m = 1.0 - Am[i * n + i];  // one rounding, at most u |m| (u: one ulp)
        Or[i * n + i] = rounding::next_up(Ar[i * n + i] + rounding::next_up(unit_roundoff * std::fabs(m) + smallest_normal));
    }
}

// ---- the Krawczyk operator's linear part around a point (contractors.hpp, KrawczykMatrix) ----------
//
// For point matrices Y and Jm (n x n; Jm a computed Jacobian) in plain double:
//   R = |fl(I - fl(Y Jm))|,  Ya = |Y|,  Ja = |Jm|,
// each stored transposed (column by column: linear_part_radius sums them as vectors). For any
// summation order of the product (so the clones may reorder it),
//   |I - Y Jm| <= |I - fl(Y Jm)| + |fl(Y Jm) - Y Jm| <= (1 + u) R + gamma_n Ya Ja + n eta
// (eta: a product's underflow error). N: n known at compile time (12), or 0.
// p = y M for a row y (n) and M (n x n, row-major); for n = 12 as vectors (simd.hpp), the same
// operations in the same order.
template <int N>
CDPRKIT_INLINE void product_row(int n, const double* __restrict y, const double* __restrict M, double* __restrict p) {
#ifdef CDPRKIT_VECTOR4
    if constexpr (N == 12) {
        vector4 a = {0, 0, 0, 0}, b = a, c = a;
        for (int j = 0; j < 12; ++j) {
            const double v = y[j];
            a += v * load4(M + 12 * j);
            b += v * load4(M + 12 * j + 4);
            c += v * load4(M + 12 * j + 8);
        }
        store4(p, a);
        store4(p + 4, b);
        store4(p + 8, c);
        return;
    }
#endif
    for (int l = 0; l < n; ++l) p[l] = 0.0;
    for (int j = 0; j < n; ++j)
        for (int l = 0; l < n; ++l) p[l] += y[j] * M[j * n + l];
}

template <int N>
CDPRKIT_INLINE void linear_part_body(int n_, const double* __restrict Y, const double* __restrict Jm,
                                     double* __restrict RT, double* __restrict YaT, double* __restrict JaT) {
    const int n = N > 0 ? N : n_;
    constexpr int cap = N > 0 ? N : max_vector;
    for (int i = 0; i < n; ++i) {
        double p[cap];
        product_row<N>(n, Y + i * n, Jm, p);
        for (int l = 0; l < n; ++l) {
            RT[l * n + i] = std::fabs((i == l ? 1.0 : 0.0) - p[l]);
            YaT[l * n + i] = std::fabs(Y[i * n + l]);
            JaT[l * n + i] = std::fabs(Jm[i * n + l]);
        }
    }
}

// n <= max_vector.
CDPRKIT_VECTOR_KERNEL
inline void linear_part(int n, const double* __restrict Y, const double* __restrict Jm, double* __restrict RT,
                        double* __restrict YaT, double* __restrict JaT) {
    if (n == 12) return linear_part_body<12>(n, Y, Jm, RT, YaT, JaT);
    linear_part_body<0>(n, Y, Jm, RT, YaT, JaT);
}

// s >= |I - Y Jm| d + |Y| (u |Jm| d + q) + |Y| eta sum(d) (n values, rounded up) for d >= 0 and
// q >= 0 (q: bounds already), from linear_part's R, Ya, Ja: with the bound above,
//   s = (1 + u) (R d + Ya t) + n eta sum(d),  t = q + gamma_{n+1} Ja d + eta sum(d)
// (gamma_{n+1} >= gamma_n + u). Each is a sum of at most 2 n + 1 non-negative terms of a few
// roundings each, made an upper bound by radius_up; the eta terms enter as 2^-1067 sum(d)
// (n <= 64 = 2^6), whose own rounding radius_up's absolute term covers. A non-finite d or q gives
// a non-finite s: no bound.
template <int N>
CDPRKIT_INLINE void linear_part_radius_body(int n_, const double* __restrict RT, const double* __restrict YaT,
                                            const double* __restrict JaT, const double* __restrict q,
                                            const double* __restrict d, double* __restrict s) {
    const int n = N > 0 ? N : n_;
    constexpr int cap = N > 0 ? N : max_vector;
    const int k = 2 * n + 1;
    const double g = gamma(n + 1), factor = rounding::next_up(safety(k) * (1.0 + 2.0 * unit_roundoff));
    double a[cap], t[cap], v[cap], sum_d = 0.0;
    for (int j = 0; j < n; ++j) {
        sum_d += d[j];
        a[j] = 0.0;
    }
    for (int l = 0; l < n; ++l)
        for (int j = 0; j < n; ++j) a[j] += JaT[l * n + j] * d[l];
    const double tiny = 0x1p-1067 * sum_d;
    for (int j = 0; j < n; ++j) t[j] = radius_up(q[j] + g * a[j] + tiny, k, factor);
    for (int i = 0; i < n; ++i) v[i] = tiny;
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) v[i] += RT[j * n + i] * d[j] + YaT[j * n + i] * t[j];
    for (int i = 0; i < n; ++i) s[i] = radius_up(v[i], k, factor);
}

CDPRKIT_VECTOR_KERNEL
inline void linear_part_radius(int n, const double* __restrict RT, const double* __restrict YaT,
                               const double* __restrict JaT, const double* __restrict q, const double* __restrict d,
                               double* __restrict s) {
    if (n == 12) return linear_part_radius_body<12>(n, RT, YaT, JaT, q, d, s);
    linear_part_radius_body<0>(n, RT, YaT, JaT, q, d, s);
}

// Whether <A> u > 0 (every component) for every A in Am +- Ar (n x n) and the point vector u > 0,
// with <A> the comparison matrix (|a_ii| on the diagonal, -|a_ij| off it). Row i is bounded below by
// (|Am_ii| - Ar_ii) u_i - sum_{j != i} (|Am_ij| + Ar_ij) u_j in outward-rounded interval operations,
// so a true answer holds for the exact real numbers. Non-finite entries or u_i <= 0 give false.
inline bool comparison_positive(int n, const double* Am, const double* Ar, const double* u) {
    // (NaN would slip through the min/max of an interval product.)
    if (!all_finite(n * n, Am) || !all_finite(n * n, Ar) || !all_finite(n, u)) return false;
    for (int i = 0; i < n; ++i) {
        if (!(u[i] > 0.0) || !std::isfinite(u[i])) return false;
        Interval row = (Interval(std::fabs(Am[i * n + i])) - Interval(Ar[i * n + i])) * Interval(u[i]);
        for (int j = 0; j < n; ++j)
            if (j != i) row -= (Interval(std::fabs(Am[i * n + j])) + Interval(Ar[i * n + j])) * Interval(u[j]);
        if (!(row.lo > 0.0)) return false;  // NaN included
    }
    return true;
}

}  // namespace midrad

}  // namespace cdprkit
