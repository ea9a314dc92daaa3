// The eight-lane packs and their operations (simd.hpp), included inside a
// namespace once per instruction set: by simd.hpp into fbsdf::simd for the
// translation unit's own target, and by bsdf.hpp into fbsdf::avx2::simd
// under an AVX2 target pragma (the dispatched copy of the queries). The
// includer sets FBSDF_PACK_BYTES (16 or 32: the vector width) and
// FBSDF_PACK_F16C (1 where the F16C conversion may be inlined) and
// FBSDF_PACK_AVX2 (1 where AVX2 instructions may be). No include
// guard, no includes: simd.hpp has included what this needs.

#if defined(__GNUC__) || defined(__clang__)

// 16-byte vectors (the x86-64 and AArch64 baseline), or 32-byte ones for
// AVX (-mavx2, -march=native..., or the AVX2 copy): a pack of eight floats
// is then one register. Never wider than the target: a 32-byte vector
// argument without AVX changes the calling convention (GCC's -Wpsabi). The
// lanes and their arithmetic are the same either way, and so are the
// results, bit for bit.
constexpr int kVectorBytes = FBSDF_PACK_BYTES;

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
    V v[size_t(N)];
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
// x in every lane, -0 included: x - 0 is x for every x, so the compiler
// broadcasts x alone (0 + x turns -0 into +0 and costs an addition).
template <typename T>
inline pack8<T> splat8(T x) noexcept {
    pack8<T> r;
    for (int k = 0; k < pack8<T>::N; ++k)
        r.v[k] = x - typename pack8<T>::V{};
    return r;
}
// The pack of lanes x0..x7, built in registers (a pack loaded from eight
// scalars just stored waits for the stores: no store forwarding).
template <typename T>
FBSDF_INLINE pack8<T> set8(T x0, T x1, T x2, T x3, T x4, T x5, T x6, T x7) noexcept {
    typedef typename pack8<T>::V V;
    pack8<T> r;
    if constexpr (pack8<T>::L == 8) {
        r.v[0] = V{x0, x1, x2, x3, x4, x5, x6, x7};
    } else if constexpr (pack8<T>::L == 4) {
        r.v[0] = V{x0, x1, x2, x3};
        r.v[1] = V{x4, x5, x6, x7};
    } else {
        r.v[0] = V{x0, x1};
        r.v[1] = V{x2, x3};
        r.v[2] = V{x4, x5};
        r.v[3] = V{x6, x7};
    }
    return r;
}
// Unaligned loads in GCC's idiom (a may_alias vector type of element
// alignment): memcpy into the pack leaves dead stack stores behind.
typedef float f32x4 __attribute__((vector_size(16)));
typedef float f32x4u __attribute__((vector_size(16), aligned(4), may_alias));

template <typename T>
inline pack8<T> load8t(const T *p) noexcept;

// The pack of lanes 0..3 = lo, 4..7 = hi, whatever T and the vector width.
template <typename T>
FBSDF_INLINE pack8<T> from_quads(const f32x4 &lo, const f32x4 &hi) noexcept {
    pack8<T> r;
    constexpr int L = pack8<T>::L;
    if constexpr (std::is_same<T, float>::value && L == 4) {
        r.v[0] = lo;
        r.v[1] = hi;
    } else if constexpr (std::is_same<T, float>::value) {
        r.v[0] = __builtin_shufflevector(lo, hi, 0, 1, 2, 3, 4, 5, 6, 7);
    } else {
        // Doubles: cvtps2pd per pair on SSE2, one vcvtps2pd per quad on AVX.
        typedef double D4 __attribute__((vector_size(32)));
        const D4 d[2] = {__builtin_convertvector(lo, D4), __builtin_convertvector(hi, D4)};
        for (int k = 0; k < 2; ++k) {
            if constexpr (L == 4) {
                r.v[k] = d[k];
            } else {
                r.v[2 * k] = typename pack8<T>::V{d[k][0], d[k][1]};
                r.v[2 * k + 1] = typename pack8<T>::V{d[k][2], d[k][3]};
            }
        }
    }
    return r;
}

