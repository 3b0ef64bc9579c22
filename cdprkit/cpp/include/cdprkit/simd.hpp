// Vector helpers for the hot loops.
//
// Four doubles as one value (GCC and clang vector extensions), for the fixed-size loops over the
// 12 unknowns that the compilers otherwise unroll into scalar operations. Plain IEEE additions
// and multiplications lane by lane (no FMA under -ffp-contract=off), lowered to AVX2 or to pairs
// of SSE2 operations; elsewhere CDPRKIT_VECTOR4 is undefined and the callers keep their loops.
#pragma once

// Plain double loops that gain from wider vector units: on x86-64 Linux with glibc (which has the
// ifunc loader support this needs; macOS and musl do not) GCC and clang also compile an AVX2
// version and pick one at load time.
#if defined(__x86_64__) && defined(__linux__) && defined(__GLIBC__) && (defined(__GNUC__) || defined(__clang__)) && \
    !defined(CDPRKIT_NO_TARGET_CLONES)
#define CDPRKIT_VECTOR_KERNEL __attribute__((target_clones("avx2", "default")))
#else
#define CDPRKIT_VECTOR_KERNEL
#endif

// Inlined even where the compiler would not: small hot helpers, and the bodies of the kernels
// above (so that each clone gets its own copy, compiled for its target).
#if defined(__GNUC__) || defined(__clang__)
#define CDPRKIT_INLINE inline __attribute__((always_inline))
#else
#define CDPRKIT_INLINE inline
#endif

namespace cdprkit {
// v * 0 is NaN for an infinite or NaN v and a zero otherwise, so the sum is 0 exactly when every
// value is finite, in any order of the additions: one branch-free reduction instead of a test per
// value, in four running sums (one chain of dependent additions would take four times as long).
CDPRKIT_INLINE bool all_finite(int count, const double* values) {
    double s[4] = {0.0, 0.0, 0.0, 0.0};
    int i = 0;
    for (; i + 4 <= count; i += 4)
        for (int k = 0; k < 4; ++k) s[k] += values[i + k] * 0.0;
    for (; i < count; ++i) s[0] += values[i] * 0.0;
    return (s[0] + s[1]) + (s[2] + s[3]) == 0.0;
}
}  // namespace cdprkit

#if defined(__GNUC__) || defined(__clang__)
#define CDPRKIT_VECTOR4 1
#include <cstring>

namespace cdprkit {
typedef double vector4 __attribute__((vector_size(32)));

inline vector4 load4(const double* p) {
    vector4 v;
    std::memcpy(&v, p, sizeof v);
    return v;
}
inline void store4(double* p, vector4 v) { std::memcpy(p, &v, sizeof v); }
}  // namespace cdprkit
#endif
