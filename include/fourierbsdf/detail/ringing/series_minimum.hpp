#pragma once

// SeriesMinimum: a rigorous lower bound of the minimum of a pair's Fourier
// series over the torus, the second proof of the ringing build where the
// envelope rule fails (docs/sampling.md), and pair_envelope_fft, the
// envelopes of long series on its FFT sample points.

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstddef>
#include <vector>

#include "../fp_contract.hpp"
#include "../math/fft.hpp"
#include "../math/fourier.hpp"
#include "bounds.hpp"

FBSDF_NO_CONTRACT_BEGIN
namespace fbsdf {
namespace detail {

// Lower bound of the minimum over the torus of
//   F(phi_s, phi_d) = sum_{s=-K..K} sum_{d<md} A[(K + s) md + d] cos(s phi_s + d phi_d)
// (the layout of a stored pair, in double), rigorous up to a rounding slack
// of 1e-12 of sum |A| per transform. K = 0 gives the minimum of a cosine series.
//
// First the cheap proof A[0,0] - sum_{others} |A| (exact if it holds). Else,
// as in pair_envelope, at fixed phi_d F >= B = G_0 - sum_{s>=1} |G_s| over every
// phi_s, with G_0 = sum_d A[0,d] cos(d phi_d) and
// G_s = sum_d A[s,d] e^{i d phi_d} + A[-s,d] e^{-i d phi_d}. B and the
// derivatives of the G are sampled at M >= 2 md points (FFT, spacing delta).
// Between two samples, at any fixed phi_s, F is at least its chord minus
// delta^2 / 8 times the negative part of F''; the chord is >= the smaller B,
// and F'' >= G_0'' - sum |G_s''| is bounded near each sample by Taylor's
// theorem: G_0''(x + y) >= G_0'' - |G_0^(3)| a + min(0, G_0^(4)) a^2 / 2 -
// R_5 a^3 / 6 and |G_s''(x + y)| <= |G_s''| + |G_s^(3)| a + R_{s,4} a^2 / 2
// for |y| <= a = delta / 2, with R_p = sum_d d^p |A| >= sup of the p-th
// derivative. The bound is local, so a lobe's tail near zero stays provable,
// and no first derivative enters (a steep flank costs nothing). A negative
// sample of G_0 (the mean of F over phi_s) proves F < 0 somewhere.
//
// The M points x_e = -2 pi e / M is sampled one residue class
// e = Q p + r (p < P = M / Q) at a time: multiplying coefficient d by
// t_d = e^{-2 pi i d r / M} shifts the function so that the class is a
// P-point transform, and P = next_pow2(2 md) holds the harmonics |d| < md
// without aliasing. The scratch is O(md) however many the points (loading
// holds at most 1.5 x the file), and the Q small transforms cost less than one
// of size M. The rotated twists and the smaller transforms round
// differently from one large transform, by far less than the slack.
class SeriesMinimum {
public:
    double operator()(const double *A, int K, int md) {
        const double *c0 = A + size_t(K) * size_t(md);
        double norm = 0;
        for (size_t k = 0; k < size_t(2 * K + 1) * size_t(md); ++k)
            norm += std::fabs(A[k]);
        const double cheap = c0[0] - (norm - std::fabs(c0[0]));
        if (cheap >= 0 || md <= 1)
            return cheap;
        // A coarse sampling proves most series; finer ones (tighter curvature
        // terms) are tried only where the coarse bound fails by its
        // curvature terms alone: a negative sample of G_0 refutes, and a
        // negative sample of B would stay negative on a finer sampling.
        bool final = false;
        double lowest = double(-INFINITY);
        for (int per_order : {2, 4, 8, 32}) {
            lowest = bound(A, K, md, norm, per_order, final);
            if (lowest >= 0 || final)
                break;
        }
        return lowest;
    }

