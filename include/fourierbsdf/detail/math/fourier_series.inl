// The series kernels of fourier.hpp, included inside a namespace once per
// instruction set (as detail/simd/pack.inl): by fourier.hpp into fbsdf, and by
// bsdf.hpp into fbsdf::avx2 for the AVX2 copy of the queries, where simd::
// names the 32-byte packs. No include guard, no includes.

// Eight lanes of cos/sin((k0 + j) x), j = 0..7, advanced by k0 += 8 with one
// complex rotation by 8x per block. The lanes are independent, so the
// compiler vectorizes the rotation and there is no serial dependency chain of
// length n (which a plain three-term recurrence would have). Six trig calls
// per series, none per term; kept in double so the error stays ~n/8 ulp.
struct TrigLanes {
    double c[8], s[8];
    double c8, s8;

    TrigLanes(double x, int k0) noexcept {
        double cx = std::cos(x), sx = std::sin(x);
        double ck = std::cos(k0 * x), sk = std::sin(k0 * x);
        for (int j = 0; j < 8; ++j) {
            c[j] = ck;
            s[j] = sk;
            double cn = ck * cx - sk * sx;
            sk = sk * cx + ck * sx;
            ck = cn;
        }
        c8 = std::cos(8.0 * x);
        s8 = std::sin(8.0 * x);
    }
    void advance() noexcept {
        for (int j = 0; j < 8; ++j) {
            double cn = c[j] * c8 - s[j] * s8;
            s[j] = s[j] * c8 + c[j] * s8;
            c[j] = cn;
        }
    }
};

// The same lanes from cos x and sin x alone (no trig call at all): lanes by
// rotation, the step cos 8x, sin 8x by three doublings. Used where the
// query already has the cosine and sine of the angle from the direction
// vectors. L is the lane type: double keeps the error ~n/8 ulp of double;
// float (twice the lanes per instruction) drifts by ~n/8 ulp of float, which
// the sampler's CDF inversion tolerates (its result is checked by pdf()).
template <typename L = double>
struct TrigLanesCS {
    L c[8], s[8];
    L c8, s8;

    TrigLanesCS(double cx, double sx) noexcept {
        double cs[9], sn[9];
        multiples(cx, sx, cs, sn);
        for (int j = 0; j < 8; ++j) {
            c[j] = L(cs[j]);
            s[j] = L(sn[j]);
        }
        c8 = L(cs[8]);
        s8 = L(sn[8]);
    }
    // cos(j x), sin(j x) for j = 0..8 by products of the powers 1, 2, 4: a
    // dependency chain of three complex products instead of eight.
    FBSDF_INLINE static void multiples(double cx, double sx, double cs[9], double sn[9]) noexcept {
        cs[0] = 1.0;
        sn[0] = 0.0;
        cs[1] = cx;
        sn[1] = sx;
        cs[2] = cx * cx - sx * sx;
        sn[2] = 2.0 * sx * cx;
        cs[3] = cs[2] * cx - sn[2] * sx;
        sn[3] = sn[2] * cx + cs[2] * sx;
        cs[4] = cs[2] * cs[2] - sn[2] * sn[2];
        sn[4] = 2.0 * sn[2] * cs[2];
        for (int j = 1; j <= 4; ++j) {
            cs[4 + j] = cs[4] * cs[j] - sn[4] * sn[j];
            sn[4 + j] = sn[4] * cs[j] + cs[4] * sn[j];
        }
    }
    void advance() noexcept {
        for (int j = 0; j < 8; ++j) {
            L cn = c[j] * c8 - s[j] * s8;
            s[j] = s[j] * c8 + c[j] * s8;
            c[j] = cn;
        }
    }
};

// cos(k x) for k = 0 .. n-1 (and sin(k x) when s is not null) from cos x,
// sin x; n rounded up to a multiple of 8 is written.
template <typename T>
inline void trig_table_cs(double cx, double sx, int n, T *c, T *s) noexcept {
    TrigLanesCS<> lanes(cx, sx);
    for (int k = 0; k < n; k += 8) {
        for (int j = 0; j < 8; ++j)
            c[k + j] = T(lanes.c[j]);
        if (s)
            for (int j = 0; j < 8; ++j)
                s[k + j] = T(lanes.s[j]);
        lanes.advance();
    }
}

