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
