#pragma once

// Precomputed data that lets sample() and pdf() describe one density even on
// tables whose interpolated series ring below zero (issue 7, docs/sampling.md).
//
// Per node pair: an envelope of its series over bins of phi_d (minimum and
// maximum per bin, over every phi_i for anisotropic pairs). Per spline cell
// (mu_i segment x mu_o segment): whether the blended series is provably
// non-negative over the whole cell (azimuth) and whether the marginal is
// (zenith). Two proofs, cheap first. The envelope rule: on a segment the
// inner two Catmull-Rom weights are >= 0 and the outer two <= 0, so a lower
// bound of the blend over a bin is sum_{w>0} w min + sum_{w<0} w max, a
// bicubic in the two segment parameters whose Bernstein control points bound
// it from below. Where that fails, the control series (CellProver): the
// blend in the Bernstein basis of both segment parameters has one Fourier
// series per control point, whose minimum is bounded rigorously
// (SeriesMinimum).

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <vector>

#include "../../error.hpp"
#include "../math/fft.hpp"
#include "../math/fourier.hpp"

FBSDF_NO_CONTRACT_BEGIN
namespace fbsdf {

// Envelope bins per pi of phi_d: an isotropic series is even, so its
// envelope covers [0, pi]; an anisotropic one covers [0, 2 pi) with twice as
// many bins.
constexpr int kEnvelopeBinsPerPi = 16;
// Envelope bytes allowed per byte of coefficients (issue 6: a loaded table
// stays near its file's size).
constexpr double kEnvelopeBudget = 0.35;
// Envelope bytes per byte of coefficients up to which a table's load keeps
// every pair's envelopes while it proves the cells (build_ringing_data).
constexpr double kStoredEnvelopeShare = 0.15;

// One pair's envelope as the queries read it: bins >> shift minima and
// maxima, code q standing for q |q| scale (rounded outwards, so the decoded
// values still bound the series: a square-root companding keeps the small
// values of a lobe's tail, where the floor is decided, to 1 / 127^2 of the
// pair's largest bound). Common bin b is the pair's bin b >> shift.
struct EnvelopeView {
    float scale = 0;
    int shift = 0;
    const int8_t *lo = nullptr, *hi = nullptr;
};

// A bit per spline cell (a byte per cell weighed as much as the
// coefficients of a table of a few orders, issue 6): cell (ki, ko) of
// mu_i segment ki and mu_o segment ko is bit ki * cols + ko.
struct CellBits {
    std::vector<uint64_t> words;
    size_t count = 0, cols = 0;
    void assign(size_t rows, size_t columns) {
        count = rows * columns;
        cols = columns;
        words.assign((count + 63) / 64, 0);
    }
    bool operator[](size_t k) const noexcept { return (words[k >> 6] >> (k & 63)) & 1u; }
    bool cell(int ki, int ko) const noexcept { return (*this)[index(ki, ko)]; }
    void set(int ki, int ko, bool v) noexcept {
        const size_t k = index(ki, ko);
        const uint64_t m = uint64_t(1) << (k & 63);
        words[k >> 6] = v ? words[k >> 6] | m : words[k >> 6] & ~m;
    }
    size_t index(int ki, int ko) const noexcept { return size_t(ki) * cols + size_t(ko); }
    size_t size() const noexcept { return count; }
    size_t bytes() const noexcept { return words.size() * sizeof(uint64_t); }
    bool operator==(const CellBits &o) const noexcept {
        return count == o.count && cols == o.cols && words == o.words;
    }
};

struct RingingData {
    static constexpr uint16_t kNoEnvelope = 0xffff;
    static constexpr int kHeader = 5;  // scale (float), shift
    static constexpr size_t kGroup = 64;  // pairs per entry of env_base

    int bins = 0;                       // common envelope bins over [0, pi] or [0, 2 pi)
    bool symmetric = true;              // bins cover [0, pi] (even series)
    // Per pair slot k (Table::slot): its envelope block starts at
    // env_base[k / kGroup] + env_at[k] in env (kNoEnvelope: none, for an
    // empty pair or one that no query reads, see build_ringing_data; all
    // three are empty where no query reads any). A block is the scale, the shift,
    // then the codes of the minima and of the maxima. A pair gets fewer bins
    // than `bins` where its highest harmonic is low (a coarse bin loses
    // little on a slow series), a byte per bound instead of a float, and two
    // bytes of offset: the envelopes must not make a table far larger than
    // its file (issue 6).
    std::vector<uint16_t> env_at;
    std::vector<uint32_t> env_base;
    std::vector<int8_t> env;
    CellBits azimuth_ok;     // per cell (ki, ko): h >= 0 proved
    CellBits marginal_ok;    // per cell: marginal >= 0 proved
    std::vector<uint8_t> marginal_row_ok;  // per mu_i segment: every cell proved
    bool all_marginal_ok = true;
    // The cells of marginal_ok == 0, row by row: row ki's are the ko in
    // unproved_ko[unproved_at[ki] .. unproved_at[ki + 1]), ascending. The
    // incident normaliser and the zenith search visit only these (a scan of
    // the row's bytes cost every query O(n)).
    std::vector<uint32_t> unproved_at;
    std::vector<uint16_t> unproved_ko;
    // Row ki's unproved cells as [first, last).
    void unproved(int ki, const uint16_t *&first, const uint16_t *&last) const noexcept {
        first = unproved_ko.data() + unproved_at[size_t(ki)];
        last = unproved_ko.data() + unproved_at[size_t(ki) + 1];
    }