// h(phi) = sum_q re_q cos(q phi) - im_q sin(q phi), its integral from 0,
// H(phi) = re_0 phi + sum_{q>=1} (re_q sin q phi + im_q (cos q phi - 1)) / q,
// and its derivative dh(phi) = -sum_q q (re_q sin q phi + im_q cos q phi),
// from cos phi, sin phi (one trig pair per call, by the caller). `im` may be
// null (a cosine series). Arrays zero padded to a multiple of 8, recip[0] = 0.
template <typename T>
inline void series_eval_cs(const T *re, const T *im, const T *recip, int n, T phi, double cx,
                           double sx, T &h, T &H, T &dh) noexcept {
    using P = simd::pack8<T>;
    alignas(64) static constexpr T kLane[8] = {0, 1, 2, 3, 4, 5, 6, 7};
    const TrigLanesCS<T> lanes(cx, sx);
    P c = simd::load8t<T>(lanes.c), s = simd::load8t<T>(lanes.s), q = simd::load8t<T>(kLane);
    const P c8 = simd::splat8<T>(lanes.c8), s8 = simd::splat8<T>(lanes.s8),
            one = simd::splat8<T>(T(1)), eight = simd::splat8<T>(T(8));
    P hv = simd::zero8<T>(), Hv = simd::zero8<T>(), dv = simd::zero8<T>();
    if (im) {
        for (int k = 0; k < n; k += 8) {
            const P r = simd::load8t<T>(re + k), i = simd::load8t<T>(im + k);
            hv += r * c - i * s;
            dv += (r * s + i * c) * q;
            Hv += (r * s + i * (c - one)) * simd::load8t<T>(recip + k);
            const P cn = c * c8 - s * s8;
            s = s * c8 + c * s8;
            c = cn;
            q += eight;
        }
    } else {
        for (int k = 0; k < n; k += 8) {
            const P r = simd::load8t<T>(re + k), rs = r * s;
            hv += r * c;
            dv += rs * q;
            Hv += rs * simd::load8t<T>(recip + k);
            const P cn = c * c8 - s * s8;
            s = s * c8 + c * s8;
            c = cn;
            q += eight;
        }
    }
    h = simd::hsum8<T>(hv);
    H = re[0] * phi + simd::hsum8<T>(Hv);
    dh = -simd::hsum8<T>(dv);
}

// The integral H of a series (as in series_eval_cs) at the grid points
// phi_g = g * step * pi / 16, g = 0..16 (step 1: [0, pi]; step 2: [0, 2 pi]).
// sin(q phi_g) and cos(q phi_g) depend on q only modulo 32, so the terms
// re_q / q, im_q / q are first summed per residue r and the 17 values cost
// n + 17 * min(n, 32) multiply-adds, whatever the order (the sampler
// brackets its Newton iteration with them). The tables hold, per step and
// residue, the 17 points in the lanes of three packs: each residue adds one
// splat times three packs, and no lane is summed across.
template <typename T>
struct SeriesCdfPoints {
    static constexpr int kPoints = 16, kResidues = 32, kLanes = 24;  // 17 points, padded
    alignas(64) T sin_[2][kResidues][kLanes];
    alignas(64) T cosm1[2][kResidues][kLanes];
    alignas(64) T phi[2][kLanes];  // the points themselves
    SeriesCdfPoints() noexcept {
        for (int st = 0; st < 2; ++st) {
            for (int r = 0; r < kResidues; ++r)
                for (int g = 0; g < kLanes; ++g) {
                    const int h = g * (st + 1);
                    const double x = kPi * double((r * h) % kResidues) / kPoints;
                    sin_[st][r][g] = g <= kPoints ? T(std::sin(x)) : T(0);
                    cosm1[st][r][g] = g <= kPoints ? T(std::cos(x) - 1.0) : T(0);
                }
            for (int g = 0; g < kLanes; ++g)
                phi[st][g] = g <= kPoints ? T(kPi * (g * (st + 1)) / kPoints) : T(0);
        }
    }
    static const SeriesCdfPoints &get() noexcept {
        static const SeriesCdfPoints grid;  // thread-safe one-time initialisation
        return grid;
    }
};

