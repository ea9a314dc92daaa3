#pragma once

// Precomputed data that lets sample() and pdf() describe one density even on
// tables whose interpolated series ring below zero (issue 7, docs/sampling.md).
//
// Per node pair: an envelope of its series over bins of phi_d (minimum and
// maximum per bin, over every phi_i for anisotropic pairs). Per spline cell
// (mu_i segment x mu_o segment): whether the blended series is provably
// non-negative over the whole cell (azimuth) and whether the marginal is
// (zenith). The proof uses the Bernstein form of the Catmull-Rom weights: on
// a segment the inner two weights are >= 0 and the outer two <= 0, so a lower
// bound of the blend over a bin is sum_{w>0} w min + sum_{w<0} w max, a
// bicubic in the two segment parameters whose Bernstein control points bound
// it from below.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "fourier.hpp"

namespace fbsdf {

// Envelope bins per pi of phi_d: an isotropic series is even, so its
// envelope covers [0, pi]; an anisotropic one covers [0, 2 pi) with twice as
// many bins.
constexpr int kEnvelopeBinsPerPi = 64;

struct RingingData {
    int bins = 0;                       // envelope bins per pair
    bool symmetric = true;              // bins cover [0, pi] (even series)
    std::vector<float> env;             // per pair: bins minima, then bins maxima
    std::vector<uint8_t> azimuth_ok;    // per cell ki * (n-1) + ko: h >= 0 proved
    std::vector<uint8_t> marginal_ok;   // per cell: marginal >= 0 proved
    std::vector<uint8_t> marginal_row_ok;  // per mu_i segment: every cell proved
    bool all_marginal_ok = true;