    // Prepares sampling at M points (a power of two >= 2 md) of
    // series with harmonics d < md; returns P, the samples per residue class.
    // A class's transform folds harmonic d into bin d mod P (the samples of
    // class r, at Q p + r, see only d mod P once the twist
    // e^{-2 pi i d r / M} is applied), so P need not reach 2 md: the scratch
    // is ~80 P bytes, a large share of a small file's load peak if P were
    // 2 md. A point costs md / P (twists) + log2 P
    // (transform), about the least at P ~ md / 2; below 64 P stays 2 md.
    size_t points(size_t M, int md) {
        M_ = M;
        md_ = md;
        const size_t full = next_pow2(size_t(2 * std::max(md, 1)));
        P_ = std::min({M, full, std::max(size_t(64), full / 4)});
        // One plan of the largest size asked for so far serves all
        // (FFT::forward_sized).
        if (fft_.size() < P_)
            fft_ = FFT(P_);
        return P_;
    }
    // Selects residue class r of the points (and r + 1 for even_pair).
    void residue(size_t r) {
        twist(r, t_[0]);
        twist(r + 1, t_[1]);
    }
    // Samples of the last transform: entry p is point e = Q p + r.
    const std::complex<double> *samples() const noexcept { return w_.data(); }
    // Samples of G_0^(ku) + i G_0^(kv): two real functions in one transform
    // through their Hermitian spectra, G^(k) = Re sum_d c_d (i d)^k e^{i d x}.
    void even_transform(const double *c, int ku, int kv) { even(c, ku, t_[0], kv, t_[0]); }
    // Samples of G_0 at class r (real part) and at class r + 1 (imaginary).
    void even_pair(const double *c) { even(c, 0, t_[0], 0, t_[1]); }
    // Samples of G_s^(k).
    void odd_transform(const double *ap, const double *am, int k) {
        const size_t P = P_;
        const std::vector<std::complex<double>> &t = t_[0];
        zeroed(w_, P);
        if (k == 0)
            w_[0] = ap[0] + am[0];
        const Turn plus(k), minus(3 * k);  // i^k, (-i)^k
        for (int d = 1; d < md_; ++d) {
            const double dk = power(d, k);
            const size_t j = size_t(d) & (P - 1);  // folded, see points()
            w_[j] += plus(ap[d] * dk, t[size_t(d)], false);
            w_[(P - j) & (P - 1)] += minus(am[d] * dk, t[size_t(d)], true);
        }
        fft_.forward_sized(w_.data(), P);
    }

private:
    // v = n zeros; a buffer that grows is freed first, so that the old and
    // the new one are not held together at the load's peak (loading holds at
    // most 1.5 x the file).
    template <typename V>
    static void zeroed(V &v, size_t n) {
        if (v.capacity() < n)
            V().swap(v);
        v.assign(n, typename V::value_type());
    }
    // x -> s i^k x, x = t or conj(t) (harmonic -d), in real arithmetic
    // (std::complex multiplication goes through the NaN-checking __muldc3):
    // i^k x is (a re + b im, c re + e im) with a, b, c, e in {0, 1, -1}, so
    // each part is exactly +-re or +-im before the one rounding of s.
    struct Turn {
        double a, b, c, e;
        explicit Turn(int k) noexcept {
            const int q = k & 3;
            a = q == 0 ? 1.0 : q == 2 ? -1.0 : 0.0;
            b = q == 1 ? -1.0 : q == 3 ? 1.0 : 0.0;
            c = -b;
            e = a;
        }
        std::complex<double> operator()(double s, std::complex<double> t, bool conj) const {
            const double tr = t.real(), ti = conj ? -t.imag() : t.imag();
            return {s * (a * tr + b * ti), s * (c * tr + e * ti)};
        }
    };
    // t_d = e^{-2 pi i d r / M}, d < md.
    void twist(size_t r, std::vector<std::complex<double>> &t) const {
        t.resize(size_t(std::max(md_, 1)));
        unit_root_powers(r, M_, size_t(md_), t.data());
    }
    void even(const double *c, int ku, const std::vector<std::complex<double>> &tu, int kv,
              const std::vector<std::complex<double>> &tv) {
        const size_t P = P_;
        zeroed(w_, P);
        w_[0] = std::complex<double>(ku == 0 ? c[0] : 0.0, kv == 0 ? c[0] : 0.0);
        const Turn iu(ku), iv(kv);
        for (int d = 1; d < md_; ++d) {
            // u = c_d d^ku i^ku t_d / 2, v likewise: bin d gets u + i v, bin
            // -d conj(u) + i conj(v).
            const std::complex<double> u = iu(0.5 * c[d] * power(d, ku), tu[size_t(d)], false),
                                       v = iv(0.5 * c[d] * power(d, kv), tv[size_t(d)], false);
            const size_t j = size_t(d) & (P - 1);  // folded, see points()
            w_[j] += std::complex<double>(u.real() - v.imag(), u.imag() + v.real());
            w_[(P - j) & (P - 1)] += std::complex<double>(u.real() + v.imag(), v.real() - u.imag());
        }
        fft_.forward_sized(w_.data(), P);
    }

