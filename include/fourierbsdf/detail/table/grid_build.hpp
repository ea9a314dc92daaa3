#pragma once

// GridData::build (grid.hpp): the grid sampler's bins from a table's state
// (docs/sampling.md, "The grid sampler"; the density is described in
// sampling_grid.hpp).

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "../fp_contract.hpp"
#include "../math/fft.hpp"
#include "../math/fourier.hpp"
#include "../math/spline.hpp"
#include "grid.hpp"
#include "state.hpp"
#include "threads.hpp"

FBSDF_NO_CONTRACT_BEGIN
namespace fbsdf {
namespace detail {

// Per (component, mu_o bin) row, the fine bins first: B from the longest
// series of the segment's pairs (GridOptions::bins_per_order), each bin's
// mass the integral of the spline of F over the bin (docs/representation.md
// section 2), exact: the cumulative integral of a pair's series in phi_d at
// the bins' edges comes from one FFT per pair, and the Catmull-Rom weights,
// cubic in mu_o, are integrated over the bin by Simpson's rule (exact for
// cubics). Where F rings below zero that integral undercounts F+, so a bin
// holds at least the trapezoid rule of F+ at its edges (the same FFT gives
// F there; Simpson along mu_o), and never less than zero. Then the rows of
// all components are merged (adjacent bins in pairs, halving B) cheapest
// first: merging bins of masses a, b (fractions of the component's mass,
// equal areas) raises the second moment of the weights F / p by about
// (a - b)^2 / (a + b), so rows of little mass or of a flat shape end with
// few bins and the peak rows keep theirs. Merging stops once the bins fit
// GridOptions::memory_ratio, or before it adds more than
// GridOptions::coarsen to the mean over incident directions.
inline GridShape grid_shape(int n, int K, const GridOptions &o) noexcept {
    GridShape g;
    g.n = n;
    g.aniso = K > 0;
    g.S = std::min(16, std::max(1, o.mu_bins));
    g.P = !g.aniso ? 1
          : o.phi_i_nodes > 0
              ? std::min(256, o.phi_i_nodes)
              : std::min(64, std::max(8, 2 * ((3 * K + 1) / 2)));
    // B >= 2: log2 B = 0 marks a bin without mass.
    g.bmin = int(next_pow2(size_t(std::max(2, std::min(4096, o.min_phi_bins)))));
    g.bmax =
        std::max(g.bmin, int(next_pow2(size_t(std::max(1, std::min(4096, o.max_phi_bins))))));
    g.eps = o.defensive > 1e-9 && o.defensive < 1.0 ? o.defensive : 1e-3;
    return g;
}

// The shape and the bins' edges in mu_o, as build and adopt set them.
inline void GridData::set_shape(const GridShape &g, const float *nd) {
    n_ = g.n;
    S_ = g.S;
    P_ = g.P;
    Q_ = g.stored_phi();
    nb_ = g.outgoing_bins();
    aniso_ = g.aniso;
    eps_ = g.eps;
    const int nb = g.outgoing_bins(), S = g.S;
    inv_dmu_.assign(size_t(nb), 0.0);
    lo_.assign(size_t(nb), 0.0);
    for (int j = 0; j + 1 < g.n; ++j) {
        const double w = double(nd[j + 1]) - double(nd[j]);
        for (int s = 0; s < S; ++s) {
            lo_[size_t(j * S + s)] = double(nd[j]) + w * s / S;
            inv_dmu_[size_t(j * S + s)] = w > 0 ? S / w : 0.0;
        }
    }
}

// Component c's marginal guide (marginal_guide) from its marginal.
inline void GridData::set_guide(int c) {
    const int nb = outgoing_bins();
    const float *m = marginal(c);
    uint32_t *g = guide_.data() + size_t(c) * size_t(kMarginalGuide);
    for (int k = 0; k < kMarginalGuide; ++k)
        g[k] = uint32_t(last_not_above(m, nb, double(k) / kMarginalGuide));
}

inline void GridData::adopt(const GridShape &g, const float *nodes, std::vector<float> marg,
                            const std::vector<uint8_t> &bits, std::vector<uint16_t> cdf) {
    *this = GridData();
    set_shape(g, nodes);
    const size_t comps = g.components(), nb = size_t(g.outgoing_bins());
    marg_ = std::move(marg);
    cdf_ = std::move(cdf);
    ok_.assign(comps, 0);
    guide_.assign(comps * size_t(kMarginalGuide), 0);
    rows_.assign(comps * nb, 0);
    // Offsets in cell order: build appends the rows so.
    size_t at = 0;
    for (size_t k = 0; k < rows_.size(); ++k)
        if (bits[k]) {
            rows_[k] = uint32_t(at << 4) | uint32_t(bits[k]);
            at += size_t(1) << bits[k];
        }
    for (size_t c = 0; c < comps; ++c)
        if (marg_[c * (nb + 1) + nb] == 1.0f) {
            ok_[c] = 1;
            set_guide(int(c));
        }
}

// The fine bins (all nodes) below which GridData::build takes no thread.
constexpr double kThreadedGridBins = 65536.0;

// One thread's part of GridData::build: the fine rows of the components of
// an incident node at a time, with its own scratch (several run side by
// side on a table's shared, read-only state; the FFT plans are shared too).
class GridNodeRows {
public:
    GridNodeRows(const TableState &t, const GridOptions &o, const GridShape &g,
                 const std::vector<FFT> &plans)
        : t_(t), o_(o), plans_(plans), n_(t.node_count()), K_(g.aniso ? t.max_order_s() : 0),
          S_(g.S), P_(g.P), Q_(g.stored_phi()), bmin_(g.bmin), bmax_(g.bmax),
          circle_(g.aniso ? 2 : 1), row_max_(g.max_row_bins()), nb_(g.outgoing_bins()),
          aniso_(g.aniso), nmax_(size_t(2 * g.bmax)), x_(nmax_), rot_(size_t(K_ + 1)),
          seg_b_(size_t(n_ - 1)), seg_n_(size_t(n_ - 1)), hs_(4 * (nmax_ + 1)),
          fs_(4 * (nmax_ + 1)), fine_(size_t(nb_) * size_t(row_max_)), rows_(size_t(nb_)),
          rb_(size_t(nb_)), tv_(size_t(row_max_) + 1), tr_(3 * size_t(row_max_)) {}

