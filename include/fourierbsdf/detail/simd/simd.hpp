#pragma once

// Eight lanes of float or double for the hot loops of bsdf.hpp (the dot
// products of coefficient rows with cos / sin(d phi_d)). With GCC and Clang
// these are the compilers' vector types, which they lower to whatever width
// the target has (two SSE registers, one AVX register, ...): written as plain
// loops, GCC 12 vectorizes such a kernel across the wrong loop and shuffles,
// or keeps the lanes in memory. Other compilers get a plain array with the
// same interface. No dependency, and no intrinsics except F16C's conversion
// (load8 of binary16), which the vector types cannot express.

#include <cstdint>
#include <cstring>
#include <type_traits>

#include "../fp_contract.hpp"
#include "../math/half.hpp"

// Builds without F16C (the x86-64 baseline) still convert binary16 with
// F16C when the CPU has it (every x86-64 CPU since 2012): one function
// compiled for it, chosen at run time (halves_to_floats).
#if !defined(__F16C__) && (defined(__x86_64__) || defined(__i386__)) && \
    (defined(__GNUC__) || defined(__clang__))
#define FBSDF_F16C_AT_RUN_TIME 1
#else
#define FBSDF_F16C_AT_RUN_TIME 0
#endif

// GCC and Clang builds for x86-64 without AVX2 also hold a copy of the
// queries compiled for AVX2 (eight-float vectors), chosen at run time
// (bsdf.hpp: GCC's target pragma, Clang's attribute push; neither defines
// the target's macros there, so bsdf.hpp sets the copy's width and F16C
// choices itself). -DFBSDF_NO_DISPATCH leaves the copy out.
#if defined(__GNUC__) && defined(__x86_64__) && !defined(__AVX2__) && !defined(FBSDF_NO_DISPATCH)
#define FBSDF_DISPATCH_AVX2 1
#else
#define FBSDF_DISPATCH_AVX2 0
#endif

#if defined(__F16C__) || defined(__AVX2__) || FBSDF_F16C_AT_RUN_TIME || FBSDF_DISPATCH_AVX2
#include <immintrin.h>
#elif defined(__SSE2__)
#include <emmintrin.h>
#endif
#if FBSDF_F16C_AT_RUN_TIME || FBSDF_DISPATCH_AVX2
#include <cpuid.h>
#endif

// Inlining of the small kernels of the hot loops, which GCC's size
// heuristics otherwise leave as calls (their pack8 results then go through
// memory).
#if defined(__GNUC__) || defined(__clang__)
#define FBSDF_INLINE inline __attribute__((always_inline))
#define FBSDF_INLINE_LAMBDA __attribute__((always_inline))  // after a lambda's parameters
// A cold or large path kept out of its caller (its frame and saved
// registers then cost only where it runs).
#define FBSDF_NOINLINE __attribute__((noinline))
#else
#define FBSDF_INLINE inline
#define FBSDF_INLINE_LAMBDA
#define FBSDF_NOINLINE
#endif


namespace fbsdf {
namespace simd {

#if FBSDF_F16C_AT_RUN_TIME || FBSDF_DISPATCH_AVX2
// CPUID 1: ECX bit 29 F16C, 28 AVX, 27 OSXSAVE; XCR0 bits 1, 2: the OS
// saves the SSE and AVX registers (F16C code is VEX-encoded).
inline bool cpu_runs_f16c() noexcept {
    unsigned a = 0, b = 0, c = 0, d = 0;
    if (!__get_cpuid(1, &a, &b, &c, &d))
        return false;
    const unsigned need = (1u << 29) | (1u << 28) | (1u << 27);
    if ((c & need) != need)
        return false;
    unsigned lo = 0, hi = 0;
    __asm__("xgetbv" : "=a"(lo), "=d"(hi) : "c"(0));
    return (lo & 6u) == 6u;
}
#endif

#if FBSDF_F16C_AT_RUN_TIME
// Whether halves_to_floats may run: the CPU has F16C. Decided once; tests
// clear it to run the portable decode (load8) on a CPU that has F16C.
inline bool &f16c_available() noexcept {
    static bool has = cpu_runs_f16c();
    return has;
}
// dst[c * dst_stride + j] = src[c * src_stride + j] as float, j < n, c < rows,
// for 8 <= n: eight at a time, the last eight ending at n (overlapping the
// previous ones: every read stays inside the row). Compiled for F16C (and
// so AVX: GCC leaves the upper halves of the registers clean on return).
__attribute__((target("f16c"))) inline void halves_to_floats(const uint16_t *src, int src_stride,
                                                              int n, int rows, float *dst,
                                                              int dst_stride) noexcept {
    for (int c = 0; c < rows; ++c) {
        const uint16_t *h = src + size_t(c) * size_t(src_stride);
        float *f = dst + size_t(c) * size_t(dst_stride);
        typedef __m128i H8 __attribute__((aligned(2)));  // eight halves, any alignment
        int j = 0;
        for (; j + 8 <= n; j += 8)
            _mm256_storeu_ps(f + j, _mm256_cvtph_ps(*reinterpret_cast<const H8 *>(h + j)));
        if (j < n)
            _mm256_storeu_ps(f + n - 8,
                             _mm256_cvtph_ps(*reinterpret_cast<const H8 *>(h + n - 8)));
    }
}

#endif

#if FBSDF_DISPATCH_AVX2
// Whether the CPU and the OS run AVX2 and F16C (CPUID 7: EBX bit 5): the
// queries then run their AVX2 copy (bsdf.hpp). Decided once; tests clear it
// to run the baseline copy on a CPU that has AVX2.
inline bool &avx2_available() noexcept {
    static bool has = [] {
        unsigned a = 0, b = 0, c = 0, d = 0;
        return cpu_runs_f16c() && __get_cpuid_count(7, 0, &a, &b, &c, &d) &&
               (b & (1u << 5)) != 0;
    }();
    return has;
}
#endif

}  // namespace simd
}  // namespace fbsdf

// The packs for this translation unit's target.
#if defined(__AVX__)
#define FBSDF_PACK_BYTES 32
#else
#define FBSDF_PACK_BYTES 16
#endif
#if defined(__F16C__)
#define FBSDF_PACK_F16C 1
#else
#define FBSDF_PACK_F16C 0
#endif
#if defined(__AVX2__)
#define FBSDF_PACK_AVX2 1
#else
#define FBSDF_PACK_AVX2 0
#endif
namespace fbsdf {
namespace simd {
#include "pack.inl"
}  // namespace simd
}  // namespace fbsdf
#undef FBSDF_PACK_BYTES
#undef FBSDF_PACK_F16C
#undef FBSDF_PACK_AVX2
