#pragma once

// The cheap proofs of the ringing build (docs/sampling.md): the envelope
// rule. On a spline segment the inner two Catmull-Rom weights are >= 0 and
// the outer two <= 0, so a lower bound of the blend over a bin is
// sum_{w>0} w min + sum_{w<0} w max, a bicubic in the two segment parameters
// whose Bernstein control points bound it from below; and the pairs'
// envelopes (minimum and maximum per bin of phi_d) that it takes.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "../fp_contract.hpp"
#include "../math/fourier.hpp"
#include "data.hpp"

FBSDF_NO_CONTRACT_BEGIN
namespace fbsdf {
namespace detail {

// Coefficients of the four Catmull-Rom weights of segment k (as in
// catmull_rom_weights) in the cubic Bernstein basis B_0..B_3 of the segment
// parameter. Hermite basis in Bernstein form: h00 = B0 + B1, h01 = B2 + B3,
// h10 = B1 / 3, h11 = -B2 / 3.
inline void weight_bernstein(const float *nodes, int n, int k, double beta[4][4]) noexcept {
    const double h00[4] = {1, 1, 0, 0}, h01[4] = {0, 0, 1, 1};
    const double h10[4] = {0, 1.0 / 3.0, 0, 0}, h11[4] = {0, 0, -1.0 / 3.0, 0};
    const double x0 = double(nodes[k]), x1 = double(nodes[k + 1]), width = x1 - x0;
    for (int m = 0; m < 4; ++m) {
        beta[0][m] = 0;
        beta[1][m] = h00[m];
        beta[2][m] = h01[m];
        beta[3][m] = 0;
        if (k > 0) {
            const double s0 = width / (x1 - double(nodes[k - 1]));
            beta[0][m] -= h10[m] * s0;
            beta[2][m] += h10[m] * s0;
        } else {
            beta[1][m] -= h10[m];
            beta[2][m] += h10[m];
        }
        if (k + 2 < n) {
            const double s1 = width / (double(nodes[k + 2]) - x0);
            beta[1][m] -= h11[m] * s1;
            beta[3][m] += h11[m] * s1;
        } else {
            beta[1][m] -= h11[m];
            beta[2][m] += h11[m];
        }
    }
}

// Smallest Bernstein control point of the bicubic sum_ab wi_a(t) wo_b(u) E[a][b]
// where E[a][b] is lo[a][b] when the weight product is >= 0 (a, b both inner or
// both outer) and hi[a][b] otherwise: a lower bound of the blend over the cell.
inline double cell_lower_bound(const double bi[4][4], const double bo[4][4],
                               const double lo[4][4], const double hi[4][4]) noexcept {
    double e[4][4], d[4][4];
    for (int a = 0; a < 4; ++a)
        for (int b = 0; b < 4; ++b) {
            const bool inner_a = a == 1 || a == 2, inner_b = b == 1 || b == 2;
            e[a][b] = inner_a == inner_b ? lo[a][b] : hi[a][b];
        }
    for (int a = 0; a < 4; ++a)
        for (int m = 0; m < 4; ++m) {
            double s = 0;
            for (int b = 0; b < 4; ++b)
                s += bo[b][m] * e[a][b];
            d[a][m] = s;
        }
    double lowest = double(INFINITY);
    for (int l = 0; l < 4; ++l)
        for (int m = 0; m < 4; ++m) {
            double s = 0;
            for (int a = 0; a < 4; ++a)
                s += bi[a][l] * d[a][m];
            lowest = std::min(lowest, s);
        }
    return lowest;
}

// lo = mn - margin and hi = mx + margin rounded outwards to float, so that
// the float bounds still bound.
inline void outward_bounds(double mn, double mx, double margin, float &lo, float &hi) noexcept {
    mn -= margin;
    mx += margin;
    lo = float(mn);
    hi = float(mx);
    if (double(lo) > mn)
        lo = std::nextafter(lo, -INFINITY);
    if (double(hi) < mx)
        hi = std::nextafter(hi, INFINITY);
}

// Minimum of the lower and maximum of the upper samples per bin (bins share
// their end samples), widened by `margin` and rounded outwards to float.
inline void envelope_bins(const double *values_lo, const double *values_hi, int per_bin, int bins,
                          double margin, float *lo, float *hi) {
    for (int b = 0; b < bins; ++b) {
        double mn = double(INFINITY), mx = double(-INFINITY);
        for (int j = b * per_bin; j <= (b + 1) * per_bin; ++j) {
            mn = std::min(mn, values_lo[j]);
            mx = std::max(mx, values_hi[j]);
        }
        outward_bounds(mn, mx, margin, lo[b], hi[b]);
    }
}

// lo / hi[a][b] = bound(i, o) for the 4 x 4 node pairs (ki - 1 + a,
// ko - 1 + b) that a cell's Catmull-Rom weights blend; 0 outside the table
// (those weights are 0).
template <typename Bound>
inline void neighbour_bounds(int ki, int ko, int n, double lo[4][4], double hi[4][4],
                             const Bound &bound) {
    for (int a = 0; a < 4; ++a)
        for (int b = 0; b < 4; ++b) {
            const int i = ki - 1 + a, o = ko - 1 + b;
            lo[a][b] = hi[a][b] = 0;
            if (i >= 0 && i < n && o >= 0 && o < n)
                bound(i, o, lo[a][b], hi[a][b]);
        }
}

// The marginal sum_j M_j cos(2 j phi_i) lies within M_0 -+ sum_{j>=1} |M_j|.
inline void marginal_bounds(const float *m, int nm, double &lo, double &hi) noexcept {
    double rest = 0;
    for (int j = 1; j < nm; ++j)
        rest += std::fabs(double(m[j]));
    lo = double(m[0]) - rest;
    hi = double(m[0]) + rest;
}

// Writes an envelope block of RingingData: bounds lo / hi of `bins` bins as
// codes q standing for q |q| scale, minima rounded down and maxima up (in
// double, where the products are exact), so the decoded values still bound.
inline void quantize_envelope(const float *lo, const float *hi, int bins, int shift,
                              int8_t *out) noexcept {
    constexpr int kCode = 127;
    constexpr double kTop = double(kCode) * kCode;
    double m = 0;
    for (int b = 0; b < bins; ++b)
        m = std::max(m, std::max(std::fabs(double(lo[b])), std::fabs(double(hi[b]))));
    float scale = float(m / kTop);
    if (m > 0)
        scale = std::max(scale, std::numeric_limits<float>::denorm_min());
    while (double(scale) * kTop < m)
        scale = std::nextafter(scale, INFINITY);
    std::memcpy(out, &scale, sizeof(float));
    out[4] = int8_t(shift);
    int8_t *ql = out + RingingData::kHeader, *qh = ql + bins;
    auto code = [&](double x) {  // nearest code, before the outward correction
        const double r = std::sqrt(std::fabs(x) / double(scale));
        return int(std::lround(x < 0 ? -r : r));
    };
    for (int b = 0; b < bins; ++b) {
        int l = 0, h = 0;
        if (scale > 0) {
            l = std::max(-kCode, std::min(kCode, code(double(lo[b]))));
            while (l > -kCode && RingingData::decode(l) * double(scale) > double(lo[b]))
                --l;
            h = std::max(-kCode, std::min(kCode, code(double(hi[b]))));
            while (h < kCode && RingingData::decode(h) * double(scale) < double(hi[b]))
                ++h;
        }
        ql[b] = int8_t(l);
        qh[b] = int8_t(h);
    }
}

// The curvature margin of pair_envelope: between samples delta apart a
// function is at least the chord minus delta^2 / 8 max|f''|. The chord is
// taken at fixed phi_s (every phi_s: the samples bound S over all of them),
// where |d^2 S / d phi_d^2| <= sum d^2 |A[s,d]|: the phi_d harmonics are
// d < md whatever K (at fixed phi_i they would be s + d).
inline double envelope_margin(const float *A, int K, int md, double delta) noexcept {
    double d2 = 0;
    for (int s = -K; s <= K; ++s)
        for (int d = 0; d < md; ++d)
            d2 += double(d) * double(d) * std::fabs(double(A[(K + s) * md + d]));
    return delta * delta / 8.0 * d2;
}

// Envelope of one pair's luminance series over `bins` bins. Isotropic
// (ms = 1): S(phi) = sum_d A[d] cos(d phi) on [0, pi]. Anisotropic: at fixed
// phi_d, S = Re P_0 + sum_{s>=1} Re(e^{i s phi_s} (P_s + conj P_{-s})) with
// phi_s = 2 phi_i + phi_d and P_s = sum_d A[s,d] e^{i d phi_d}, so
// Re P_0 -+ sum_{s>=1} |P_s + conj P_{-s}| bound S over every phi_s, i.e.
// every phi_i. phi_d is sampled at 16 points per period of its highest
// harmonic md - 1 (bins share their end points), widened by the curvature
// margin: the bounds hold everywhere, not only at the samples.
inline void pair_envelope(const float *A, int K, int md, int bins, bool symmetric, float *lo,
                          float *hi) {
    const double span = symmetric ? kPi : kTwoPi;
    const int nq = md;
    const int per_bin = std::max(1, int(std::ceil(16.0 * nq * span / kTwoPi / bins)));
    const int npts = bins * per_bin + 1;
    // The curvature margin makes the sampled bounds rigorous.
    const double delta = span / (npts - 1), margin = envelope_margin(A, K, md, delta);
    // Four points at a time, one per lane: the rotation and the sums of each
    // point are the one-point code's, in the same order (the same bits), as
    // four independent chains instead of one whose latency sets the pace.
    constexpr int L = 4;
    // (static_cast: `v(size_t(n))` would declare a function.)
    std::vector<double> values_lo(static_cast<size_t>(npts)),
        values_hi(static_cast<size_t>(npts)), cr(static_cast<size_t>(md * L)),
        ci(static_cast<size_t>(md * L));
    for (int j0 = 0; j0 < npts; j0 += L) {
        double c1[L], s1[L], ck[L], sk[L];
        for (int l = 0; l < L; ++l) {
            const int j = std::min(j0 + l, npts - 1);
            const double phi = span * j / (npts - 1);
            c1[l] = std::cos(phi);
            s1[l] = std::sin(phi);
            ck[l] = 1.0;
            sk[l] = 0.0;
        }
        for (int d = 0; d < md; ++d)
            for (int l = 0; l < L; ++l) {
                cr[size_t(d * L + l)] = ck[l];
                ci[size_t(d * L + l)] = sk[l];
                const double cn = ck[l] * c1[l] - sk[l] * s1[l];
                sk[l] = sk[l] * c1[l] + ck[l] * s1[l];
                ck[l] = cn;
            }
        double t0[L] = {}, rest[L] = {};
        for (int s = 0; s <= K; ++s) {
            double pr[L] = {}, pi[L] = {}, qr[L] = {}, qi[L] = {};
            const float *rp = A + (K + s) * md, *rm = A + (K - s) * md;
            if (s == 0) {
                for (int d = 0; d < md; ++d)
                    for (int l = 0; l < L; ++l)
                        pr[l] += double(rp[d]) * cr[size_t(d * L + l)];
                for (int l = 0; l < L; ++l)
                    t0[l] = pr[l];
                continue;
            }
            for (int d = 0; d < md; ++d)
                for (int l = 0; l < L; ++l) {
                    pr[l] += double(rp[d]) * cr[size_t(d * L + l)];
                    pi[l] += double(rp[d]) * ci[size_t(d * L + l)];
                }
            for (int d = 0; d < md; ++d)
                for (int l = 0; l < L; ++l) {
                    qr[l] += double(rm[d]) * cr[size_t(d * L + l)];
                    qi[l] += double(rm[d]) * ci[size_t(d * L + l)];
                }
            for (int l = 0; l < L; ++l)
                rest[l] += std::hypot(pr[l] + qr[l], pi[l] - qi[l]);
        }
        for (int l = 0; l < L && j0 + l < npts; ++l) {
            values_lo[size_t(j0 + l)] = t0[l] - rest[l];
            values_hi[size_t(j0 + l)] = t0[l] + rest[l];
        }
    }
    envelope_bins(values_lo.data(), values_hi.data(), per_bin, bins, margin, lo, hi);
}

}  // namespace detail
}  // namespace fbsdf
FBSDF_NO_CONTRACT_END
