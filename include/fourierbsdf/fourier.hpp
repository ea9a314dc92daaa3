#pragma once

// Fourier series kernels (DESIGN.md sections 2 and 3): cos/sin of multiples
// by rotation (no trig call per term), vector-friendly dot/axpy, and the
// evaluation, integration and inversion of a 1D series with complex
// coefficients  h(phi) = sum_{q>=0} Re(c_q e^{i q phi}).

#include <cmath>
#include <limits>

namespace fbsdf {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 6.28318530717958647692;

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
// vectors.
struct TrigLanesCS {
    double c[8], s[8];
    double c8, s8;

    TrigLanesCS(double cx, double sx) noexcept {
        double ck = 1.0, sk = 0.0;
        for (int j = 0; j < 8; ++j) {
            c[j] = ck;
            s[j] = sk;
            double cn = ck * cx - sk * sx;
            sk = sk * cx + ck * sx;
            ck = cn;
        }
        double c2 = cx * cx - sx * sx, s2 = 2.0 * sx * cx;
        double c4 = c2 * c2 - s2 * s2, s4 = 2.0 * s2 * c2;
        c8 = c4 * c4 - s4 * s4;
        s8 = 2.0 * s4 * c4;
    }
    void advance() noexcept {
        for (int j = 0; j < 8; ++j) {
            double cn = c[j] * c8 - s[j] * s8;
            s[j] = s[j] * c8 + c[j] * s8;
            c[j] = cn;
        }
    }
};

// cos(k x) for k = 0 .. n-1 (and sin(k x) when s is not null) from cos x,
// sin x; n rounded up to a multiple of 8 is written.
template <typename T>
inline void trig_table_cs(double cx, double sx, int n, T *c, T *s) noexcept {
    TrigLanesCS lanes(cx, sx);
    for (int k = 0; k < n; k += 8) {
        for (int j = 0; j < 8; ++j)
            c[k + j] = T(lanes.c[j]);
        if (s)
            for (int j = 0; j < 8; ++j)
                s[k + j] = T(lanes.s[j]);
        lanes.advance();
    }
}

// h(phi) = sum_q re_q cos(q phi) - im_q sin(q phi) and its integral from 0,
// H(phi) = re_0 phi + sum_{q>=1} (re_q sin q phi + im_q (cos q phi - 1)) / q,
// from cos phi, sin phi (one trig pair per call, by the caller). `im` may be
// null (a cosine series). Arrays zero padded to a multiple of 8, recip[0] = 0.
template <typename T>
inline void series_eval_cs(const T *re, const T *im, const T *recip, int n, T phi, double cx,
                           double sx, T &h, T &H) noexcept {
    TrigLanesCS lanes(cx, sx);
    T hv[8] = {0, 0, 0, 0, 0, 0, 0, 0}, Hv[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    for (int k = 0; k < n; k += 8) {
        if (im) {
            for (int j = 0; j < 8; ++j) {
                T c = T(lanes.c[j]), s = T(lanes.s[j]);
                hv[j] += re[k + j] * c - im[k + j] * s;
                Hv[j] += (re[k + j] * s + im[k + j] * (c - T(1))) * recip[k + j];
            }
        } else {
            for (int j = 0; j < 8; ++j) {
                hv[j] += re[k + j] * T(lanes.c[j]);
                Hv[j] += re[k + j] * T(lanes.s[j]) * recip[k + j];
            }
        }
        lanes.advance();
    }
    h = ((hv[0] + hv[4]) + (hv[1] + hv[5])) + ((hv[2] + hv[6]) + (hv[3] + hv[7]));
    H = re[0] * phi + (((Hv[0] + Hv[4]) + (Hv[1] + Hv[5])) + ((Hv[2] + Hv[6]) + (Hv[3] + Hv[7])));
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

// y[k] += w x[k]: the interpolation of stored (float) coefficient arrays.
template <typename T>
inline void axpy(T *y, const float *x, T w, int n) noexcept {
    for (int k = 0; k < n; ++k)
        y[k] += w * T(x[k]);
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
// (DESIGN.md section 3, azimuth step). The arrays hold n rounded up to a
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

}  // namespace fbsdf