// n: a multiple of 8, the arrays zero padded to it (as series_eval_cs).
// H[g] for g = 0..16; lanes 17..23 of H are written too (zeros).
template <typename T>
inline void series_integral_points(const T *re, const T *im, const T *recip, int n, int step,
                                 T H[SeriesCdfPoints<T>::kLanes]) noexcept {
    using P = simd::pack8<T>;
    using G = SeriesCdfPoints<T>;
    constexpr int R = G::kResidues;
    const G &grid = G::get();
    const int st = step == 1 ? 0 : 1;
    // The per-residue sums (q = r mod 32), eight residues per pack, in
    // registers; residues >= n are zero.
    alignas(64) T b[size_t(R)], c[size_t(R)];
    P b8[size_t(R / 8)], c8[size_t(R / 8)];
    for (int j = 0; j < R / 8; ++j)
        b8[j] = c8[j] = simd::zero8<T>();
    for (int q = 0; q < n; q += R)
        for (int j = 0; j < R / 8; ++j)
            if (q + 8 * j < n) {
                const P rq = simd::load8t<T>(recip + q + 8 * j);
                b8[j] += simd::load8t<T>(re + q + 8 * j) * rq;
                if (im)
                    c8[j] += simd::load8t<T>(im + q + 8 * j) * rq;
            }
    for (int j = 0; j < R / 8; ++j) {
        simd::store8(b + 8 * j, b8[j]);
        simd::store8(c + 8 * j, c8[j]);
    }
    const int nr = n < R ? n : R;
    P acc[3] = {simd::zero8<T>(), simd::zero8<T>(), simd::zero8<T>()};
    if (im) {
        for (int r = 0; r < nr; ++r) {
            const P x = simd::splat8<T>(b[r]), y = simd::splat8<T>(c[r]);
            const T *sg = grid.sin_[st][r], *cg = grid.cosm1[st][r];
            for (int k = 0; k < 3; ++k)
                acc[k] += x * simd::load8t<T>(sg + 8 * k) + y * simd::load8t<T>(cg + 8 * k);
        }
    } else {
        for (int r = 0; r < nr; ++r) {
            const P x = simd::splat8<T>(b[r]);
            const T *sg = grid.sin_[st][r];
            for (int k = 0; k < 3; ++k)
                acc[k] += x * simd::load8t<T>(sg + 8 * k);
        }
    }
    const P r0 = simd::splat8<T>(re[0]);
    for (int k = 0; k < 3; ++k)
        simd::store8(H + 8 * k, r0 * simd::load8t<T>(grid.phi[st] + 8 * k) + acc[k]);
}

// cos(k x), sin(k x) for k = k0 .. k0 + n - 1 (n rounded up to a multiple of 8
// is written: the arrays must have that room).
template <typename T>
inline void trig_table(double x, int k0, int n, T *c, T *s) noexcept {
    TrigLanes lanes(x, k0);
    for (int k = 0; k < n; k += 8) {
        for (int j = 0; j < 8; ++j) {
            c[k + j] = T(lanes.c[j]);
            s[k + j] = T(lanes.s[j]);
        }
        lanes.advance();
    }
}