    const float *envelope(size_t pair_index) const noexcept {
        return env.data() + pair_index * size_t(2 * bins);
    }
};

namespace detail {

// Coefficients of the four Catmull-Rom weights of segment k (as in
// catmull_rom_weights) in the cubic Bernstein basis B_0..B_3 of the segment
// parameter. Hermite basis in Bernstein form: h00 = B0 + B1, h01 = B2 + B3,
// h10 = B1 / 3, h11 = -B2 / 3.
inline void weight_bernstein(const float *nodes, int n, int k, double beta[4][4]) noexcept {
    const double h00[4] = {1, 1, 0, 0}, h01[4] = {0, 0, 1, 1};
    const double h10[4] = {0, 1.0 / 3.0, 0, 0}, h11[4] = {0, 0, -1.0 / 3.0, 0};
    const double x0 = nodes[k], x1 = nodes[k + 1], width = x1 - x0;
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
    double lowest = INFINITY;
    for (int l = 0; l < 4; ++l)
        for (int m = 0; m < 4; ++m) {
            double s = 0;
            for (int a = 0; a < 4; ++a)
                s += bi[a][l] * d[a][m];
            lowest = std::min(lowest, s);
        }
    return lowest;
}

// Envelope of one pair's luminance series over `bins` bins. Isotropic
// (ms = 1): S(phi) = sum_d A[d] cos(d phi) on [0, pi]. Anisotropic: at fixed
// phi_d, S = Re P_0 + sum_{s>=1} Re(e^{i s (2 phi_i + phi_d)} (P_s + conj P_{-s}))
// with P_s = sum_d A[s,d] e^{i d phi_d}, so Re P_0 -+ sum_{s>=1} |P_s + conj P_{-s}|
// bound S over every phi_i. phi_d is sampled at 16 points per period of the
// highest harmonic (bins share their end points), widened by the curvature
// margin below: the bounds hold everywhere, not only at the samples.
inline void pair_envelope(const float *A, int K, int md, int bins, bool symmetric, float *lo,
                          float *hi) {
    const double span = symmetric ? kPi : kTwoPi;
    const int nq = K + md;
    const int per_bin = std::max(1, int(std::ceil(16.0 * nq * span / kTwoPi / bins)));
    const int npts = bins * per_bin + 1;
    // Between samples delta apart a function is at least the chord minus
    // delta^2 / 8 max|f''|, and |d^2 S / d phi_d^2| <= sum (s + d)^2 |A[s,d]|
    // for every phi_i: that margin makes the sampled bounds rigorous.
    double d2 = 0;
    for (int s = -K; s <= K; ++s)
        for (int d = 0; d < md; ++d)
            d2 += double(s + d) * double(s + d) * std::fabs(double(A[(K + s) * md + d]));
    const double delta = span / (npts - 1), margin = delta * delta / 8.0 * d2;
    std::vector<double> values_lo(npts), values_hi(npts), cr(md), ci(md);
    for (int j = 0; j < npts; ++j) {
        const double phi = span * j / (npts - 1);
        const double c1 = std::cos(phi), s1 = std::sin(phi);
        double ck = 1.0, sk = 0.0;
        for (int d = 0; d < md; ++d) {
            cr[d] = ck;
            ci[d] = sk;
            const double cn = ck * c1 - sk * s1;
            sk = sk * c1 + ck * s1;
            ck = cn;
        }
        double t0 = 0, rest = 0;
        for (int s = 0; s <= K; ++s) {
            double pr = 0, pi = 0, qr = 0, qi = 0;
            const float *rp = A + (K + s) * md, *rm = A + (K - s) * md;
            for (int d = 0; d < md; ++d) {
                pr += rp[d] * cr[d];
                pi += rp[d] * ci[d];
            }
            if (s == 0) {
                t0 = pr;
                continue;
            }
            for (int d = 0; d < md; ++d) {
                qr += rm[d] * cr[d];
                qi += rm[d] * ci[d];
            }
            rest += std::hypot(pr + qr, pi - qi);
        }
        values_lo[j] = t0 - rest;
        values_hi[j] = t0 + rest;
    }
    for (int b = 0; b < bins; ++b) {
        double mn = INFINITY, mx = -INFINITY;
        for (int j = b * per_bin; j <= (b + 1) * per_bin; ++j) {
            mn = std::min(mn, values_lo[j]);
            mx = std::max(mx, values_hi[j]);
        }
        mn -= margin;
        mx += margin;
        lo[b] = float(mn);
        hi[b] = float(mx);
        // Round outwards so the float bounds still bound.
        if (double(lo[b]) > mn)
            lo[b] = std::nextafter(lo[b], -INFINITY);
        if (double(hi[b]) < mx)
            hi[b] = std::nextafter(hi[b], INFINITY);
    }
}

}  // namespace detail

// Builds the envelopes and cell certificates of a table. `Data` is TableData
// (templated so this header need not include table.hpp); `marginal(i, o)`
// gives the max_k + 1 marginal coefficients of pair (i, o).
template <typename Data, typename Marginal>
inline RingingData build_ringing_data(const Data &data, int max_k, const Marginal &marginal) {
    RingingData r;
    const int n = int(data.nodes.size());
    const float *nodes = data.nodes.data();
    r.symmetric = max_k == 0;
    // Envelopes take at most 4 times the coefficients. memory (a table
    // must not grow far beyond its file): fewer bins only loosen the floor,
    // the density stays exact.
    const size_t stored = data.pairs.size();
    int per_pi = kEnvelopeBinsPerPi;
    const size_t span = r.symmetric ? 1 : 2;
    while (per_pi > 1 && stored * 2 * span * size_t(per_pi) > data.coeffs.size() * 4)
        per_pi >>= 1;
    r.bins = int(span) * per_pi;
    const int bins = r.bins;
    r.env.assign(size_t(n) * n * 2 * bins, 0.0f);
    for (int i = 0; i < n; ++i)
        for (int o = 0; o < n; ++o) {
            const auto &p = data.pairs[size_t(i) * n + o];
            if (p.ms == 0)
                continue;
            float *e = r.env.data() + (size_t(i) * n + o) * 2 * bins;
            detail::pair_envelope(data.coeffs.data() + p.offset, int(p.ms / 2), int(p.md), bins,
                                  r.symmetric, e, e + bins);
        }
    const int ns = n - 1;
    r.azimuth_ok.assign(size_t(ns) * ns, 0);
    r.marginal_ok.assign(size_t(ns) * ns, 0);
    r.marginal_row_ok.assign(size_t(ns), 0);
    std::vector<double> bseg(size_t(ns) * 16);
    for (int k = 0; k < ns; ++k)
        detail::weight_bernstein(nodes, n, k, reinterpret_cast<double(*)[4]>(&bseg[size_t(k) * 16]));
    const int nm = max_k + 1;
    r.all_marginal_ok = true;
    for (int ki = 0; ki < ns; ++ki) {
        bool row_ok = true;
        const auto *bi = reinterpret_cast<const double(*)[4]>(&bseg[size_t(ki) * 16]);
        for (int ko = 0; ko < ns; ++ko) {
            if (nodes[ki + 1] == nodes[ki] || nodes[ko + 1] == nodes[ko]) {
                // Zero-width segments are never interpolated on.
                r.azimuth_ok[size_t(ki) * ns + ko] = 1;
                r.marginal_ok[size_t(ki) * ns + ko] = 1;
                continue;
            }
            const auto *bo = reinterpret_cast<const double(*)[4]>(&bseg[size_t(ko) * 16]);
            double lo[4][4], hi[4][4];
            // Marginal: M_0 -+ sum_{j>=1} |M_j| bounds it over phi_i.
            for (int a = 0; a < 4; ++a)
                for (int b = 0; b < 4; ++b) {
                    const int i = ki - 1 + a, o = ko - 1 + b;
                    lo[a][b] = hi[a][b] = 0;
                    if (i < 0 || i >= n || o < 0 || o >= n)
                        continue;
                    const float *m = marginal(i, o);
                    double rest = 0;
                    for (int j = 1; j < nm; ++j)
                        rest += std::fabs(double(m[j]));
                    lo[a][b] = m[0] - rest;
                    hi[a][b] = m[0] + rest;
                }
            const bool m_ok = detail::cell_lower_bound(bi, bo, lo, hi) >= 0;
            r.marginal_ok[size_t(ki) * ns + ko] = m_ok;
            row_ok = row_ok && m_ok;
            bool a_ok = true;
            for (int bin = 0; bin < bins && a_ok; ++bin) {
                for (int a = 0; a < 4; ++a)
                    for (int b = 0; b < 4; ++b) {
                        const int i = ki - 1 + a, o = ko - 1 + b;
                        lo[a][b] = hi[a][b] = 0;
                        if (i < 0 || i >= n || o < 0 || o >= n)
                            continue;
                        const float *e = r.envelope(size_t(i) * n + o);
                        lo[a][b] = e[bin];
                        hi[a][b] = e[bins + bin];
                    }
                a_ok = detail::cell_lower_bound(bi, bo, lo, hi) >= 0;
            }
            r.azimuth_ok[size_t(ki) * ns + ko] = a_ok;
        }
        r.marginal_row_ok[size_t(ki)] = row_ok;
        r.all_marginal_ok = r.all_marginal_ok && row_ok;
    }
    return r;
}

}  // namespace fbsdf