// Eight floats from p (any alignment), converted to T.
template <typename T>
inline pack8<T> load8(const float *p) noexcept {
    if constexpr (std::is_same<T, float>::value) {
        return load8t<float>(p);
    } else {
        // Loaded as values: an f32x4 reference to unaligned data would be
        // read with aligned instructions.
        const f32x4 lo = *reinterpret_cast<const f32x4u *>(p),
                    hi = *reinterpret_cast<const f32x4u *>(p + 4);
        return from_quads<T>(lo, hi);
    }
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

// Eight doubles as T (rounded when T is float), in registers: store8_from
// without the trip through memory.
template <typename T>
FBSDF_INLINE pack8<T> convert8(const pack8<double> &x) noexcept {
    if constexpr (std::is_same<T, double>::value) {
        return x;
    } else {
        pack8<float> r;
#if FBSDF_PACK_BYTES == 16
        // Two lanes per double vector, four per float vector.
        typedef float F __attribute__((vector_size(8)));
        for (int k = 0; k < 2; ++k)
            r.v[k] = __builtin_shufflevector(__builtin_convertvector(x.v[2 * k], F),
                                             __builtin_convertvector(x.v[2 * k + 1], F), 0, 1,
                                             2, 3);
#else
        // Four lanes per double vector, eight per float vector.
        r.v[0] = __builtin_shufflevector(__builtin_convertvector(x.v[0], f32x4),
                                         __builtin_convertvector(x.v[1], f32x4), 0, 1, 2, 3, 4,
                                         5, 6, 7);
#endif
        return r;
    }
}

// Eight binary16 values (any alignment; half.hpp) as T, exactly. With the
// half in the upper 16 bits of a lane, x >> 3 puts its exponent and
// mantissa where a float's go, and adding 112 to the exponent rebiases a
// normal half. A subnormal one (exponent 0) then reads 2^-15 (1 + m / 1024)
// instead of 2^-14 m / 1024, which is f + (f - 2^-14), two exact float
// operations on normal operands: no operation sees a subnormal (those take
// microcode assists, and flush-to-zero / denormals-are-zero modes, which
// renderers often set, would zero them). Inf and NaN do not occur (the
// tables reject them). With F16C (-mf16c, or a -march that has it) one
// conversion instruction.
template <typename T>
FBSDF_INLINE pack8<T> load8(const uint16_t *p) noexcept {
    typedef uint16_t U16 __attribute__((vector_size(16), aligned(2), may_alias));
    const U16 h = *reinterpret_cast<const U16 *>(p);
#if FBSDF_PACK_F16C && FBSDF_PACK_BYTES == 32
    if constexpr (std::is_same<T, float>::value && pack8<T>::L == 8) {
        pack8<T> r;
        r.v[0] = typename pack8<T>::V(_mm256_cvtph_ps(__m128i(h)));  // all eight at once
        return r;
    }
#endif
    f32x4 q[2];
#if FBSDF_PACK_F16C
    const __m128i v = __m128i(h);
    q[0] = f32x4(_mm_cvtph_ps(v));
    q[1] = f32x4(_mm_cvtph_ps(_mm_unpackhi_epi64(v, v)));
#else
    typedef uint32_t U32 __attribute__((vector_size(16)));
    typedef int32_t I32 __attribute__((vector_size(16)));
    const U16 zero = {};
    const I32 normal_min = I32{} + 0x00800000;  // the smallest exponent field of a normal
    for (int k = 0; k < 2; ++k) {
        // Lane j: half j << 16 (the interleave is punpcklwd / punpckhwd).
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
        const U32 x = k == 0 ? U32(__builtin_shufflevector(h, zero, 0, 8, 1, 9, 2, 10, 3, 11))
                             : U32(__builtin_shufflevector(h, zero, 4, 12, 5, 13, 6, 14, 7, 15));
#else
        const U32 x = k == 0 ? U32(__builtin_shufflevector(zero, h, 0, 8, 1, 9, 2, 10, 3, 11))
                             : U32(__builtin_shufflevector(zero, h, 4, 12, 5, 13, 6, 14, 7, 15));
#endif
        const U32 mag = (x >> 3) & 0x0fffe000u;                    // exponent, mantissa
        const U32 sub = U32(normal_min > I32(mag));                // exponent 0
        const f32x4 f = f32x4(mag + 0x38000000u);
        const f32x4 fix = f32x4(U32(f - 0x1p-14f) & sub);
        q[k] = f32x4(U32(f + fix) | (x & 0x80000000u));
    }
#endif
    return from_quads<T>(q[0], q[1]);
}


// Eight codes q (int8, any alignment) as q |q| in T: the square-root
// companded envelopes of detail/ringing/data.hpp.
template <typename T>
inline pack8<T> load8_squares(const int8_t *p) noexcept {
#if FBSDF_PACK_AVX2
    // vpmovsxbd: the eight codes sign-extended in one instruction.
    const __m256 f = _mm256_cvtepi32_ps(
        _mm256_cvtepi8_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i *>(p))));
    const __m256 sq = _mm256_mul_ps(f, _mm256_andnot_ps(_mm256_set1_ps(-0.0f), f));  // f |f|
    if constexpr (std::is_same<T, float>::value) {
        pack8<T> r;
        r.v[0] = sq;
        return r;
    } else {
        return from_quads<T>(_mm256_castps256_ps128(sq), _mm256_extractf128_ps(sq, 1));
    }
