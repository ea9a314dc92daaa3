#pragma once

// An optional tabulated sampling density (docs/sampling.md, "The grid
// sampler"): sample() and pdf() of a BSDF made
// with a SamplingGrid draw from and report this density instead of the
// two-step Fourier density. Both still describe one density exactly (pdf()
// is the density sample() draws from), and eval() is unchanged; the density
// only approximates F+ / rho+, so the weights eval / pdf vary a little more.
//
// Per incident node i the density of outgoing directions is piecewise
// constant on bins of (mu_o, phi_d): each mu_o spline segment split into
// `mu_bins` equal parts, phi_d in [0, pi] into B equal parts mirrored onto
// (pi, 2 pi) (an isotropic series is even), B a power of two from the
// longest series of the segment's pairs. A bin's height is the Simpson mean
// of the luminance F+ = max(0, F) over 3 x 3 points of the bin, the series
// summed on the phi grid by one FFT per pair (blended at the mu_o points
// afterwards: the transform is linear). Between incident nodes
// the density is the mixture (1 - t) p_i + t p_{i+1} (t linear in mu_i on
// the segment), which follows the Catmull-Rom blend of eval to first order,
// and a uniform-sphere lobe of weight eps (GridOptions::defensive) keeps
// every direction with F+ > 0 reachable where the bins miss it:
//   p(wo) = (1 - eps) ((1 - t) p_i + t p_{i+1}) + eps / (4 pi).
// pdf() is then a few table reads and a polynomial atan, independent of the
// orders.
//
// Anisotropic tables add a phi_i dimension: a component per (incident node
// i, phi_i node q), phi_i = q pi / P (F is pi-periodic in phi_i,
// docs/representation.md section 1: b[p, .] is zero for odd p), each a density over mu_o bins and
// B bins of phi_d over the whole [0, 2 pi) (no mirror: such a series is not
// even in phi_d). The mixture is bilinear in (mu_i, phi_i) over the four
// components around the incident direction. At fixed phi_i the series is
//   F(phi_d) = Re sum_m C_m exp(i m phi_d),  C_m = sum_{s + d = m} A[s, d] exp(2 i s phi_i)
// (s phi_s + d phi_d = 2 s phi_i + (s + d) phi_d), summed by one FFT per
// pair as in the isotropic case.
//
// Immutable after construction; the queries only read it (thread-safe). It
// keeps no pointer to the table, but must be built from the table the BSDF
// views.

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <vector>

#include "detail/math/fft.hpp"
#include "detail/math/fourier.hpp"
#include "detail/math/spline.hpp"
#include "table.hpp"

FBSDF_NO_CONTRACT_BEGIN
namespace fbsdf {

// Limits of what a grid holds (SamplingGrid::build leaves it empty beyond):
// the build sums about 5 series per cell, so 2^21 cells (about 1000 nodes)
// bound it to seconds; real tables have a few hundred nodes at most.
constexpr size_t kMaxGridCells = size_t(1) << 21;
constexpr size_t kMaxGridBins = size_t(1) << 27;  // offsets << 4 fit 32 bits

struct GridOptions {
    int mu_bins = 2;        // bins per mu_o spline segment (1 .. 16)
    // B per pi of phi_d: next_pow2(bins_per_order x the longest series of
    // the bin's pairs), clamped to [min_phi_bins, max_phi_bins] (powers of two).
    double bins_per_order = 2.0;
    int min_phi_bins = 16;
    int max_phi_bins = 1024;
    // Weight of the uniform-sphere lobe, in (0, 1): where the bins miss a
    // direction with F+ > 0 its weight is at most F+ 4 pi / eps; each unit
    // of it costs about eps of relative variance (albedo^2 eps).
    double defensive = 1e-3;
    // Anisotropic tables: phi_i nodes over [0, pi), 0 for next_pow2(4 K)
    // clamped to [8, 64] (K the table's largest order in phi_s); else 1 .. 256.
    int phi_i_nodes = 0;
};

class SamplingGrid {
public:
    SamplingGrid() = default;  // empty: the queries use the Fourier density
    explicit SamplingGrid(const Table &t, const GridOptions &o = GridOptions()) { build(t, o); }