    // Incident node i's seg_b and seg_n; returns the fine bins of its rows
    // that may have mass (those of segments with a series), per component.
    double segments(int i) {
        const float *nd = t_.nodes();
        double bins = 0.0;
        for (int j = 0; j + 1 < n_; ++j) {
            // The longest series: orders m = s + d in [-K, K + md - 1].
            int md = 0, order = 0;
            for (int c = j - 1; c <= j + 2; ++c)
                if (c >= 0 && c < n_) {
                    const TableData::Pair &p = t_.pair(i, c);
                    md = std::max(md, int(p.md));
                    if (p.md > 0)
                        order = std::max(order, int(p.ms / 2) + int(p.md));
                }
            const double want = std::min(4096.0, std::max(1.0, order * o_.bins_per_order));
            const int B =
                circle_ * std::min(bmax_, std::max(bmin_, int(next_pow2(size_t(want)))));
            seg_b_[size_t(j)] = B;
            seg_n_[size_t(j)] =
                md > 0 && double(nd[j + 1]) - double(nd[j]) > 0 ? (aniso_ ? B : 2 * B) : 0;
            bins += seg_n_[size_t(j)] ? double(S_) * B : 0.0;
        }
        return bins;
    }

    // The rows of node i's components comp = i Q + q with mass, one after
    // the other (component, then mu_o bin order) from `kept`, which has room
    // for segments(i) Q bins; cell k = comp nb + jb gets the row's offset
    // from `kept`, its B and its mass, comp_total[comp] the component's (0
    // where it has none).
    void node(int i, float *kept, uint32_t *cell_at, int *cell_b, double *cell_mass,
              double *comp_total) {
        segments(i);
        size_t used = 0;
        for (int q = 0; q < Q_; ++q)
            component(i, q, kept, used, cell_at, cell_b, cell_mass, comp_total);
    }

private:
    size_t cell(int comp, int jb) const noexcept { return size_t(comp) * size_t(nb_) + size_t(jb); }