    // False for a pair without an envelope (it contributes nothing; env_at
    // is empty where no query reads one).
    bool envelope(size_t pair_index, EnvelopeView &v) const noexcept {
        if (pair_index >= env_at.size())
            return false;
        const uint16_t at = env_at[pair_index];
        if (at == kNoEnvelope)
            return false;
        const int8_t *b = env.data() + env_base[pair_index / kGroup] + at;
        std::memcpy(&v.scale, b, sizeof(float));
        v.shift = b[4];
        v.lo = b + kHeader;
        v.hi = v.lo + (bins >> v.shift);
        return true;
    }
    // Code q stands for square(q) x scale.
    static constexpr int square(int q) noexcept { return q * (q < 0 ? -q : q); }
    static double decode(int q) noexcept { return double(square(q)); }
    // Decoded bounds of common bin `bin` (zero for a pair without an
    // envelope), in double as the load-time proofs use them.
    void envelope_bounds(size_t pair_index, int bin, double &lo, double &hi) const noexcept {
        lo = hi = 0;
        if (pair_index < env_at.size() && env_at[pair_index] != kNoEnvelope)
            block_bounds(env.data() + env_base[pair_index / kGroup] + env_at[pair_index], bins,
                         bin, lo, hi);
    }
    // The same from block b.
    static void block_bounds(const int8_t *b, int bins, int bin, double &lo, double &hi) noexcept {
        float scale;
        std::memcpy(&scale, b, sizeof(float));
        const int shift = b[4];
        lo = decode(b[kHeader + (bin >> shift)]) * double(scale);
        hi = decode(b[kHeader + (bins >> shift) + (bin >> shift)]) * double(scale);
    }
    // Bytes of a block of pb bins.
    static constexpr size_t block_bytes(int pb) noexcept { return kHeader + 2 * size_t(pb); }
    size_t memory_bytes() const noexcept {
        return env_at.size() * sizeof(uint16_t) + env_base.size() * sizeof(uint32_t) +
               env.size() + azimuth_ok.bytes() + marginal_ok.bytes() + marginal_row_ok.size() +
               unproved_at.size() * sizeof(uint32_t) + unproved_ko.size() * sizeof(uint16_t);
    }
};
// A group's blocks must stay within reach of 16-bit offsets.
static_assert(RingingData::kGroup * (RingingData::kHeader + 2 * 2 * kEnvelopeBinsPerPi) <
                  RingingData::kNoEnvelope,
              "envelope offsets overflow 16 bits");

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
    // (static_cast: `v(size_t(n))` would declare a function.)
    std::vector<double> values_lo(static_cast<size_t>(npts)),
        values_hi(static_cast<size_t>(npts)), cr(static_cast<size_t>(md)),
        ci(static_cast<size_t>(md));
    for (int j = 0; j < npts; ++j) {
        const double phi = span * j / (npts - 1);
        const double c1 = std::cos(phi), s1 = std::sin(phi);
        double ck = 1.0, sk = 0.0;
        for (int d = 0; d < md; ++d) {
            cr[size_t(d)] = ck;
            ci[size_t(d)] = sk;
            const double cn = ck * c1 - sk * s1;
            sk = sk * c1 + ck * s1;
            ck = cn;
        }
        double t0 = 0, rest = 0;
        for (int s = 0; s <= K; ++s) {
            double pr = 0, pi = 0, qr = 0, qi = 0;
            const float *rp = A + (K + s) * md, *rm = A + (K - s) * md;
            for (int d = 0; d < md; ++d) {
                pr += double(rp[d]) * cr[size_t(d)];
                pi += double(rp[d]) * ci[size_t(d)];
            }
            if (s == 0) {
                t0 = pr;
                continue;
            }
            for (int d = 0; d < md; ++d) {
                qr += double(rm[d]) * cr[size_t(d)];
                qi += double(rm[d]) * ci[size_t(d)];
            }
            rest += std::hypot(pr + qr, pi - qi);
        }
        values_lo[size_t(j)] = t0 - rest;
        values_hi[size_t(j)] = t0 + rest;
    }
    envelope_bins(values_lo.data(), values_hi.data(), per_bin, bins, margin, lo, hi);
}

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
// The grid of M points x_e = -2 pi e / M is sampled one residue class
// e = Q p + r (p < P = M / Q) at a time: multiplying coefficient d by
// t_d = e^{-2 pi i d r / M} shifts the function so that the class is a
// P-point transform, and P = next_pow2(2 md) holds the harmonics |d| < md
// without aliasing. The scratch is O(md) however fine the grid (issue 6:
// the load-time allocation), and the Q small transforms cost less than one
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
        // A coarse grid proves most series; finer ones (tighter curvature
        // terms) are tried only where the coarse bound fails by its
        // curvature terms alone: a negative sample of G_0 refutes, and a
        // negative sample of B would stay negative on a finer grid.
        bool final = false;
        double lowest = double(-INFINITY);
        for (int per_order : {2, 4, 8, 32}) {
            lowest = bound(A, K, md, norm, per_order, final);
            if (lowest >= 0 || final)
                break;
        }
        return lowest;
    }

    // Prepares sampling on the grid of M points (a power of two >= 2 md) of
    // series with harmonics d < md; returns P, the samples per residue class.
    // A class's transform folds harmonic d into bin d mod P (the samples of
    // class r, at Q p + r, see only d mod P once the twist
    // e^{-2 pi i d r / M} is applied), so P need not reach 2 md: the scratch
    // is ~80 P bytes (issue 6: a 90 kB file of 172 orders spent 45 kB of its
    // load peak on a P of 512). A point costs md / P (twists) + log2 P
    // (transform), about the least at P ~ md / 2; below 64 P stays 2 md.
    size_t grid(size_t M, int md) {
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
    // Selects residue class r of the grid (and r + 1 for even_pair).
    void residue(size_t r) {
        twist(r, t_[0]);
        twist(r + 1, t_[1]);
    }
    // Samples of the last transform: entry p is grid point e = Q p + r.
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
            const size_t j = size_t(d) & (P - 1);  // folded, see grid()
            w_[j] += plus(ap[d] * dk, t[size_t(d)], false);
            w_[(P - j) & (P - 1)] += minus(am[d] * dk, t[size_t(d)], true);
        }
        fft_.forward_sized(w_.data(), P);
    }