// sum a[k] b[k] with eight independent partial sums: vectorizes without
// -ffast-math since no reassociation is asked of the compiler.
template <typename T>
inline T dot(const T *a, const T *b, int n) noexcept {
    T acc[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    int k = 0;
    for (; k + 8 <= n; k += 8)
        for (int j = 0; j < 8; ++j)
            acc[j] += a[k + j] * b[k + j];
    for (; k < n; ++k)
        acc[0] += a[k] * b[k];
    return ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
}

// y[k] += w x[k]: the interpolation of stored coefficient arrays (S: float
// or binary16, see TableData).
template <typename T, typename S>
inline void axpy(T *y, const S *x, T w, int n) noexcept {
    const simd::pack8<T> wv = simd::splat8<T>(w);
    int k = 0;
    for (; k + 8 <= n; k += 8)
        simd::store8<T>(y + k, simd::load8t<T>(y + k) + wv * simd::load8<T>(x + k));
    for (; k < n; ++k)
        y[k] += w * T(as_float(x[k]));
}

// axpy whose last, partial pack reads x[k] up to n rounded up to eight (the
// caller guarantees that those entries exist and are finite) and multiplies
// the lanes from n on by zero: y gets y + w x below n, bit for bit as axpy,
// and y + 0 up to the rounded n (y must have that room). No scalar tail,
// whose trip count (n mod 8, different for every row) is a mispredicted
// loop exit per row.
template <typename T, typename S>
FBSDF_INLINE void axpy_padded(T *y, const S *x, T w, int n) noexcept {
    alignas(64) static constexpr T kLow[16] = {1, 1, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0, 0};
    const simd::pack8<T> wv = simd::splat8<T>(w);
    int k = 0;
    for (; k + 8 <= n; k += 8)
        simd::store8<T>(y + k, simd::load8t<T>(y + k) + wv * simd::load8<T>(x + k));
    if (k < n) {
        const simd::pack8<T> low = simd::load8t<T>(kLow + 8 - (n - k));
        simd::store8<T>(y + k, simd::load8t<T>(y + k) + wv * (simd::load8<T>(x + k) * low));
    }
}

// sum_{k=0}^{n-1} a[k] cos(k x), by the three-term recurrence
// cos((k+1)x) = 2 cos x cos(kx) - cos((k-1)x). Meant for short series (the
// marginal in 2 phi_i); long ones go through TrigLanes.
template <typename T, typename A>
inline T cosine_series(const A *a, int n, T x) noexcept {
    if (n <= 0)
        return T(0);
    double c1 = std::cos(double(x)), cprev = c1, ccur = 1.0, sum = double(a[0]);
    for (int k = 1; k < n; ++k) {
        double cnext = k == 1 ? c1 : 2.0 * c1 * ccur - cprev;
        cprev = ccur;
        ccur = cnext;
        sum += double(a[k]) * ccur;
    }
    return T(sum);
}

// h(phi) = sum_{q=0}^{n-1} (re_q cos q phi - im_q sin q phi) and its integral
// H(phi) = re_0 phi + sum_{q>=1} (re_q sin q phi + im_q (cos q phi - 1)) / q
// (docs/representation.md section 3.2). The arrays hold n rounded up to a
// multiple of 8 entries, zero padded; recip[q] = 1/q with recip[0] = 0.
template <typename T>
inline void complex_series_eval(const T *re, const T *im, const T *recip, int n, T phi, T &h,
                                T &H) noexcept {
    TrigLanes lanes(double(phi), 0);
    T hv[8] = {0, 0, 0, 0, 0, 0, 0, 0}, Hv[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    for (int k = 0; k < n; k += 8) {
        for (int j = 0; j < 8; ++j) {
            T c = T(lanes.c[j]), s = T(lanes.s[j]);
            hv[j] += re[k + j] * c - im[k + j] * s;
            Hv[j] += (re[k + j] * s + im[k + j] * (c - T(1))) * recip[k + j];
        }
        lanes.advance();
    }
    h = T(0);
    H = re[0] * phi;
    for (int j = 0; j < 8; ++j) {
        h += hv[j];
        H += Hv[j];
    }
}

// Invert H(phi) = u H(2 pi) on [0, 2 pi) by Newton's method with bisection
// fallback. H(2 pi) = 2 pi re_0 must be positive. The bracket [a, b] keeps
// H(a) <= y <= H(b), so a root stays inside even where h < 0 (a ringing
// series); the tolerance is relative to H(2 pi) and iterations are capped.
// Returns phi; `h` receives the series' value there.
template <typename T>
inline T sample_complex_series(const T *re, const T *im, const T *recip, int n, T u, T &h,
                               int max_iterations = 64) noexcept {
    const T total = T(kTwoPi) * re[0];
    const T y = u * total;
    const T tol = (sizeof(T) == 4 ? T(1e-6) : T(1e-11)) * total;
    T a = 0, b = T(kTwoPi), phi = u * T(kTwoPi), H = 0;
    h = re[0];
    for (int it = 0;; ++it) {
        if (!(phi > a && phi < b))
            phi = T(0.5) * (a + b);
        complex_series_eval(re, im, recip, n, phi, h, H);
        T r = H - y;
        if (std::abs(r) <= tol || b - a <= T(4) * std::numeric_limits<T>::epsilon() ||
            it + 1 >= max_iterations)
            break;
        if (r < T(0))
            a = phi;
        else
            b = phi;
        phi = h != T(0) ? phi - r / h : T(0.5) * (a + b);
    }
    return phi;
}