    void component(int i, int q, float *kept, size_t &used, uint32_t *cell_at, int *cell_b,
                   double *cell_mass, double *comp_total) {
        const float *nd = t_.nodes();
        const int n = n_, S = S_, nb = nb_, comp = i * Q_ + q;
        // exp(2 i s phi_i) at phi_i = q pi / P, by rotation (no trig per s).
        const std::complex<double> r1 = std::polar(1.0, 2.0 * kPi * q / P_);
        for (int k = 0; k <= K_; ++k)
            rot_[size_t(k)] = k ? rot_[size_t(k - 1)] * r1 : std::complex<double>(1.0, 0.0);
        for (int c = 0; c < 4; ++c)
            slot_pair_[c] = -1;
        double total = 0.0;
        for (int j = 0; j + 1 < n; ++j) {
            const double w = double(nd[j + 1]) - double(nd[j]);
            const int B = seg_b_[size_t(j)], N = seg_n_[size_t(j)];
            for (int s = 0; s < S; ++s) {
                rows_[size_t(j * S + s)] = 0.0;
                rb_[size_t(j * S + s)] = B;
            }
            if (N == 0)
                continue;
            for (int oo = std::max(0, j - 1); oo <= std::min(n - 1, j + 2); ++oo)
                if (slot_pair_[oo & 3] != oo)
                    transform(i, oo);
            // Simpson's weights of each pair over the mu_o bins (the
            // spline weights are cubic in mu_o: exact), times the
            // bin's dmu and the mirror of an isotropic row.
            double W[16][4] = {}, cw[16][3][4];
            int off = 0;
            static const double sw[3] = {1.0, 4.0, 1.0};
            const double scale = (w / S) / 6.0 * (aniso_ ? 1.0 : 2.0);
            for (int s = 0; s < S; ++s)
                for (int a = 0; a < 3; ++a) {
                    catmull_rom_segment_weights(
                        nd, n, j, double(nd[j]) + w * (2 * s + a) / (2 * S), off, cw[s][a]);
                    for (int c = 0; c < 4; ++c)
                        W[s][c] += sw[a] * cw[s][a][c] * scale;
                }
            // The trapezoid rule's three parts of a mu_o bin (below).
            double *part[3] = {tr_.data(), tr_.data() + B, tr_.data() + 2 * B};
            for (int s = 0; s < S; ++s) {
                const int jb = j * S + s;
                double *mb = fine_.data() + size_t(jb) * size_t(row_max_);
                // The first pair's terms are stored, the others added: no
                // pass of zeros first. (Only the sign of a zero can differ
                // from adding to zeros, and the clamps below make every zero
                // +0: the same masses.)
                bool first = true;
                for (int c = 0; c < 4; ++c) {
                    const int oo = off + c;
                    if (oo < 0 || oo >= n || W[s][c] == 0.0 || !slot_n_[oo & 3])
                        continue;
                    const double *h = hs_.data() + size_t(oo & 3) * (nmax_ + 1);
                    const size_t step = size_t(slot_n_[oo & 3] / N);
                    const double wc = W[s][c];
                    if (first && step == 1)
                        for (int b = 0; b < B; ++b)
                            mb[b] = wc * (h[b + 1] - h[b]);
                    else if (first)
                        for (int b = 0; b < B; ++b)
                            mb[b] = wc * (h[size_t(b + 1) * step] - h[size_t(b) * step]);
                    else if (step == 1)  // (the usual case: a loop the compiler vectorizes)
                        for (int b = 0; b < B; ++b)
                            mb[b] += wc * (h[b + 1] - h[b]);
                    else
                        for (int b = 0; b < B; ++b)
                            mb[b] += wc * (h[size_t(b + 1) * step] - h[size_t(b) * step]);
                    first = false;
                }
                if (first)
                    std::fill(mb, mb + B, 0.0);
                // Where F rings below zero inside a bin its integral
                // undercounts F+: the bin takes at least the trapezoid
                // rule of F+ at its edges (Simpson along mu_o), so that
                // a bin whose edges see F+ > 0 keeps mass.
                for (int a = 0; a < 3; ++a) {
                    // A part's first point is the previous part's last (the
                    // same weights, the same Simpson weight 1).
                    if (s > 0 && a == 0) {
                        std::swap(part[0], part[2]);
                        continue;
                    }
                    double *v = tv_.data();
                    bool none = true;  // (as for mb: std::max below takes every zero to +0)
                    for (int c = 0; c < 4; ++c) {
                        const int oo = off + c;
                        if (oo < 0 || oo >= n || cw[s][a][c] == 0.0 || !slot_n_[oo & 3])
                            continue;
                        const double *f = fs_.data() + size_t(oo & 3) * (nmax_ + 1);
                        const size_t step = size_t(slot_n_[oo & 3] / N);
                        const double wc = cw[s][a][c];
                        if (none && step == 1)
                            for (int e = 0; e <= B; ++e)
                                v[e] = wc * f[e];
                        else if (none)
                            for (int e = 0; e <= B; ++e)
                                v[e] = wc * f[size_t(e) * step];
                        else if (step == 1)
                            for (int e = 0; e <= B; ++e)
                                v[e] += wc * f[e];
                        else
                            for (int e = 0; e <= B; ++e)
                                v[e] += wc * f[size_t(e) * step];
                        none = false;
                    }
                    if (none)
                        std::fill(v, v + B + 1, 0.0);
                    const double wa = sw[a] * scale * 0.5 * (kTwoPi / N);
                    double *to = part[a];
                    for (int b = 0; b < B; ++b)
                        to[b] = wa * (std::max(0.0, v[b]) + std::max(0.0, v[b + 1]));
                }
                const double *t0 = part[0], *t1 = part[1], *t2 = part[2];
                double row = 0.0;
                for (int b = 0; b < B; ++b) {
                    const double t3 = t0[b] + t1[b] + t2[b];
                    const double m = std::max(mb[b], t3);
                    mb[b] = std::isfinite(m) && m > 0.0 ? m : 0.0;
                    row += mb[b];
                }
                rows_[size_t(jb)] = row;
                total += row;
            }
        }
        if (!(total > 0.0) || !std::isfinite(total))
            return;
        // The component's fine rows, kept (as floats) for the merging over
        // all components.
        comp_total[comp] = total;
        for (int jb = 0; jb < nb; ++jb) {
            if (!(rows_[size_t(jb)] > 0.0))
                continue;
            const size_t k = cell(comp, jb);
            const int B = rb_[size_t(jb)];
            cell_mass[k] = rows_[size_t(jb)];
            cell_at[k] = uint32_t(used);
            cell_b[k] = B;
            const double *mb = fine_.data() + size_t(jb) * size_t(row_max_);
            std::copy(mb, mb + B, kept + used);
            used += size_t(B);
        }
    }