    bool empty() const noexcept { return n_ == 0; }
    double defensive() const noexcept { return eps_; }
    int node_count() const noexcept { return n_; }
    int mu_bins() const noexcept { return S_; }
    // phi_i nodes: 1 for an isotropic table.
    int phi_i_nodes() const noexcept { return P_; }
    // Whether the phi_d bins cover [0, 2 pi) (anisotropic table) or [0, pi],
    // mirrored onto (pi, 2 pi) (isotropic).
    bool full_circle() const noexcept { return aniso_; }
    // The component of incident node i and phi_i node q (i for an isotropic
    // table): what the accessors below take as c.
    int component(int i, int q = 0) const noexcept { return i * P_ + q; }
    // Bins of mu_o: (n - 1) * mu_bins, bin jb = segment * mu_bins + part.
    int outgoing_bins() const noexcept { return (n_ - 1) * S_; }
    // Whether component c has a density (its F+ is not zero everywhere).
    bool node_ok(int c) const noexcept { return ok_[size_t(c)] != 0; }
    // Cumulative mass of component c over the mu_o bins: outgoing_bins() + 1
    // floats from 0 to 1.
    const float *marginal(int c) const noexcept {
        return marg_.data() + size_t(c) * size_t(outgoing_bins() + 1);
    }
    // Where to start looking for u in marginal(c): entry k of the
    // kMarginalGuide entries is the last mu_o bin jb with marginal(c)[jb] <=
    // k / kMarginalGuide, so the bin of u lies between entries floor(u G) and
    // floor(u G) + 1 (nb - 1 after the last): a bucket of about 1 / G of the
    // mass, a few bins where the density is high.
    static constexpr int kMarginalGuide = 64;
    const uint32_t *marginal_guide(int c) const noexcept {
        return guide_.data() + size_t(c) * size_t(kMarginalGuide);
    }
    // Component c's phi_d bins of mu_o bin jb: log2 B (0 where the bin has
    // no mass) and the cumulative masses before each bin in units of
    // 1 / kPhiCdfUnit, P[0 .. B-1] from P[0] = 0 (P[B] = kPhiCdfUnit is not
    // stored). 16 bits: half the memory of floats, and the queries use the
    // rounded masses, so sample() still draws exactly the density pdf() gives.
    static constexpr double kPhiCdfUnit = 65535.0;
    int phi_bits(int c, int jb) const noexcept { return row_bits(row(c, jb)); }
    const uint16_t *phi_cdf(int c, int jb) const noexcept { return row_cdf(row(c, jb)); }
    // The same from one read: the row's offset << 4 | log2 B.
    uint32_t row(int c, int jb) const noexcept { return rows_[cell(c, jb)]; }
    static int row_bits(uint32_t row) noexcept { return int(row & 15u); }
    const uint16_t *row_cdf(uint32_t row) const noexcept { return cdf_.data() + (row >> 4); }
    // S / width of the mu_o bin's segment (0 for a zero-width segment).
    double inv_bin_width(int jb) const noexcept { return inv_dmu_[size_t(jb)]; }
    double bin_lower(int jb) const noexcept { return lo_[size_t(jb)]; }

    size_t memory_bytes() const noexcept {
        return ok_.size() + marg_.size() * sizeof(float) + guide_.size() * 4 + rows_.size() * 4 +
               cdf_.size() * sizeof(uint16_t) + inv_dmu_.size() * 8 + lo_.size() * 8;
    }

private:
    size_t cell(int c, int jb) const noexcept {
        return size_t(c) * size_t(outgoing_bins()) + size_t(jb);
    }
    void build(const Table &t, const GridOptions &o);

