#pragma once

// IEEE 754 binary16 ("half", f16) conversion: the coefficient precision of
// .fbsdf files (docs/format.md). Round to nearest, ties to even; subnormals
// kept. A float of magnitude >= 65520 rounds to infinity (the caller
// rejects it). The rounding error is at most 2^-11 |x| for
// |x| >= 2^-14 (normal halves) and at most 2^-25 below (subnormal spacing
// 2^-24).

#include <cstdint>
#include <cstring>

#include "../fp_contract.hpp"

FBSDF_NO_CONTRACT_BEGIN
namespace fbsdf {

inline uint16_t float_to_half(float f) noexcept {
    uint32_t x;
    std::memcpy(&x, &f, 4);
    const uint32_t sign = (x >> 16) & 0x8000u;
    const uint32_t ax = x & 0x7fffffffu;
    if (ax >= 0x7f800000u)  // Inf or NaN
        return uint16_t(sign | 0x7c00u | (ax > 0x7f800000u ? 0x200u : 0u));
    if (ax >= 0x477ff000u)  // >= 65520: rounds past the largest half
        return uint16_t(sign | 0x7c00u);
    if (ax < 0x38800000u) {  // below 2^-14: subnormal half (or zero)
        if (ax < 0x33000000u)  // below 2^-25: rounds to zero
            return uint16_t(sign);
        const uint32_t e = ax >> 23;                   // biased float exponent, 102 .. 112
        const uint32_t mant = (ax & 0x7fffffu) | 0x800000u;
        const uint32_t shift = 126 - e;                // 14 .. 24
        uint32_t h = mant >> shift;
        const uint32_t rem = mant & ((1u << shift) - 1u), halfway = 1u << (shift - 1);
        if (rem > halfway || (rem == halfway && (h & 1u)))
            ++h;
        return uint16_t(sign | h);
    }
    // Normal: rebias the exponent, round the 13 dropped mantissa bits.
    uint32_t h = ((ax - 0x38000000u) >> 13);
    const uint32_t rem = ax & 0x1fffu;
    if (rem > 0x1000u || (rem == 0x1000u && (h & 1u)))
        ++h;  // may carry into the exponent: still correct
    return uint16_t(sign | h);
}

// Exponent field 31: Inf or NaN, which the tables reject.
inline bool is_finite_half(uint16_t h) noexcept { return (h & 0x7c00u) != 0x7c00u; }

inline float half_to_float(uint16_t h) noexcept {
    const uint32_t sign = uint32_t(h & 0x8000u) << 16;
    const uint32_t e = (h >> 10) & 0x1fu, m = h & 0x3ffu;
    uint32_t x;
    if (e == 0) {
        if (m == 0) {
            x = sign;
        } else {  // subnormal: m 2^-24, exact in float
            float v = float(m) * (1.0f / 16777216.0f);
            std::memcpy(&x, &v, 4);
            x |= sign;
        }
    } else if (e == 31) {
        x = sign | 0x7f800000u | (m << 13);
    } else {
        x = sign | ((e + 112u) << 23) | (m << 13);
    }
    float f;
    std::memcpy(&f, &x, 4);
    return f;
}

// half_to_float for a finite half (not Inf / NaN), without branches and
// without float operations on subnormals (the scalar form of simd.hpp's
// load8 of halves, which explains it).
inline float finite_half_to_float(uint16_t h) noexcept {
    const uint32_t x = uint32_t(h) << 16, mag = (x >> 3) & 0x0fffe000u;
    const uint32_t sub = mag < 0x00800000u ? 0xffffffffu : 0u;
    uint32_t b = mag + 0x38000000u;
    float f, fix;
    std::memcpy(&f, &b, 4);
    const float t = f - 0x1p-14f;
    std::memcpy(&b, &t, 4);
    b &= sub;
    std::memcpy(&fix, &b, 4);
    f += fix;
    std::memcpy(&b, &f, 4);
    b |= x & 0x80000000u;
    std::memcpy(&f, &b, 4);
    return f;
}

// A stored coefficient as float, whichever its storage (TableData); the
// tables hold finite values only.
inline float as_float(float x) noexcept { return x; }
inline float as_float(uint16_t h) noexcept { return finite_half_to_float(h); }

}  // namespace fbsdf
FBSDF_NO_CONTRACT_END