    // Pair (i, oo)'s H into its slot, at the largest N of segments oo - 2 ..
    // oo + 1.
    void transform(int i, int oo) {
        const int n = n_, K = K_;
        const int sl = oo & 3;
        slot_pair_[sl] = oo;
        slot_n_[sl] = 0;
        const TableData::Pair &p = t_.pair(i, oo);
        int N = 0;
        for (int j = std::max(0, oo - 2); j <= std::min(n - 2, oo + 1); ++j)
            N = std::max(N, seg_n_[size_t(j)]);
        if (p.md == 0 || N == 0)
            return;
        slot_n_[sl] = N;
        const float *a = t_.pair_coeffs(p, scratch_);
        // C_m = sum A[s, d] exp(2 i s phi_i), m = s + d (channel 0, rows s =
        // -Kp .. Kp). (An isotropic table is the case K = 0: C_m = A[0, m].)
        const int Kp = int(p.ms / 2);
        cm_.assign(size_t(2 * K + p.md), 0.0);
        for (int s2 = -Kp; s2 <= Kp; ++s2) {
            const std::complex<double> e =
                s2 >= 0 ? rot_[size_t(s2)] : std::conj(rot_[size_t(-s2)]);
            const float *row = a + size_t(s2 + Kp) * p.md;
            for (int d = 0; d < p.md; ++d)
                cm_[size_t(s2 + d + K)] += double(row[d]) * e;
        }
        // Isotropic: conj(C_m) and conj(D_m) folded modulo N. The FFT's
        // kernel is exp(-i ...), so Re of its output is Re sum C_m exp(i m
        // phi_k) = F(phi_k), and likewise for the D_m; the C_m are real, the
        // D_m imaginary: one transform of both, as F(phi_k) -/+ sum D_m ...
        // is Re of bin N - k.
        // Anisotropic: F and G = Re sum D_m exp(i m phi) are real, so F + i G
        // = sum z_m exp(i m phi) with z_m = (C_m + conj(C_-m)) / 2 + i (D_m +
        // conj(D_-m)) / 2 (Hermitian halves), one transform of z_m placed at
        // bin -m: F is Re, G Im of bin k.
        std::fill(x_.begin(), x_.begin() + std::ptrdiff_t(N), 0.0);
        // (N is a power of two: m mod N is a mask, not a division.)
        const size_t mask = size_t(N) - 1;
        auto bin = [mask](int m) { return size_t(std::ptrdiff_t(m)) & mask; };
        // i z, exactly (a complex product could be fused in an FMA build).
        auto times_i = [](std::complex<double> z) {
            return std::complex<double>(-z.imag(), z.real());
        };
        double dsum = 0.0;
        for (int mm = -K; mm < K + int(p.md); ++mm) {
            const std::complex<double> c = cm_[size_t(mm + K)];
            const std::complex<double> d =
                mm == 0 ? 0.0 : c / std::complex<double>(0.0, double(mm));
            dsum += d.real();
            if (aniso_) {
                x_[bin(-mm)] += 0.5 * (c + times_i(d));
                x_[bin(mm)] += 0.5 * (std::conj(c) + times_i(std::conj(d)));
            } else {
                x_[bin(mm)] += std::conj(c);
                if (mm != 0)
                    x_[bin(mm)] += std::conj(d);
            }
        }
        int lg = 0;
        while ((1 << lg) < N)
            ++lg;
        plans_[size_t(lg)].forward(x_.data());
        const double c0 = cm_[size_t(K)].real(), dphi = kTwoPi / N;
        double *h = hs_.data() + size_t(sl) * (nmax_ + 1);
        double *f = fs_.data() + size_t(sl) * (nmax_ + 1);
        for (int k = 0; k <= N; ++k) {
            const std::complex<double> here = x_[size_t(k) & mask];
            double g = 0.0;
            if (aniso_) {
                f[k] = here.real();
                g = here.imag();
            } else {
                const double there = x_[size_t(N - k) & mask].real();
                f[k] = 0.5 * (here.real() + there);
                g = 0.5 * (here.real() - there);
            }
            h[k] = c0 * dphi * k + g - dsum;
        }
    }