    int n_ = 0, S_ = 1, P_ = 1;
    bool aniso_ = false;
    double eps_ = 1e-3;
    std::vector<uint8_t> ok_;       // per component
    std::vector<float> marg_;       // per component: outgoing_bins() + 1
    std::vector<uint32_t> guide_;   // per component: kMarginalGuide
    std::vector<uint32_t> rows_;    // per (component, mu_o bin): offset into cdf_ << 4 | log2 B
                                    // (log2 B = 0: no mass)
    std::vector<uint16_t> cdf_;
    std::vector<double> inv_dmu_, lo_;  // per mu_o bin
};

inline void SamplingGrid::build(const Table &t, const GridOptions &o) {
    if (t.node_count() < 2)
        return;
    const bool aniso = t.anisotropic();
    const int n = t.node_count(), S = std::min(16, std::max(1, o.mu_bins));
    const int K = aniso ? t.max_order_s() : 0;
    const int P = !aniso ? 1
                  : o.phi_i_nodes > 0
                      ? std::min(256, o.phi_i_nodes)
                      : int(std::min<size_t>(64, std::max<size_t>(8, next_pow2(size_t(4 * K)))));
    // B >= 2: log2 B = 0 marks a bin without mass. Bins per pi: an
    // anisotropic row holds twice as many, over 2 pi.
    const int bmin = int(next_pow2(size_t(std::max(2, std::min(4096, o.min_phi_bins)))));
    const int bmax =
        std::max(bmin, int(next_pow2(size_t(std::max(1, std::min(4096, o.max_phi_bins))))));
    const int circle = aniso ? 2 : 1, row_max = circle * bmax;
    const float *nd = t.nodes();
    const int nb = (n - 1) * S;
    // A grid of more than kMaxGridCells (component, mu_o bin) cells or
    // kMaxGridBins bins stays empty (hostile node counts).
    if (double(n) * P * nb > double(kMaxGridCells))
        return;
    n_ = n;
    S_ = S;
    P_ = P;
    aniso_ = aniso;
    eps_ = o.defensive > 1e-9 && o.defensive < 1.0 ? o.defensive : 1e-3;
    const size_t comps = size_t(n) * size_t(P);
    ok_.assign(comps, 0);
    marg_.assign(comps * size_t(nb + 1), 0.0f);
    guide_.assign(comps * size_t(kMarginalGuide), 0);
    rows_.assign(comps * size_t(nb), 0);
    inv_dmu_.assign(size_t(nb), 0.0);
    lo_.assign(size_t(nb), 0.0);
    for (int j = 0; j + 1 < n; ++j) {
        const double w = double(nd[j + 1]) - double(nd[j]);
        for (int s = 0; s < S; ++s) {
            lo_[size_t(j * S + s)] = double(nd[j]) + w * s / S;
            inv_dmu_[size_t(j * S + s)] = w > 0 ? S / w : 0.0;
        }
    }
    // An isotropic row of B bins over [0, pi] takes F at 2B + 1 points
    // m pi / 2B, the values of an FFT of size N = 4B; an anisotropic row of
    // B bins over [0, 2 pi) at 2B + 1 points m pi / B (the last the first
    // again), N = 2B. Both at most 4 bmax. F at a mu_o point is the
    // Catmull-Rom blend of its segment's four pairs, and the transform is
    // linear: each pair's series is transformed once per component, at the
    // largest N of the segments that use it (the powers of two below it
    // take every (N' / N)-th value), and the segments blend the four pairs'
    // values, instead of one transform per mu_o point.
    const size_t stride = size_t(2 * row_max + 1), nmax = size_t(4 * bmax);
    const FFT fft(nmax);
    std::vector<std::complex<double>> x(nmax), cm;
    std::vector<std::complex<double>> rot(size_t(K + 1));
    std::vector<double> val(size_t(2 * S + 1) * stride), mass(size_t(S * row_max));
    std::vector<double> cum(size_t(nb + 1));
    std::vector<float> scratch;
    // Per segment j of the incident node: its row's B and N (0: no row).
    std::vector<int> seg_b(size_t(n - 1)), seg_n(size_t(n - 1));
    // The transforms of pairs j - 1 .. j + 2 (slot o % 4): Re of the pair's
    // series at N points, N = slot_n (0: a pair without coefficients).
    std::vector<double> re(4 * nmax);
    int slot_pair[4], slot_n[4];
    for (int i = 0; i < n; ++i) {
        for (int j = 0; j + 1 < n; ++j) {
            // The longest series: orders m = s + d in [-K, K + md - 1].
            int md = 0, order = 0;
            for (int c = j - 1; c <= j + 2; ++c)
                if (c >= 0 && c < n) {
                    const TableData::Pair &p = t.pair(i, c);
                    md = std::max(md, int(p.md));
                    if (p.md > 0)
                        order = std::max(order, int(p.ms / 2) + int(p.md));
                }
            const double want = std::min(4096.0, std::max(1.0, order * o.bins_per_order));
            const int B = circle * std::min(bmax, std::max(bmin, int(next_pow2(size_t(want)))));
            seg_b[size_t(j)] = B;
            seg_n[size_t(j)] = md > 0 && double(nd[j + 1]) - double(nd[j]) > 0
                                   ? (aniso ? 2 * B : 4 * B)
                                   : 0;
        }
        for (int q = 0; q < P; ++q) {
            const int comp = i * P + q;
            // exp(2 i s phi_i) at phi_i = q pi / P, by rotation (no trig per s).
            const std::complex<double> r1 = std::polar(1.0, 2.0 * kPi * q / P);
            for (int k = 0; k <= K; ++k)
                rot[size_t(k)] = k ? rot[size_t(k - 1)] * r1 : std::complex<double>(1.0, 0.0);
            for (int c = 0; c < 4; ++c)
                slot_pair[c] = -1;
            // Pair (i, oo)'s transform into its slot, at the largest N of
            // segments oo - 2 .. oo + 1.
            auto transform = [&](int oo) {
                const int sl = oo & 3;
                slot_pair[sl] = oo;
                slot_n[sl] = 0;
                const TableData::Pair &p = t.pair(i, oo);
                int N = 0;
                for (int j = std::max(0, oo - 2); j <= std::min(n - 2, oo + 1); ++j)
                    N = std::max(N, seg_n[size_t(j)]);
                if (p.md == 0 || N == 0)
                    return;
                slot_n[sl] = N;
                const float *a = t.pair_coeffs(p, scratch);
                // C_m = sum A[s, d] exp(2 i s phi_i), m = s + d (channel 0,
                // rows s = -Kp .. Kp). (An isotropic table is the case K = 0:
                // C_m = A[0, m].)
                const int Kp = int(p.ms / 2);
                cm.assign(size_t(2 * K + p.md), 0.0);
                for (int s2 = -Kp; s2 <= Kp; ++s2) {
                    const std::complex<double> e =
                        s2 >= 0 ? rot[size_t(s2)] : std::conj(rot[size_t(-s2)]);
                    const float *row = a + size_t(s2 + Kp) * p.md;
                    for (int d = 0; d < p.md; ++d)
                        cm[size_t(s2 + d + K)] += double(row[d]) * e;
                }
                // Folded modulo N (exact values at the N points). The FFT's
                // kernel is exp(-i ...): conj(C_m) gives Re sum C_m
                // exp(i m phi) at phi = 2 pi k / N.
                std::fill(x.begin(), x.begin() + std::ptrdiff_t(N), 0.0);
                const std::ptrdiff_t NN = std::ptrdiff_t(N);
                for (int mm = -K; mm < K + int(p.md); ++mm)
                    x[size_t(((mm % NN) + NN) % NN)] += std::conj(cm[size_t(mm + K)]);
                fft.forward_sized(x.data(), size_t(N));
                double *r = re.data() + size_t(sl) * nmax;
                for (int k = 0; k < N; ++k)
                    r[k] = x[size_t(k)].real();
            };
            cum[0] = 0.0;
            for (int j = 0; j + 1 < n; ++j) {
                const double w = double(nd[j + 1]) - double(nd[j]);
                const int B = seg_b[size_t(j)], N = seg_n[size_t(j)];
                double rows[16] = {0};
                if (N > 0) {
                    for (int oo = std::max(0, j - 1); oo <= std::min(n - 1, j + 2); ++oo)
                        if (slot_pair[oo & 3] != oo)
                            transform(oo);
                    // F at the 2S + 1 points mu_o = x_j + w m / 2S and the
                    // 2B + 1 azimuths.
                    for (int m = 0; m <= 2 * S; ++m) {
                        double *v = val.data() + size_t(m) * stride;
                        std::fill(v, v + 2 * B + 1, 0.0);
                        int off;
                        double cw[4];
                        catmull_rom_segment_weights(nd, n, j, double(nd[j]) + w * m / (2 * S),
                                                    off, cw);
                        for (int c = 0; c < 4; ++c) {
                            const int oo = off + c;
                            if (oo < 0 || oo >= n || cw[c] == 0.0 || !slot_n[oo & 3])
                                continue;
                            const double *r = re.data() + size_t(oo & 3) * nmax;
                            // Point k at index k step, the last of an
                            // anisotropic row (k = N, 2 pi) at 0.
                            const size_t step = size_t(slot_n[oo & 3] / N);
                            const int last = std::min(2 * B, N - 1);
                            for (int k = 0; k <= last; ++k)
                                v[k] += cw[c] * r[size_t(k) * step];
                            for (int k = last + 1; k <= 2 * B; ++k)
                                v[k] += cw[c] * r[size_t(k - N) * step];
                        }
                        for (int k = 0; k <= 2 * B; ++k)
                            v[k] = std::max(0.0, v[k]);
                    }
                    // Simpson means over the bins, times the bins' solid
                    // angle (dmu = w / S, dphi = 2 pi / B: with the mirror
                    // half for an isotropic row).
                    static const double sw[3] = {1.0, 4.0, 1.0};
                    const double area = (w / S) * (kTwoPi / B);
                    for (int s = 0; s < S; ++s) {
                        double row = 0.0;
                        for (int b = 0; b < B; ++b) {
                            double v = 0.0;
                            for (int a = 0; a < 3; ++a)
                                for (int c = 0; c < 3; ++c)
                                    v += sw[a] * sw[c] *
                                         val[size_t(2 * s + a) * stride + size_t(2 * b + c)];
                            v = std::isfinite(v) ? v / 36.0 * area : 0.0;
                            mass[size_t(s * B + b)] = v;
                            row += v;
                        }
                        rows[s] = row;
                    }
                }
                for (int s = 0; s < S; ++s) {
                    const int jb = j * S + s;
                    cum[size_t(jb + 1)] = cum[size_t(jb)] + rows[s];
                    if (!(rows[s] > 0.0))
                        continue;
                    int lb = 0;
                    while ((1 << lb) < B)
                        ++lb;
                    if (cdf_.size() + size_t(B) > kMaxGridBins) {
                        *this = SamplingGrid();
                        return;
                    }
                    rows_[cell(comp, jb)] = uint32_t(cdf_.size() << 4) | uint32_t(lb);
                    // Exclusive sums: P[b] = mass before bin b, P[0] = 0
                    // (P[B] = 1 implied), so that the sampler's search starts
                    // at a bound; in units of 1 / kPhiCdfUnit, rounded
                    // (non-decreasing, as the sums are). A bin of a quarter
                    // unit up to one gets exactly one, the others share the
                    // rest by rounding: a bin rounded to none is left to the
                    // defensive lobe, whose weights there cost variance as
                    // the square of the bin's mass.
                    const double *mb = mass.data() + size_t(s * B);
                    const double units = kPhiCdfUnit / rows[s];
                    auto forced = [&](int b) {
                        return mb[b] * units >= 0.25 && mb[b] * units < 1.0;
                    };
                    int nf = 0;
                    double rest = 0.0;
                    for (int b = 0; b < B; ++b) {
                        nf += forced(b);
                        rest += forced(b) ? 0.0 : mb[b];
                    }
                    const double scale = rest > 0.0 ? (kPhiCdfUnit - nf) / rest : 0.0;
                    double acc = 0.0;
                    int before = 0;
                    for (int b = 0; b < B; ++b) {
                        cdf_.push_back(uint16_t(
                            std::min(kPhiCdfUnit, before + std::floor(acc * scale + 0.5))));
                        before += forced(b);
                        acc += forced(b) ? 0.0 : mb[b];
                    }
                }
            }
            const double total = cum[size_t(nb)];
            if (!(total > 0.0) || !std::isfinite(total))
                continue;
            ok_[size_t(comp)] = 1;
            float *m = marg_.data() + size_t(comp) * size_t(nb + 1);
            for (int jb = 0; jb < nb; ++jb)
                m[jb] = float(cum[size_t(jb)] / total);
            m[nb] = 1.0f;
            uint32_t *g = guide_.data() + size_t(comp) * size_t(kMarginalGuide);
            for (int k = 0; k < kMarginalGuide; ++k)
                g[k] = uint32_t(last_not_above(m, nb, double(k) / kMarginalGuide));
        }
    }
}

}  // namespace fbsdf
FBSDF_NO_CONTRACT_END