private:
    // v = n zeros; a buffer that grows is freed first, so that the old and
    // the new one are not held together at the load's peak (issue 6).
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
            const size_t j = size_t(d) & (P - 1);  // folded, see grid()
            w_[j] += std::complex<double>(u.real() - v.imag(), u.imag() + v.real());
            w_[(P - j) & (P - 1)] += std::complex<double>(u.real() + v.imag(), v.real() - u.imag());
        }
        fft_.forward_sized(w_.data(), P);
    }

    double bound(const double *A, int K, int md, double norm, int per_order, bool &final) {
        const double *c0 = A + size_t(K) * size_t(md);
        const size_t M = next_pow2(size_t(std::max(16, per_order * md)));
        const size_t P = grid(M, md), Q = M / P;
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

// pair_envelope on an FFT grid, for long series (direct sampling costs md
// operations per sample): per_bin is rounded up to a power of two, so the
// samples are an FFT grid over the circle, taken class by class
// (SeriesMinimum) and folded into the bins as they come.
inline void pair_envelope_fft(const float *A, int K, int md, int bins, bool symmetric, float *lo,
                              float *hi, SeriesMinimum &grid) {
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
    const size_t P = grid.grid(M, md), Q = M / P;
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
            grid.residue(r);
            grid.even_pair(c0);
            const std::complex<double> *w = grid.samples();
            for (size_t p = 0; p < P; ++p) {
                fold(Q * p + r, w[p].real(), w[p].real());
                if (r + 1 < Q)
                    fold(Q * p + r + 1, w[p].imag(), w[p].imag());
            }
        }
    } else {
        std::vector<double> vlo(P), vhi(P);
        for (size_t r = 0; r < Q; ++r) {
            grid.residue(r);
            grid.even_transform(c0, 0, 0);
            for (size_t p = 0; p < P; ++p)
                vlo[p] = vhi[p] = grid.samples()[p].real();
            for (int s = 1; s <= K; ++s) {
                grid.odd_transform(a.data() + size_t(K + s) * size_t(md),
                                   a.data() + size_t(K - s) * size_t(md), 0);
                for (size_t p = 0; p < P; ++p) {
                    const double x = std::abs(grid.samples()[p]);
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

// The exact Bernstein form of the blend over one spline cell: with
// w_a(t) = sum_l bi[a][l] B_l(t) (weight_bernstein), the blend
// sum_ab w_a(t) w_b(u) S_ab is sum_lm B_l(t) B_m(u) Q_lm with
// Q_lm = sum_ab bi[a][l] bo[b][m] S_ab, one series of the stored layout. The
// B_l B_m are >= 0 and sum to 1, so min_lm min_phi Q_lm >= 0 proves the blend
// >= 0 on the whole cell; the sum over pairs is taken before the minimum, so
// neighbouring lobes cancel as they do in the blend (the per-bin envelopes of
// cell_lower_bound mix minima of some pairs with maxima of others). The
// corner control series are node pairs and the edge ones are shared by two
// cells, so their verdicts are cached.
template <typename Tab>
class CellProver {
public:
    // `minimum`: the scratch of the envelopes, shared (its transforms are
    // the largest buffers of a table's construction).
    CellProver(const Tab &table, int max_k, SeriesMinimum &minimum)
        : t_(table), n_(table.node_count()), nm_(max_k + 1), minimum_(minimum) {
        const size_t n = size_t(n_), ns = n - 1;
        for (int kind = 0; kind < 2; ++kind) {
            corner_[kind].init(n);
            edge_u_[kind].init(ns * 2);
            edge_t_[kind].init(n * 2);
        }
    }
    // h >= 0 on cell (ki, ko) for every phi_d (and phi_i), resp. the marginal;
    // bi, bo: the weight_bernstein of segments ki and ko.
    bool azimuth(int ki, int ko, const double (*bi)[4], const double (*bo)[4]) {
        bi_ = bi[0];
        bo_ = bo[0];
        return cell(ki, ko, kAzimuth);
    }
    bool marginal(int ki, int ko, const double (*bi)[4], const double (*bo)[4]) {
        bi_ = bi[0];
        bo_ = bo[0];
        if (cell(ki, ko, kMarginal))
            return true;
        // Control points can be negative where the marginal is not: halve
        // the cell in t and u (de Casteljau) and prove the quarters. Cheap:
        // the marginal has max_k + 1 coefficients.
        std::vector<double> net(size_t(16) * size_t(nm_));
        for (int l = 0; l < 4; ++l)
            for (int m = 0; m < 4; ++m)
                marginal_control(ki, ko, l, m, net.data() + size_t(l * 4 + m) * size_t(nm_));
        return prove_subdivided(net.data(), kSubdivisions);
    }

private:
    static constexpr int kSubdivisions = 4;

    // net: 16 control series (l * 4 + m) of nm_ coefficients.
    bool prove_subdivided(const double *net, int depth) {
        bool all = true;
        for (int lm = 0; lm < 16; ++lm) {
            if (minimum_(net + size_t(lm) * size_t(nm_), 0, nm_) >= 0)
                continue;
            all = false;
            const int l = lm / 4, m = lm % 4;
            if ((l == 0 || l == 3) && (m == 0 || m == 3))
                return false;  // a corner is the marginal itself there
        }
        if (all)
            return true;
        if (depth == 0)
            return false;
        // Halves of a cubic's control points p0..p3 at 1/2 (de Casteljau).
        auto split = [](const double p[4], double lo[4], double hi[4]) {
            const double p01 = 0.5 * (p[0] + p[1]), p12 = 0.5 * (p[1] + p[2]),
                         p23 = 0.5 * (p[2] + p[3]), a = 0.5 * (p01 + p12), b = 0.5 * (p12 + p23),
                         mid = 0.5 * (a + b);
            lo[0] = p[0], lo[1] = p01, lo[2] = a, lo[3] = mid;
            hi[0] = mid, hi[1] = b, hi[2] = p23, hi[3] = p[3];
        };
        const size_t L = size_t(nm_);
        std::vector<double> quarters(4 * 16 * L);
        for (size_t j = 0; j < L; ++j) {
            double t_half[2][4][4];  // [half in t][l][m]
            for (int m = 0; m < 4; ++m) {
                double p[4], lo[4], hi[4];
                for (int l = 0; l < 4; ++l)
                    p[l] = net[size_t(l * 4 + m) * L + j];
                split(p, lo, hi);
                for (int l = 0; l < 4; ++l) {
                    t_half[0][l][m] = lo[l];
                    t_half[1][l][m] = hi[l];
                }
            }
            for (int ht = 0; ht < 2; ++ht)
                for (int l = 0; l < 4; ++l) {
                    double lo[4], hi[4];
                    split(t_half[ht][l], lo, hi);
                    for (int m = 0; m < 4; ++m) {
                        quarters[(size_t(ht * 2 + 0) * 16 + size_t(l * 4) + size_t(m)) * L + j] =
                            lo[m];
                        quarters[(size_t(ht * 2 + 1) * 16 + size_t(l * 4) + size_t(m)) * L + j] =
                            hi[m];
                    }
                }
        }
        for (int q = 0; q < 4; ++q)
            if (!prove_subdivided(quarters.data() + size_t(q) * 16 * L, depth - 1))
                return false;
        return true;
    }

    // Control series Q_lm of the marginal on cell (ki, ko): nm_ coefficients
    // of the cosine series in 2 phi_i.
    void marginal_control(int ki, int ko, int l, int m, double *out) const {
        const double *bi = bi_, *bo = bo_;
        std::fill(out, out + nm_, 0.0);
        for (int a = 0; a < 4; ++a)
            for (int b = 0; b < 4; ++b) {
                const int i = ki - 1 + a, o = ko - 1 + b;
                const double w = bi[a * 4 + l] * bo[b * 4 + m];
                if (i < 0 || i >= n_ || o < 0 || o >= n_ || w == 0)
                    continue;
                const float *mg = t_.marginal(i, o);
                for (int j = 0; j < nm_; ++j)
                    out[j] += w * double(mg[j]);
            }
    }
    enum : uint8_t { kUnknown = 0, kProved = 1, kRefuted = 2 };
    enum { kAzimuth = 0, kMarginal = 1 };

    bool cell(int ki, int ko, int kind) {
        // Corners, then edges, then the interior: the cheap cached verdicts first.
        static const int order[16][2] = {{0, 0}, {0, 3}, {3, 0}, {3, 3}, {0, 1}, {0, 2},
                                         {3, 1}, {3, 2}, {1, 0}, {2, 0}, {1, 3}, {2, 3},
                                         {1, 1}, {1, 2}, {2, 1}, {2, 2}};
        for (const auto &lm : order) {
            const int l = lm[0], m = lm[1];
            const bool end_l = l == 0 || l == 3, end_m = m == 0 || m == 3;
            uint8_t *cache = nullptr;
            if (end_l && end_m)
                cache = corner_[kind].row(ki + l / 3) + ko + m / 3;
            else if (end_l)
                cache = edge_u_[kind].row(ki + l / 3) + size_t(ko) * 2 + (m - 1);
            else if (end_m)
                cache = edge_t_[kind].row(ki) + size_t(ko + m / 3) * 2 + (l - 1);
            uint8_t verdict = cache ? *cache : uint8_t(kUnknown);
            if (verdict == kUnknown) {
                verdict = control_series_min(ki, ko, l, m, kind) >= 0 ? kProved : kRefuted;
                if (cache)
                    *cache = verdict;
            }
            if (verdict == kRefuted)
                return false;
        }
        return true;
    }

    // Lower bound of min Q_lm over phi (and phi_i) on cell (ki, ko).
    double control_series_min(int ki, int ko, int l, int m, int kind) {
        const double *bi = bi_, *bo = bo_;
        double wt[4][4];
        int K = 0, md = 0;
        for (int a = 0; a < 4; ++a)
            for (int b = 0; b < 4; ++b) {
                const int i = ki - 1 + a, o = ko - 1 + b;
                wt[a][b] = 0;
                if (i < 0 || i >= n_ || o < 0 || o >= n_)
                    continue;
                const auto &p = t_.pair(i, o);
                wt[a][b] = bi[a * 4 + l] * bo[b * 4 + m];
                if (p.ms == 0 || wt[a][b] == 0)
                    continue;
                K = std::max(K, int(p.ms / 2));
                md = std::max(md, int(p.md));
            }
        if (kind == kMarginal) {
            q_.resize(size_t(nm_));
            marginal_control(ki, ko, l, m, q_.data());
            return minimum_(q_.data(), 0, nm_);  // cosine series in 2 phi_i
        }
        if (md == 0)
            return 0;
        q_.assign(size_t(2 * K + 1) * size_t(md), 0.0);
        for (int a = 0; a < 4; ++a)
            for (int b = 0; b < 4; ++b) {
                const int i = ki - 1 + a, o = ko - 1 + b;
                if (i < 0 || i >= n_ || o < 0 || o >= n_ || wt[a][b] == 0)
                    continue;
                const auto &p = t_.pair(i, o);
                const int pk = int(p.ms / 2), pmd = int(p.md);
                const float *c = t_.pair_coeffs(p, pair_scratch_);
                for (int s = -pk; s <= pk; ++s) {
                    double *row = q_.data() + size_t(K + s) * size_t(md);
                    const float *src = c + size_t(pk + s) * size_t(pmd);
                    for (int d = 0; d < pmd; ++d)
                        row[d] += wt[a][b] * double(src[d]);
                }
            }
        return minimum_(q_.data(), K, md);
    }

    const Tab &t_;
    const double *bi_ = nullptr, *bo_ = nullptr;  // the cell's weights (row-major 4 x 4)
    int n_, nm_;
    // Verdicts of control series shared between cells, by mu_i row (node
    // row for corners and u-edges, segment row for t-edges). Cells are
    // proved row after row, so two rows are live at a time: O(n) scratch
    // instead of O(n^2) (issue 6: load-time allocation).
    class RowCache {
    public:
        void init(size_t width) {
            width_ = width;
            v_.assign(2 * width, kUnknown);
        }
        uint8_t *row(int r) {
            const int slot = r & 1;
            if (tag_[slot] != r) {
                std::fill(v_.begin() + std::ptrdiff_t(size_t(slot) * width_),
                          v_.begin() + std::ptrdiff_t(size_t(slot + 1) * width_),
                          uint8_t(kUnknown));
                tag_[slot] = r;
            }
            return v_.data() + size_t(slot) * width_;
        }

    private:
        std::vector<uint8_t> v_;
        size_t width_ = 0;
        int tag_[2] = {-1, -1};
    };
    RowCache corner_[2], edge_u_[2], edge_t_[2];
    std::vector<double> q_;
    std::vector<float> pair_scratch_;  // a binary16 pair decoded (TableData::pair_coeffs)
    SeriesMinimum &minimum_;
};

}  // namespace detail

namespace detail {

// Envelope bins of a pair whose highest harmonic in phi_d is md: about 2
// per period (see pair_envelope), a power of two from `span` (1 bin per pi)
// up to the common count.
inline int pair_envelope_bins(int md, int common, int span) noexcept {
    int b = span;
    while (b < common && b < 2 * span * md)
        b *= 2;
    return b;
}

// Bytes of the envelope block of a pair of md columns.
inline size_t pair_block_bytes(int md, int common, bool symmetric) noexcept {
    return RingingData::block_bytes(pair_envelope_bins(md, common, symmetric ? 1 : 2));
}

// Writes the envelope block of pair p (RingingData, pb of the common `bins`)
// at out. `elo`, `ehi`, `scratch`, `grid`: the caller's scratch.
template <typename Tab, typename Pair>
inline void envelope_block(const Tab &table, const Pair &p, int bins, bool symmetric, int8_t *out,
                           std::vector<float> &elo, std::vector<float> &ehi,
                           std::vector<float> &scratch, SeriesMinimum &grid) {
    const int span = symmetric ? 1 : 2;
    const int pb = pair_envelope_bins(int(p.md), bins, span);
    elo.resize(size_t(bins));
    ehi.resize(size_t(bins));
    const float *c = table.pair_coeffs(p, scratch);
    if (p.md >= 32)
        pair_envelope_fft(c, int(p.ms / 2), int(p.md), pb, symmetric, elo.data(), ehi.data(), grid);
    else
        pair_envelope(c, int(p.ms / 2), int(p.md), pb, symmetric, elo.data(), ehi.data());
    int shift = 0;
    while ((bins >> shift) > pb)
        ++shift;
    quantize_envelope(elo.data(), ehi.data(), pb, shift, out);
}

// Bytes of the envelope blocks of the non-empty slots keep(k) holds, at the
// common bin count `common`.
template <typename Tab, typename Keep>
inline size_t envelope_bytes(const Tab &table, int common, bool symmetric, const Keep &keep) {
    size_t e = 0;
    for (size_t k = 0; k < table.slot_count(); ++k)
        if (table.pair_at(k).ms != 0 && keep(k))
            e += pair_block_bytes(int(table.pair_at(k).md), common, symmetric);
    return e;
}
inline bool every_slot(size_t) noexcept { return true; }

// The common bin count: the largest that keeps the envelopes of all
// non-empty pairs within kEnvelopeBudget of the coefficients' bytes (at
// least one bin); fewer bins only loosen the floor, the density stays
// exact. The budget counts 4 bytes of offset per pair (the offsets take
// about 2: the spare keeps the bin counts, and so the floors, that tables
// had with 32-bit offsets).
template <typename Tab>
inline int envelope_bins(const Tab &table, bool symmetric) {
    const int span = symmetric ? 1 : 2;
    const size_t npairs = table.slot_count();
    auto entries = [&](int common) {
        return envelope_bytes(table, common, symmetric, every_slot);
    };
    const double budget = kEnvelopeBudget * double(table.data().coeff_bytes());
    int bins = span * kEnvelopeBinsPerPi;
    while (bins > span && double(entries(bins) + npairs * sizeof(uint32_t)) > budget)
        bins /= 2;
    return bins;
}

// A RingingData with its symmetry and common bin count only.
template <typename Tab>
inline RingingData ringing_layout(const Tab &table, int max_k) {
    RingingData r;
    r.symmetric = max_k == 0;
    r.bins = envelope_bins(table, r.symmetric);
    return r;
}

// Stores the envelopes of the slots keep(k) holds (non-empty pairs only) in
// r.env, env_at, env_base; none at all leaves the three empty.
template <typename Tab, typename Keep>
inline void store_envelopes(const Tab &table, RingingData &r, const Keep &keep) {
    const size_t npairs = table.slot_count();
    constexpr size_t G = RingingData::kGroup;
    const size_t total = envelope_bytes(table, r.bins, r.symmetric, keep);
    r.env_at.clear();
    r.env_base.clear();
    r.env.clear();
    if (total == 0)
        return;
    // 32-bit group offsets: 7 bytes per pair at least, so only a table of
    // over 600 million stored pairs (7 GB of pair entries) could overflow.
    if (total >= 0xffffffffu)
        FBSDF_THROW Error("fbsdf: sampling envelopes exceed 4 GiB");
    r.env_at.assign(npairs, RingingData::kNoEnvelope);
    r.env_base.assign((npairs + G - 1) / G, 0);
    r.env.assign(total, 0);
    SeriesMinimum grid;
    std::vector<float> elo, ehi, scratch;
    size_t at = 0;
    for (size_t k = 0; k < npairs; ++k) {
        if (k % G == 0)
            r.env_base[k / G] = uint32_t(at);
        const auto &p = table.pair_at(k);
        if (p.ms == 0 || !keep(k))
            continue;
        r.env_at[k] = uint16_t(at - r.env_base[k / G]);
        envelope_block(table, p, r.bins, r.symmetric, r.env.data() + at, elo, ehi, scratch, grid);
        at += pair_block_bytes(int(p.md), r.bins, r.symmetric);
    }
}

}  // namespace detail

// The envelopes of every non-empty pair of a table (bins, symmetric, env_at,
// env_base, env of RingingData; no certificates), by the table's pair slots.
// `Tab` is Table (templated so this header need not include table.hpp).
template <typename Tab>
inline RingingData ringing_envelopes(const Tab &table, int max_k) {
    RingingData r = detail::ringing_layout(table, max_k);
    detail::store_envelopes(table, r, detail::every_slot);
    return r;
}

namespace detail {

// The envelopes of four rows of pairs, for the cells of one row: cell row
// ki blends pair rows ki - 1 .. ki + 2, so each row's envelopes are made
// once, and the table's are never all held at once (issue 6: they weighed
// as much as a few-order table's coefficients at the peak of its load).
template <typename Tab>
class EnvelopeWindow {
public:
    EnvelopeWindow(const Tab &table, int bins, bool symmetric, SeriesMinimum &grid)
        : t_(table), bins_(bins), symmetric_(symmetric), grid_(grid) {}
    // Holds rows ki - 1 .. ki + 2 (those that exist).
    void rows_for(int ki) {
        for (int i = std::max(0, ki - 1); i <= std::min(t_.node_count() - 1, ki + 2); ++i)
            load(i);
    }
    void bounds(int i, int o, int bin, double &lo, double &hi) const noexcept {
        lo = hi = 0;
        const Row &w = rows_[i & 3];
        const auto &rs = t_.row_slots(i);
        if (o < rs.lo || o > rs.hi || w.at[size_t(o - rs.lo)] == kNone)
            return;
        RingingData::block_bounds(w.env.data() + w.at[size_t(o - rs.lo)], bins_, bin, lo, hi);
    }

private:
    static constexpr uint32_t kNone = 0xffffffffu;
    struct Row {
        int row = -1;
        std::vector<int8_t> env;
        std::vector<uint32_t> at;  // per slot of the row: its block, or kNone
    };
    void load(int i) {
        Row &w = rows_[i & 3];
        if (w.row == i)
            return;
        w.row = i;
        const auto &rs = t_.row_slots(i);
        w.at.assign(size_t(rs.hi - rs.lo) + 1, kNone);
        size_t total = 0;
        for (int o = rs.lo; o <= rs.hi; ++o) {
            const auto &p = t_.pair_at(size_t(rs.base) + size_t(o - rs.lo));
            if (p.ms == 0)
                continue;
            w.at[size_t(o - rs.lo)] = uint32_t(total);
            total += pair_block_bytes(int(p.md), bins_, symmetric_);
        }
        w.env.resize(total);
        for (int o = rs.lo; o <= rs.hi; ++o)
            if (w.at[size_t(o - rs.lo)] != kNone)
                envelope_block(t_, t_.pair_at(size_t(rs.base) + size_t(o - rs.lo)), bins_,
                               symmetric_, w.env.data() + w.at[size_t(o - rs.lo)], elo_, ehi_,
                               scratch_, grid_);
    }
    const Tab &t_;
    int bins_;
    bool symmetric_;
    SeriesMinimum &grid_;
    Row rows_[4];
    std::vector<float> elo_, ehi_, scratch_;
};

// The envelopes prove_cells reads, from r's store when it holds every
// pair's (build_ringing_data: made once, no window).
template <typename Tab>
class StoredEnvelopes {
public:
    StoredEnvelopes(const Tab &table, const RingingData &r) : t_(table), r_(r) {}
    void rows_for(int) const noexcept {}
    void bounds(int i, int o, int bin, double &lo, double &hi) const noexcept {
        const auto &rs = t_.row_slots(i);
        if (o < rs.lo || o > rs.hi) {
            lo = hi = 0;
            return;
        }
        r_.envelope_bounds(size_t(rs.base) + size_t(o - rs.lo), bin, lo, hi);
    }

private:
    const Tab &t_;
    const RingingData &r_;
};

// The cell certificates of RingingData (r.bins and r.symmetric set), with
// the pairs' envelopes from `window` (EnvelopeWindow or StoredEnvelopes).
template <typename Tab, typename Window>
inline void prove_cells(const Tab &table, int max_k, RingingData &r, SeriesMinimum &grid,
                        Window &window) {
    const int n = table.node_count(), ns = n - 1, nm = max_k + 1;
    const float *nodes = table.nodes();
    r.azimuth_ok.assign(size_t(ns), size_t(ns));
    r.marginal_ok.assign(size_t(ns), size_t(ns));
    r.marginal_row_ok.assign(size_t(ns), 0);
    CellProver<Tab> prover(table, max_k, grid);
    r.all_marginal_ok = true;
    // (Node counts are at most 65536, Table::from_data: ko fits 16 bits.)
    r.unproved_at.assign(size_t(ns) + 1, 0);
    r.unproved_ko.clear();
    for (int ki = 0; ki < ns; ++ki) {
        r.unproved_at[size_t(ki)] = uint32_t(r.unproved_ko.size());
        bool row_ok = true;
        double bi[4][4], bo[4][4];
        weight_bernstein(nodes, n, ki, bi);
        window.rows_for(ki);
        for (int ko = 0; ko < ns; ++ko) {
            if (nodes[ki + 1] == nodes[ki] || nodes[ko + 1] == nodes[ko]) {
                // Zero-width segments are never interpolated on.
                r.azimuth_ok.set(ki, ko, true);
                r.marginal_ok.set(ki, ko, true);
                continue;
            }
            weight_bernstein(nodes, n, ko, bo);
            double lo[4][4], hi[4][4];
            neighbour_bounds(ki, ko, n, lo, hi, [&](int i, int o, double &l, double &h) {
                marginal_bounds(table.marginal(i, o), nm, l, h);
            });
            // The envelope bound first (cheap); for an isotropic table it is
            // already the Bernstein bound of the (constant) marginal, which
            // the prover then refines by subdivision.
            bool m_ok = cell_lower_bound(bi, bo, lo, hi) >= 0;
            if (!m_ok)
                m_ok = prover.marginal(ki, ko, bi, bo);
            r.marginal_ok.set(ki, ko, m_ok);
            if (!m_ok)
                r.unproved_ko.push_back(uint16_t(ko));
            row_ok = row_ok && m_ok;
            bool a_ok = true;
            for (int bin = 0; bin < r.bins && a_ok; ++bin) {
                neighbour_bounds(ki, ko, n, lo, hi, [&](int i, int o, double &l, double &h) {
                    window.bounds(i, o, bin, l, h);
                });
                a_ok = cell_lower_bound(bi, bo, lo, hi) >= 0;
            }
            if (!a_ok)
                a_ok = prover.azimuth(ki, ko, bi, bo);
            r.azimuth_ok.set(ki, ko, a_ok);
        }
        r.marginal_row_ok[size_t(ki)] = row_ok;
        r.all_marginal_ok = r.all_marginal_ok && row_ok;
    }
    r.unproved_at[size_t(ns)] = uint32_t(r.unproved_ko.size());
}

// Which slots' envelopes a query reads. The floor is built only on cells
// not proved (azimuth_ok), from the 16 pairs they blend (bsdf.hpp), so the
// envelope of pair (i, o) is read only if a cell (ki, ko) with ki in
// [i - 2, i + 1], ko in [o - 2, o + 1] is not proved: tables of a few orders
// per pair whose cells are proved keep none (their envelopes, 7 bytes a
// pair, weighed as much as their coefficients, issue 6).
template <typename Tab>
inline std::vector<uint8_t> read_envelopes(const Tab &table, const RingingData &r) {
    const int n = table.node_count(), ns = n - 1;
    // Slot k's (i, o): slots run row by row, row i holding o in [lo, hi].
    std::vector<uint8_t> read(table.slot_count(), 0);
    for (int i = 0, k = 0; i < n; ++i) {
        const auto &rs = table.row_slots(i);
        for (int o = rs.lo; o <= rs.hi; ++o, ++k) {
            bool any = false;
            for (int ki = std::max(0, i - 2); ki <= std::min(ns - 1, i + 1) && !any; ++ki)
                for (int ko = std::max(0, o - 2); ko <= std::min(ns - 1, o + 1) && !any; ++ko)
                    any = !r.azimuth_ok.cell(ki, ko);
            read[size_t(k)] = any;
        }
    }
    return read;
}

// Drops from r's store the envelopes of the slots keep(k) does not hold:
// the blocks move down in place, in slot order, so the store is the one
// store_envelopes(table, r, keep) makes, byte for byte.
template <typename Tab, typename Keep>
inline void keep_envelopes(const Tab &table, RingingData &r, const Keep &keep) {
    constexpr size_t G = RingingData::kGroup;
    const size_t npairs = r.env_at.size();
    size_t at = 0, old_base = 0;
    for (size_t k = 0; k < npairs; ++k) {
        if (k % G == 0) {
            old_base = r.env_base[k / G];
            r.env_base[k / G] = uint32_t(at);
        }
        if (r.env_at[k] == RingingData::kNoEnvelope)
            continue;
        const size_t from = old_base + r.env_at[k];
        if (!keep(k)) {
            r.env_at[k] = RingingData::kNoEnvelope;
            continue;
        }
        const size_t bytes = pair_block_bytes(int(table.pair_at(k).md), r.bins, r.symmetric);
        std::memmove(r.env.data() + at, r.env.data() + from, bytes);
        r.env_at[k] = uint16_t(at - r.env_base[k / G]);
        at += bytes;
    }
    if (at == 0) {
        std::vector<uint16_t>().swap(r.env_at);
        std::vector<uint32_t>().swap(r.env_base);
        std::vector<int8_t>().swap(r.env);
        return;
    }
    r.env.resize(at);
    r.env.shrink_to_fit();
}

// How build_ringing_data holds the envelopes while it proves the cells.
enum class EnvelopePass {
    automatic,
    window,  // four pair rows at a time, then the read ones made again
    stored   // every pair's made once and kept, then the unread dropped
};

}  // namespace detail

// Builds the envelopes and cell certificates of a table. `Tab` is Table
// (templated so this header need not include table.hpp): its pair slots,
// pair(i, o), marginal(i, o) (max_k + 1 coefficients) and pair_coeffs.
// Both passes give the same data. The window holds only four rows, but
// makes the envelopes a query reads twice: two thirds of the load of a
// table of 2560 orders. Where every pair's envelopes weigh at most 15 % of
// the coefficients (long series: coated and aniso gold, specular
// conductors), they are kept through the proofs and made once; the load
// peak grows by that share (issue 6's 1.5 x holds).
template <typename Tab>
inline RingingData build_ringing_data(
    const Tab &table, int max_k,
    detail::EnvelopePass pass = detail::EnvelopePass::automatic) {
    using detail::EnvelopePass;
    RingingData r = detail::ringing_layout(table, max_k);
    if (pass == EnvelopePass::automatic) {
        const size_t all = detail::envelope_bytes(table, r.bins, r.symmetric, detail::every_slot);
        pass = double(all) <= kStoredEnvelopeShare * double(table.data().coeff_bytes())
                   ? EnvelopePass::stored
                   : EnvelopePass::window;
    }
    // (Each pass's scratch is freed before the next allocates its own.)
    if (pass == EnvelopePass::stored) {
        detail::store_envelopes(table, r, detail::every_slot);
        {
            detail::SeriesMinimum grid;
            detail::StoredEnvelopes<Tab> stored(table, r);
            detail::prove_cells(table, max_k, r, grid, stored);
        }
        const std::vector<uint8_t> read = detail::read_envelopes(table, r);
        detail::keep_envelopes(table, r, [&](size_t k) { return read[k] != 0; });
    } else {
        {
            detail::SeriesMinimum grid;
            detail::EnvelopeWindow<Tab> window(table, r.bins, r.symmetric, grid);
            detail::prove_cells(table, max_k, r, grid, window);
        }
        const std::vector<uint8_t> read = detail::read_envelopes(table, r);
        detail::store_envelopes(table, r, [&](size_t k) { return read[k] != 0; });
    }
    return r;
}

}  // namespace fbsdf
FBSDF_NO_CONTRACT_END