    const TableState &t_;
    const GridOptions &o_;
    const std::vector<FFT> &plans_;
    const int n_, K_, S_, P_, Q_, bmin_, bmax_;
    // Bins per pi: an anisotropic row holds twice as many, over 2 pi.
    const int circle_, row_max_, nb_;
    const bool aniso_;
    const size_t nmax_;
    std::vector<std::complex<double>> x_, cm_, rot_;
    std::vector<float> scratch_;
    // Per segment j of the incident node: its rows' fine B and N (0: no row).
    std::vector<int> seg_b_, seg_n_;
    // H and F of pairs j - 1 .. j + 2 (slot o % 4) at their N + 1 edges.
    std::vector<double> hs_, fs_;
    int slot_pair_[4] = {-1, -1, -1, -1}, slot_n_[4] = {0, 0, 0, 0};
    // A component's fine rows (bin masses, B per row) before coarsening.
    std::vector<double> fine_, rows_;
    std::vector<int> rb_;
    std::vector<double> tv_, tr_;
};

inline void GridData::build(const TableState &t, const GridOptions &o) {
    build(t, o, 1, [] {});
}

template <typename Beside>
void GridData::build(const TableState &t, const GridOptions &o, int threads, Beside &&beside) {
    if (t.node_count() < 2)
        return beside();
    const bool aniso = t.anisotropic();
    const int n = t.node_count();
    const int K = aniso ? t.max_order_s() : 0;
    const GridShape shape = grid_shape(n, K, o);
    const int nb = (n - 1) * shape.S;
    // A grid of more than kMaxGridCells (component, mu_o bin) cells or
    // kMaxGridBins bins stays empty (hostile node counts).
    if (double(shape.components()) * nb > double(kMaxGridCells))
        return beside();
    set_shape(shape, t.nodes());
    const double budget = o.coarsen >= 0.0 && o.coarsen < 1.0 ? o.coarsen : 0.0;
    const int Q = shape.stored_phi(), P = shape.P;
    const size_t comps = shape.components();
    ok_.assign(comps, 0);
    marg_.assign(comps * size_t(nb + 1), 0.0f);
    guide_.assign(comps * size_t(kMarginalGuide), 0);
    rows_.assign(comps * size_t(nb), 0);
    // Both kinds of row as one: F(phi) = Re sum_m C_m exp(i m phi), edges
    // phi_k = 2 pi k / N, k = 0 .. B, N = 2B for an isotropic row over
    // [0, pi] (C_m = A[0, m], real) and N = B for an anisotropic one over
    // [0, 2 pi). Its integral from 0,
    //   H(phi) = Re[C_0 phi + sum_{m != 0} D_m (exp(i m phi) - 1)],  D_m = C_m / (i m),
    // takes the sum at the N edges from one FFT of the D_m folded modulo N
    // (exact there). A pair is transformed once per component, at the
    // largest N of the segments that use it; a segment of smaller N takes
    // every (N' / N)-th edge (GridNodeRows).
    std::vector<FFT> plans;  // per log2 N: contiguous twiddles for every size
    for (size_t m = 1; m <= size_t(2 * shape.bmax); m <<= 1)
        plans.emplace_back(m);
    // Every thread's scratch (made by the thread that uses it), the first
    // made here for the count below.
    std::vector<std::unique_ptr<GridNodeRows>> workers(static_cast<size_t>(std::max(1, threads)));
    workers[0].reset(new GridNodeRows(t, o, shape, plans));
    // The fine rows are kept until the merging: room for all of them at
    // once (no regrowth), and none beyond kMaxGridBins.
    // Node i's rows go from kept + node_at[i] (at most segments(i) Q bins).
    std::vector<size_t> node_at(static_cast<size_t>(n + 1), 0);
    double most = 0.0;
    for (int i = 0; i < n; ++i) {
        const double bins = workers[0]->segments(i) * Q;
        most += bins;
        node_at[size_t(i + 1)] = node_at[size_t(i)] + size_t(bins);
    }
    if (most > double(kMaxGridBins)) {
        *this = GridData();
        return beside();
    }
    // Every component's fine rows (at cell_at[cell] from its node's start,
    // cell_b[cell] bins) and masses, for the merging over all components.
    // (Not zeroed: only the pages the rows fill are touched.)
    const std::unique_ptr<float[]> kept(new float[std::max<size_t>(1, node_at[size_t(n)])]);
    std::vector<uint32_t> cell_at(comps * size_t(nb), 0);
    std::vector<int> cell_b(comps * size_t(nb), 0);
    std::vector<double> cell_mass(comps * size_t(nb), 0.0), comp_total(comps, 0.0);
    // A small grid (a few fine bins per node) is built on the calling thread
    // alone: starting a thread would cost more than it saves.
    const int nt = most < double(kThreadedGridBins) ? 1 : std::max(1, threads);
    run_beside(
        n, nt,
        [&](int i, int w) {
            if (!workers[size_t(w)])
                workers[size_t(w)].reset(new GridNodeRows(t, o, shape, plans));
            workers[size_t(w)]->node(i, kept.get() + node_at[size_t(i)], cell_at.data(),
                                     cell_b.data(), cell_mass.data(), comp_total.data());
        },
        beside);
    std::vector<std::unique_ptr<GridNodeRows>>().swap(workers);
    // Each cell's row, found once (the merging below reads rows often).
    std::vector<float *> row_at(comps * size_t(nb), nullptr);
    for (size_t c = 0; c < comps; ++c)
        for (int jb = 0; jb < nb; ++jb) {
            const size_t k = c * size_t(nb) + size_t(jb);
            if (cell_b[k])
                row_at[k] = kept.get() + node_at[c / size_t(Q)] + cell_at[k];
        }
    std::vector<uint32_t>().swap(cell_at);
    // The table's bytes without a grid, its coefficients counted as floats:
    // an f16 table kept as binary16 gets the grid of the same file widened
    // (the same answers either way). (Once beside() is done: it may build
    // what the table holds beside its grid.)
    const double table_bytes = double(t.memory_bytes() - t.grid().memory_bytes()) -
                               double(t.data().coeff_bytes()) +
                               double(t.coeff_count()) * double(sizeof(float));
    // The bins memory_ratio leaves after the arrays per cell, per component
    // and per mu_o bin (memory_bytes; 2 bytes a bin).
    const double fixed =
        double(comps) * (double(nb) * 8.0 + 4.0 + kMarginalGuide * 4.0 + 1.0) + nb * 16.0;
    const double room = std::max(0.0, (o.memory_ratio > 0.0 ? o.memory_ratio : 0.0) * table_bytes -
                                    fixed) / 2.0;
    const float *nd = t.nodes();
    // Coarsening over all components at once, cheapest merge first. A
    // merge's cost is the relative variance it adds to its component's
    // density (the sum of (a - b)^2 / (a + b) over the row's pairs, over
    // the component's mass) times the share of incident directions that
    // use the component (its node's hat function in mu_i, uniform in
    // phi_i, twice for a phi_i node that is also its mirror's): the
    // variance it adds to the mean over incident directions.
    // Per merge its cost per bin it saves (B / 2): the greedy order of the
    // least variance for the bytes. Merging stops once all bins fit
    // memory_ratio; a merge beyond what is left of the budget (coarsen,
    // for the mean) ends its row, the others go on.
    std::vector<double> use(comps, 0.0);
    double use_sum = 0.0;
    for (size_t c = 0; c < comps; ++c)
        if (comp_total[c] > 0.0) {
            const int i = int(c) / Q, q = int(c) % Q;
            const double lo = double(nd[std::max(0, i - 1)]),
                         hi = double(nd[std::min(n - 1, i + 1)]);
            // (A stored phi_i node serves itself and its mirror.)
            const double both = q == 0 || 2 * q == P ? 1.0 : 2.0;
            use[c] = both * std::max(0.0, hi - lo) / comp_total[c];
            use_sum += use[c] * comp_total[c];
        }
    if (use_sum > 0.0)
        for (size_t c = 0; c < comps; ++c)
            use[c] /= use_sum;
    const size_t cells = comps * size_t(nb);
    auto merge_cost = [&](size_t k) {
        const float *mb = row_at[k];
        double c = 0.0;
        for (int b = 0; b + 1 < cell_b[k]; b += 2) {
            const double a0 = mb[b], a1 = mb[b + 1], sum = a0 + a1, d = a0 - a1;
            c += sum > 0.0 ? d * d / sum : 0.0;
        }
        return c * use[k / size_t(nb)];
    };
    std::vector<std::pair<double, uint32_t>> heap;
    std::vector<double> cost(cells, 0.0);  // of a row's next merge
    double bins = 0.0;
    for (size_t k = 0; k < cells; ++k) {
        bins += cell_b[k];
        if (cell_b[k] > 2) {
            cost[k] = merge_cost(k);
            heap.emplace_back(-cost[k] / cell_b[k], uint32_t(k));
        }
    }
    std::make_heap(heap.begin(), heap.end());
    double spent = 0.0;
    while (!heap.empty() && bins > room) {
        std::pop_heap(heap.begin(), heap.end());
        const size_t k = heap.back().second;
        heap.pop_back();
        if (spent + cost[k] > budget)
            continue;
        spent += cost[k];
        float *mb = row_at[k];
        const int B = cell_b[k] / 2;
        for (int b = 0; b < B; ++b)
            mb[b] = mb[2 * b] + mb[2 * b + 1];
        cell_b[k] = B;
        bins -= B;
        if (B > 2) {
            cost[k] = merge_cost(k);
            heap.emplace_back(-cost[k] / B, uint32_t(k));
            std::push_heap(heap.begin(), heap.end());
        }
    }
    std::vector<double>().swap(cost);
    std::vector<std::pair<double, uint32_t>>().swap(heap);
    // The rows' units and the marginals, in cell order.
    cdf_.reserve(size_t(bins));
    std::vector<double> cum(size_t(nb + 1));
    // (A quarter unit up to one, per bin of a row.)
    std::vector<uint8_t> forced(static_cast<size_t>(shape.max_row_bins()));
    for (size_t comp = 0; comp < comps; ++comp) {
        if (!(comp_total[comp] > 0.0))
            continue;
        cum[0] = 0.0;
        for (int jb = 0; jb < nb; ++jb) {
            const size_t k = cell(int(comp), jb);
            cum[size_t(jb + 1)] = cum[size_t(jb)] + cell_mass[k];
            if (!(cell_mass[k] > 0.0))
                continue;
            const int B = cell_b[k];
            int lb = 0;
            while ((1 << lb) < B)
                ++lb;
            rows_[k] = uint32_t(cdf_.size() << 4) | uint32_t(lb);
            // Exclusive sums: P[b] = mass before bin b, P[0] = 0
            // (P[B] = 1 implied), so that the sampler's search starts
            // at a bound; in units of 1 / kPhiCdfUnit, rounded
            // (non-decreasing, as the sums are). A bin of a quarter
            // unit up to one gets exactly one, the others share the
            // rest by rounding: a bin rounded to none is left to the
            // defensive lobe, whose weights there cost variance as
            // the square of the bin's mass.
            const float *mb = row_at[k];
            const double units = kPhiCdfUnit / cell_mass[k];
            int nf = 0;
            double rest = 0.0;
            for (int b = 0; b < B; ++b) {
                const double u = double(mb[b]) * units;
                forced[size_t(b)] = u >= 0.25 && u < 1.0;
                nf += forced[size_t(b)];
                rest += forced[size_t(b)] ? 0.0 : double(mb[b]);
            }
            const double scale = rest > 0.0 ? (kPhiCdfUnit - nf) / rest : 0.0;
            double acc = 0.0;
            int before = 0;
            const size_t at = cdf_.size();
            cdf_.resize(at + size_t(B));
            for (int b = 0; b < B; ++b) {
                cdf_[at + size_t(b)] =
                    uint16_t(std::min(kPhiCdfUnit, before + std::floor(acc * scale + 0.5)));
                before += forced[size_t(b)];
                acc += forced[size_t(b)] ? 0.0 : double(mb[b]);
            }
        }
        ok_[comp] = 1;
        float *m = marg_.data() + comp * size_t(nb + 1);
        for (int jb = 0; jb < nb; ++jb)
            m[jb] = float(cum[size_t(jb)] / comp_total[comp]);
        m[nb] = 1.0f;
        set_guide(int(comp));
    }
    cdf_.shrink_to_fit();
}

}  // namespace detail
}  // namespace fbsdf
FBSDF_NO_CONTRACT_END
