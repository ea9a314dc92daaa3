#pragma once

// Eight lanes of float or double for the hot loops of bsdf.hpp (the dot
// products of coefficient rows with cos / sin(d phi_d)). With GCC and Clang
// these are the compilers' vector types, which they lower to whatever width
// the target has (two SSE registers, one AVX register, ...): written as plain
// loops, GCC 12 vectorizes such a kernel across the wrong loop and shuffles,
// or keeps the lanes in memory. Other compilers get a plain array with the
// same interface. No intrinsics, no dependency.

#include <cstdint>
#include <cstring>
#include <type_traits>

// Inlining of the small kernels of the hot loops, which GCC's size
// heuristics otherwise leave as calls (their pack8 results then go through
// memory).
#if defined(__GNUC__) || defined(__clang__)
#define FBSDF_INLINE inline __attribute__((always_inline))
#else
#define FBSDF_INLINE inline
#endif

namespace fbsdf {
namespace simd {

#if defined(__GNUC__) || defined(__clang__)

// 16-byte vectors (the x86-64 and AArch64 baseline), or 32-byte ones when
// the translation unit is compiled for AVX (-mavx2, -march=native...): a
// pack of eight floats is then one register. Never wider than the target:
// a 32-byte vector argument without AVX changes the calling convention
// (GCC's -Wpsabi). The lanes and their arithmetic are the same either way.
#if defined(__AVX__)
constexpr int kVectorBytes = 32;
#else
constexpr int kVectorBytes = 16;
#endif

template <typename T>
struct Vec;
template <>
struct Vec<float> {
    typedef float type __attribute__((vector_size(kVectorBytes)));
    typedef float unaligned __attribute__((vector_size(kVectorBytes), aligned(4), may_alias));
};
template <>
struct Vec<double> {
    typedef double type __attribute__((vector_size(kVectorBytes)));
    typedef double unaligned __attribute__((vector_size(kVectorBytes), aligned(8), may_alias));
};

template <typename T>
struct pack8 {
    typedef typename Vec<T>::type V;
    static constexpr int N = int(8 * sizeof(T) / kVectorBytes);  // vectors
    static constexpr int L = 8 / N;                              // lanes per vector
    V v[N];
    T operator[](int j) const noexcept { return v[j / L][j % L]; }
};
template <typename T>
inline pack8<T> operator+(pack8<T> a, const pack8<T> &b) noexcept {
    for (int k = 0; k < pack8<T>::N; ++k)
        a.v[k] += b.v[k];
    return a;
}
template <typename T>
inline pack8<T> operator-(pack8<T> a, const pack8<T> &b) noexcept {
    for (int k = 0; k < pack8<T>::N; ++k)
        a.v[k] -= b.v[k];
    return a;
}
template <typename T>
inline pack8<T> operator*(pack8<T> a, const pack8<T> &b) noexcept {
    for (int k = 0; k < pack8<T>::N; ++k)
        a.v[k] *= b.v[k];
    return a;
}
template <typename T>
inline pack8<T> &operator+=(pack8<T> &a, const pack8<T> &b) noexcept {
    for (int k = 0; k < pack8<T>::N; ++k)
        a.v[k] += b.v[k];
    return a;
}
template <typename T>
inline pack8<T> zero8() noexcept {
    pack8<T> r;
    for (int k = 0; k < pack8<T>::N; ++k)
        r.v[k] = typename pack8<T>::V{};
    return r;
}
template <typename T>
inline pack8<T> splat8(T x) noexcept {
    pack8<T> r;
    for (int k = 0; k < pack8<T>::N; ++k)
        r.v[k] = typename pack8<T>::V{} + x;
    return r;
}
// Unaligned loads in GCC's idiom (a may_alias vector type of element
// alignment): memcpy into the pack leaves dead stack stores behind.
typedef float f32x4u __attribute__((vector_size(16), aligned(4), may_alias));

// Eight floats from p (any alignment), converted to T.
template <typename T>
inline pack8<T> load8t(const T *p) noexcept;
template <typename T>
inline pack8<T> load8(const float *p) noexcept {
    pack8<T> r;
    if constexpr (std::is_same<T, float>::value) {
        r = load8t<float>(p);
    } else {
        // Two halves of four: cvtps2pd on SSE2, one vcvtps2pd each on AVX.
        typedef double D4 __attribute__((vector_size(32)));
        for (int k = 0; k < 2; ++k) {
            const D4 d = __builtin_convertvector(*reinterpret_cast<const f32x4u *>(p + 4 * k), D4);
            if constexpr (pack8<T>::L == 4) {
                r.v[k] = d;
            } else {
                r.v[2 * k] = typename pack8<T>::V{d[0], d[1]};
                r.v[2 * k + 1] = typename pack8<T>::V{d[2], d[3]};
            }
        }
    }
    return r;
}
template <typename T>
inline pack8<T> load8t(const T *p) noexcept {
    typedef typename Vec<T>::unaligned U;
    pack8<T> r;
    for (int k = 0; k < pack8<T>::N; ++k)
        r.v[k] = *reinterpret_cast<const U *>(p + pack8<T>::L * k);
    return r;
}
template <typename T>
inline void store8(T *p, const pack8<T> &x) noexcept {
    std::memcpy(p, &x.v, sizeof x.v);
}
template <typename T>
inline T lane(const pack8<T> &x, int j) noexcept {
    return x[j];
}
// Eight doubles stored as T (rounded when T is float).
template <typename T>
inline void store8_from(T *p, const pack8<double> &x) noexcept {
    if constexpr (std::is_same<T, double>::value) {
        store8<double>(p, x);
    } else {
        constexpr int L = pack8<double>::L;
        typedef float F __attribute__((vector_size(4 * L)));
        for (int k = 0; k < pack8<double>::N; ++k) {
            const F y = __builtin_convertvector(x.v[k], F);
            std::memcpy(p + L * k, &y, sizeof y);
        }
    }
}

// Eight codes q (int8, any alignment) as q |q| in T: the square-root
// companded envelopes of sampling.hpp.
template <typename T>
inline pack8<T> load8_squares(const int8_t *p) noexcept {
    // Sign extension by interleaving and arithmetic shifts (SSE2 has no
    // pmovsx; the compilers' own int8 -> int32 conversion goes through the
    // stack), then q |q| in float, where abs and multiply are one
    // instruction each.
    typedef int8_t I8 __attribute__((vector_size(16)));
    typedef int16_t I16 __attribute__((vector_size(16)));
    typedef int32_t I32 __attribute__((vector_size(16)));
    typedef int64_t I64 __attribute__((vector_size(16)));
    typedef float F4 __attribute__((vector_size(16)));
    int64_t bytes;
    std::memcpy(&bytes, p, 8);
    const I8 v = (I8)(I64{bytes, 0});
    const I16 h = (I16)__builtin_shufflevector(v, v, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6, 7, 7) >> 8;
    pack8<T> r;
    F4 half[2];  // the two halves of an eight-float vector
    for (int k = 0; k < 2; ++k) {
        const I32 q = k == 0 ? (I32)__builtin_shufflevector(h, h, 0, 0, 1, 1, 2, 2, 3, 3) >> 16
                             : (I32)__builtin_shufflevector(h, h, 4, 4, 5, 5, 6, 6, 7, 7) >> 16;
        const F4 f = __builtin_convertvector(q, F4);
        const F4 sq = f * (F4)((I32)f & 0x7fffffff);  // f |f|
        // Lanes 4 k .. 4 k + 3 of the pack, whatever its vector width.
        constexpr int L = pack8<T>::L;
        if constexpr (std::is_same<T, float>::value && L == 4) {
            r.v[k] = sq;
        } else if constexpr (std::is_same<T, float>::value) {
            half[k] = sq;
        } else if constexpr (L == 4) {
            typedef double D4 __attribute__((vector_size(32)));
            r.v[k] = __builtin_convertvector(sq, D4);
        } else {
            r.v[2 * k] = typename pack8<T>::V{double(sq[0]), double(sq[1])};
            r.v[2 * k + 1] = typename pack8<T>::V{double(sq[2]), double(sq[3])};
        }
    }
    if constexpr (std::is_same<T, float>::value && pack8<T>::L == 8)
        r.v[0] = __builtin_shufflevector(half[0], half[1], 0, 1, 2, 3, 4, 5, 6, 7);
    return r;
}

#else

template <typename T>
struct pack8 {
    T v[8];
    T operator[](int j) const noexcept { return v[j]; }
};
template <typename T>
inline pack8<T> operator+(pack8<T> a, const pack8<T> &b) noexcept {
    for (int j = 0; j < 8; ++j)
        a.v[j] += b.v[j];
    return a;
}
template <typename T>
inline pack8<T> operator-(pack8<T> a, const pack8<T> &b) noexcept {
    for (int j = 0; j < 8; ++j)
        a.v[j] -= b.v[j];
    return a;
}
template <typename T>
inline pack8<T> operator*(pack8<T> a, const pack8<T> &b) noexcept {
    for (int j = 0; j < 8; ++j)
        a.v[j] *= b.v[j];
    return a;
}
template <typename T>
inline pack8<T> &operator+=(pack8<T> &a, const pack8<T> &b) noexcept {
    return a = a + b;
}
template <typename T>
inline pack8<T> zero8() noexcept {
    return pack8<T>{};
}
template <typename T>
inline pack8<T> splat8(T x) noexcept {
    pack8<T> r;
    for (int j = 0; j < 8; ++j)
        r.v[j] = x;
    return r;
}
template <typename T>
inline pack8<T> load8(const float *p) noexcept {
    pack8<T> r;
    for (int j = 0; j < 8; ++j)
        r.v[j] = T(p[j]);
    return r;
}
template <typename T>
inline pack8<T> load8t(const T *p) noexcept {
    pack8<T> r;
    for (int j = 0; j < 8; ++j)
        r.v[j] = p[j];
    return r;
}
template <typename T>
inline void store8(T *p, const pack8<T> &x) noexcept {
    for (int j = 0; j < 8; ++j)
        p[j] = x.v[j];
}
template <typename T>
inline T lane(const pack8<T> &x, int j) noexcept {
    return x.v[j];
}
template <typename T>
inline void store8_from(T *p, const pack8<double> &x) noexcept {
    for (int j = 0; j < 8; ++j)
        p[j] = T(x.v[j]);
}

template <typename T>
inline pack8<T> load8_squares(const int8_t *p) noexcept {
    pack8<T> r;
    for (int j = 0; j < 8; ++j)
        r.v[j] = T(int(p[j]) * (p[j] < 0 ? -int(p[j]) : int(p[j])));
    return r;
}

#endif

// Sum of the lanes in a fixed order (no reassociation asked of the compiler).
template <typename T>
inline T hsum8(const pack8<T> &x) noexcept {
    return ((lane(x, 0) + lane(x, 4)) + (lane(x, 1) + lane(x, 5))) +
           ((lane(x, 2) + lane(x, 6)) + (lane(x, 3) + lane(x, 7)));
}

}  // namespace simd
}  // namespace fbsdf