    double bound(const double *A, int K, int md, double norm, int per_order, bool &final) {
        const double *c0 = A + size_t(K) * size_t(md);
        const size_t M = next_pow2(size_t(std::max(16, per_order * md)));
        const size_t P = points(M, md), Q = M / P;
        const double delta = kTwoPi / double(M), a = 0.5 * delta;
        const double slack = 1e-12 * norm * (2 + 3 * K);
        const double r5 = moment(c0, nullptr, md, 5);
        r4_.resize(size_t(K) + 1);
        for (int s = 1; s <= K; ++s)
            r4_[size_t(s)] =
                moment(A + size_t(K + s) * size_t(md), A + size_t(K - s) * size_t(md), md, 4);
        // Value and curvature bounds of class 0 (the last class's right
        // neighbours), of the previous class and of this one.
        zeroed(values_, 6 * P);
        double *const first_v = values_.data(), *const first_c = first_v + P;
        const double *prev_v = first_v, *prev_c = first_c;
        double lowest = double(INFINITY);
        auto chords = [&](const double *vj, const double *cj, const double *vk, const double *ck,
                          size_t shift) {
            for (size_t p = 0; p < P; ++p) {
                const size_t k = p + shift < P ? p + shift : 0;
                const double c = std::min(0.0, std::min(cj[p], ck[k]));
                lowest = std::min(lowest, std::min(vj[p], vk[k]) + delta * delta / 8 * c);
            }
        };
        for (size_t r = 0; r < Q; ++r) {
            double *v = r == 0 ? first_v : values_.data() + (r & 1 ? 2 : 4) * P, *cv = v + P;
            residue(r);
            even_transform(c0, 0, 2);
            double low = double(INFINITY);
            for (size_t p = 0; p < P; ++p) {
                v[p] = w_[p].real();
                cv[p] = w_[p].imag();
                low = std::min(low, v[p]);
            }
            if (low < -slack) {
                final = true;
                return low;
            }
            even_transform(c0, 3, 4);
            for (size_t p = 0; p < P; ++p)
                cv[p] += -std::fabs(w_[p].real()) * a + std::min(0.0, w_[p].imag()) * a * a / 2 -
                         r5 * a * a * a / 6;
            for (int s = 1; s <= K; ++s) {
                const double *ap = A + size_t(K + s) * size_t(md),
                             *am = A + size_t(K - s) * size_t(md);
                odd_transform(ap, am, 0);
                low = double(INFINITY);
                for (size_t p = 0; p < P; ++p) {
                    v[p] -= std::abs(w_[p]);
                    low = std::min(low, v[p]);
                }
                if (low < -slack) {  // later terms only lower the bound
                    final = true;
                    return low;
                }
                const double r4 = r4_[size_t(s)];
                odd_transform(ap, am, 2);
                for (size_t p = 0; p < P; ++p)
                    cv[p] -= std::abs(w_[p]) + r4 * a * a / 2;
                odd_transform(ap, am, 3);
                for (size_t p = 0; p < P; ++p)
                    cv[p] -= std::abs(w_[p]) * a;
            }
            if (r > 0)
                chords(prev_v, prev_c, v, cv, 0);  // points Q p + r - 1, Q p + r
            prev_v = v;
            prev_c = cv;
        }
        chords(prev_v, prev_c, first_v, first_c, 1);  // Q p + Q - 1, Q (p + 1)
        return lowest - slack;
    }

