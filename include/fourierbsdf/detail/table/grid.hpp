#pragma once

// detail::GridData: the arrays of the tabulated sampling density (the grid
// sampler, docs/sampling.md "The grid sampler"; sampling_grid.hpp describes
// the density), held by a Table as its default density (TableState::grid)
// or by a SamplingGrid built with other options. Built by GridData::build
// (grid_build.hpp) from a TableState, so that the table's state can hold
// one without including table.hpp. Immutable after the build; the queries
// only read it (thread-safe).

#include <cstddef>
#include <cstdint>
#include <vector>

#include "../fp_contract.hpp"

FBSDF_NO_CONTRACT_BEGIN
namespace fbsdf {

// Limits of what a grid holds (SamplingGrid::build leaves it empty beyond):
// the build sums about 5 series per cell, so 2^21 cells (about 1000 nodes)
// bound it to seconds; real tables have a few hundred nodes at most.
constexpr size_t kMaxGridCells = size_t(1) << 21;
constexpr size_t kMaxGridBins = size_t(1) << 27;  // offsets << 4 fit 32 bits

struct GridOptions {
    int mu_bins = 2;        // bins per mu_o spline segment (1 .. 16)
    // The fine B per pi of phi_d, before merging: next_pow2(bins_per_order
    // x the longest series of the bin's pairs), clamped to [min_phi_bins,
    // max_phi_bins] (powers of two); merged rows keep B >= 2.
    double bins_per_order = 4.0;
    int min_phi_bins = 16;
    int max_phi_bins = 1024;
    // Weight of the uniform-sphere lobe, in (0, 1): where the bins miss a
    // direction with F+ > 0 its weight is at most F+ 4 pi / eps; each unit
    // of it costs about eps of relative variance (albedo^2 eps).
    double defensive = 1e-3;
    // Anisotropic tables: phi_i nodes over [0, pi), 0 for 3 K rounded up to
    // an even count, clamped to [8, 64] (K the table's largest order in
    // phi_s); else 1 .. 256.
    int phi_i_nodes = 0;
    // Merging the fine bins of all components (grid_build.hpp) stops once
    // they fit memory_ratio x the table's bytes (without a grid, coefficients
    // counted as floats: f16 kept or widened, the same grid), or once it
    // would add more than `coarsen` to the relative variance of the weights
    // (its mean over incident directions), in [0, 1) (0 keeps every fine bin).
    double coarsen = 5e-3;
    double memory_ratio = 1.49;
};

// The revision of GridData::build: a grid stored in an .fbsdf file
// (docs/format.md section 5.7) is taken as the table's own only where its
// revision and options are this build's and GridOptions()'s, so that a
// table loaded from a file samples what a fresh build would. Any change of
// the build's results (or of GridOptions' defaults) raises it.
constexpr uint32_t kGridRevision = 3;

namespace detail {

// What the build makes of the options for a table of n nodes and largest
// order K in phi_s (grid_shape, grid_build.hpp): the bins of mu_o per
// segment, the phi_i nodes, the clamped bins per pi and the lobe weight.
struct GridShape {
    int n = 0, S = 1, P = 1;
    bool aniso = false;
    int bmin = 16, bmax = 1024;
    double eps = 1e-3;
    // The most bins a row holds: bmax per pi, over 2 pi for an anisotropic
    // table.
    int max_row_bins() const noexcept { return (aniso ? 2 : 1) * bmax; }
    // The largest log2 B of a row.
    int max_bits() const noexcept {
        int lb = 0;
        while ((1 << lb) < max_row_bins())
            ++lb;
        return lb;
    }
    // Components stored per incident node: phi_i nodes q = 0 .. P / 2 (node
    // P - q is node q mirrored, GridData::component).
    int stored_phi() const noexcept { return aniso ? P / 2 + 1 : 1; }
    size_t components() const noexcept { return size_t(n) * size_t(stored_phi()); }
    int outgoing_bins() const noexcept { return (n - 1) * S; }
};

struct TableState;

class GridData {
public:
    GridData() = default;  // empty: the queries use the Fourier density
    // Builds the grid of table t (grid_build.hpp); beyond kMaxGridCells or
    // kMaxGridBins it stays empty.
    void build(const TableState &t, const GridOptions &o);
    // The same, the rows of t's incident nodes on `threads` threads
    // (threads.hpp), the calling thread first running beside(): work on t
    // that reads neither this grid nor what the rows read (t's pairs,
    // coefficients and nodes). The grid's memory budget counts t's bytes
    // once beside() is done. The grid is the same on any number of threads.
    template <typename Beside>
    void build(const TableState &t, const GridOptions &o, int threads, Beside &&beside);
    // The grid of arrays read back (an .fbsdf GRID section; grid_build.hpp),
    // which the caller has checked (detail/io/fbsdf_grid.hpp): shape s over
    // the nodes, the marginal of every component, log2 B of every cell (0:
    // no row) and the rows' cumulative units in cell order. What build
    // derives from them (offsets, guides, bin edges) it derives alike, so
    // the grid is the built one bit for bit.
    void adopt(const GridShape &s, const float *nodes, std::vector<float> marg,
               const std::vector<uint8_t> &bits, std::vector<uint16_t> cdf);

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
    // table): what the accessors below take as c. Only q = 0 .. P / 2 are
    // stored: a stored table is unchanged when phi_s and phi_d both change
    // sign (docs/representation.md section 1), that is when (phi_i, phi_d)
    // do, and phi_i node P - q is node q's -q pi / P modulo pi, so its
    // density at phi_d is node q's at 2 pi - phi_d (mirrored(q)).
    int component(int i, int q = 0) const noexcept {
        return i * Q_ + (mirrored(q) ? P_ - q : q);
    }
    bool mirrored(int q) const noexcept { return 2 * q > P_; }
    // The components stored: node_count() x (phi_i_nodes() / 2 + 1), or
    // node_count() for an isotropic table.
    int components() const noexcept { return n_ * Q_; }
    // Bins of mu_o: (n - 1) * mu_bins, bin jb = segment * mu_bins + part.
    int outgoing_bins() const noexcept { return nb_; }
    // Whether component c has a density (its F+ is not zero everywhere).
    bool node_ok(int c) const noexcept { return ok_[size_t(c)] != 0; }
    // Cumulative mass of component c over the mu_o bins: outgoing_bins() + 1
    // floats from 0 to 1.
    const float *marginal(int c) const noexcept {
        return marg_.data() + size_t(c) * size_t(nb_ + 1);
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
    void set_shape(const GridShape &s, const float *nodes);
    void set_guide(int c);
    size_t cell(int c, int jb) const noexcept {
        return size_t(c) * size_t(nb_) + size_t(jb);
    }
    int n_ = 0, S_ = 1, P_ = 1, Q_ = 1;  // Q_: components per node
    int nb_ = 0;  // (n_ - 1) * S_, kept: the queries' strides, without a product per read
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

}  // namespace detail
}  // namespace fbsdf
FBSDF_NO_CONTRACT_END