#else
    // Sign extension by interleaving and arithmetic shifts (SSE2 has no
    // pmovsx; the compilers' own int8 -> int32 conversion goes through the
    // stack), then q |q| in float, where abs and multiply are one
    // instruction each.
    typedef int8_t I8 __attribute__((vector_size(16)));
    typedef int16_t I16 __attribute__((vector_size(16)));
    typedef int32_t I32 __attribute__((vector_size(16)));
    typedef int64_t I64 __attribute__((vector_size(16)));
    int64_t bytes;
    std::memcpy(&bytes, p, 8);
    const I8 v = I8(I64{bytes, 0});
    const I16 h =
        I16(__builtin_shufflevector(v, v, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6, 7, 7)) >> 8;
    f32x4 sq[2];  // lanes 0..3, 4..7
    for (int k = 0; k < 2; ++k) {
        const I32 q = k == 0 ? I32(__builtin_shufflevector(h, h, 0, 0, 1, 1, 2, 2, 3, 3)) >> 16
                             : I32(__builtin_shufflevector(h, h, 4, 4, 5, 5, 6, 6, 7, 7)) >> 16;
        const f32x4 f = __builtin_convertvector(q, f32x4);
        sq[k] = f * f32x4(I32(f) & 0x7fffffff);  // f |f|
    }
    return from_quads<T>(sq[0], sq[1]);
#endif
}

// Sum of the lanes in a fixed order, ((x0 + x4) + (x1 + x5)) + ((x2 + x6) +
// (x3 + x7)) (no reassociation asked of the compiler), by whole-vector
// adds and one shuffle instead of lane by lane.
template <typename T>
inline T hsum8(const pack8<T> &x) noexcept {
    if constexpr (pack8<T>::L == 2) {  // doubles in 16-byte vectors: (x0, x1), (x2, x3), ...
        const typename pack8<T>::V a = x.v[0] + x.v[2], b = x.v[1] + x.v[3];
        return (a[0] + a[1]) + (b[0] + b[1]);
    } else {
        typedef T Q __attribute__((vector_size(4 * sizeof(T))));
        Q a;  // x_j + x_{j+4}
        if constexpr (pack8<T>::L == 8)
            a = __builtin_shufflevector(x.v[0], x.v[0], 0, 1, 2, 3) +
                __builtin_shufflevector(x.v[0], x.v[0], 4, 5, 6, 7);
        else
            a = x.v[0] + x.v[1];
        const Q b = a + __builtin_shufflevector(a, a, 1, 0, 3, 2);
        return b[0] + b[2];
    }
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
inline pack8<T> load8(const uint16_t *p) noexcept {
    pack8<T> r;
    for (int j = 0; j < 8; ++j)
        r.v[j] = T(half_to_float(p[j]));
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
inline pack8<T> set8(T x0, T x1, T x2, T x3, T x4, T x5, T x6, T x7) noexcept {
    return pack8<T>{{x0, x1, x2, x3, x4, x5, x6, x7}};
}
template <typename T>
inline pack8<T> convert8(const pack8<double> &x) noexcept {
    pack8<T> r;
    for (int j = 0; j < 8; ++j)
        r.v[j] = T(x.v[j]);
    return r;
}

template <typename T>
inline pack8<T> load8_squares(const int8_t *p) noexcept {
    pack8<T> r;
    for (int j = 0; j < 8; ++j)
        r.v[j] = T(int(p[j]) * (p[j] < 0 ? -int(p[j]) : int(p[j])));
    return r;
}

// Sum of the lanes in a fixed order (no reassociation asked of the compiler).
template <typename T>
inline T hsum8(const pack8<T> &x) noexcept {
    return ((lane(x, 0) + lane(x, 4)) + (lane(x, 1) + lane(x, 5))) +
           ((lane(x, 2) + lane(x, 6)) + (lane(x, 3) + lane(x, 7)));
}

#endif