    // sum_{d>=1} d^p (|x_d| + |y_d|)
    static double moment(const double *x, const double *y, int md, int p) noexcept {
        double r = 0;
        for (int d = 1; d < md; ++d)
            r += power(d, p) * (std::fabs(x[d]) + (y ? std::fabs(y[d]) : 0.0));
        return r;
    }
    static double power(int d, int k) noexcept {
        double r = 1.0;
        for (int j = 0; j < k; ++j)
            r *= d;
        return r;
    }
    FFT fft_;
    size_t M_ = 1, P_ = 1;
    int md_ = 0;
    std::vector<std::complex<double>> t_[2], w_;
    std::vector<double> values_, r4_;
};

// pair_envelope at FFT sample points, for long series (direct sampling costs md
// operations per sample): per_bin is rounded up to a power of two, so the
// samples are FFT points over the circle, taken class by class
// (SeriesMinimum) and folded into the bins as they come.
inline void pair_envelope_fft(const float *A, int K, int md, int bins, bool symmetric, float *lo,
                              float *hi, SeriesMinimum &minimum) {
    const double span = symmetric ? kPi : kTwoPi;
    const int nq = md;
    const int need = std::max(1, int(std::ceil(16.0 * nq * span / kTwoPi / bins)));
    int per_bin = 1;
    while (per_bin < need)
        per_bin *= 2;
    const size_t npts = size_t(bins) * size_t(per_bin) + 1;
    const size_t M = size_t(bins) * size_t(per_bin) * (symmetric ? 2 : 1);
    const double margin = envelope_margin(A, K, md, span / double(npts - 1));
    std::vector<double> a(A, A + size_t(2 * K + 1) * size_t(md)),
        mn(size_t(bins), static_cast<double>(INFINITY)),
        mx(size_t(bins), static_cast<double>(-INFINITY));
    const size_t P = minimum.points(M, md), Q = M / P;
    // Grid point e is phi = 2 pi j / M with j = M - e (mod M); sample j
    // bounds bin j / per_bin and, at a bin's start, the bin before.
    auto put = [&](size_t j, double vlo, double vhi) {
        if (j >= npts)
            return;
        const size_t b = j / size_t(per_bin);
        if (b < size_t(bins)) {
            mn[b] = std::min(mn[b], vlo);
            mx[b] = std::max(mx[b], vhi);
        }
        if (b > 0 && j % size_t(per_bin) == 0) {
            mn[b - 1] = std::min(mn[b - 1], vlo);
            mx[b - 1] = std::max(mx[b - 1], vhi);
        }
    };
    auto fold = [&](size_t e, double vlo, double vhi) {
        const size_t j = (M - e) % M;
        put(j, vlo, vhi);
        if (j == 0)
            put(M, vlo, vhi);  // phi = 2 pi, the last sample of [0, 2 pi]
    };
    const double *c0 = a.data() + size_t(K) * size_t(md);
    if (K == 0) {
        // Real samples: two classes per transform.
        for (size_t r = 0; r < Q; r += 2) {
            minimum.residue(r);
            minimum.even_pair(c0);
            const std::complex<double> *w = minimum.samples();
            for (size_t p = 0; p < P; ++p) {
                fold(Q * p + r, w[p].real(), w[p].real());
                if (r + 1 < Q)
                    fold(Q * p + r + 1, w[p].imag(), w[p].imag());
            }
        }
    } else {
        std::vector<double> vlo(P), vhi(P);
        for (size_t r = 0; r < Q; ++r) {
            minimum.residue(r);
            minimum.even_transform(c0, 0, 0);
            for (size_t p = 0; p < P; ++p)
                vlo[p] = vhi[p] = minimum.samples()[p].real();
            for (int s = 1; s <= K; ++s) {
                minimum.odd_transform(a.data() + size_t(K + s) * size_t(md),
                                   a.data() + size_t(K - s) * size_t(md), 0);
                for (size_t p = 0; p < P; ++p) {
                    const double x = std::abs(minimum.samples()[p]);
                    vlo[p] -= x;
                    vhi[p] += x;
                }
            }
            for (size_t p = 0; p < P; ++p)
                fold(Q * p + r, vlo[p], vhi[p]);
        }
    }
    for (int b = 0; b < bins; ++b)
        outward_bounds(mn[size_t(b)], mx[size_t(b)], margin, lo[b], hi[b]);
}

}  // namespace detail
}  // namespace fbsdf
FBSDF_NO_CONTRACT_END
