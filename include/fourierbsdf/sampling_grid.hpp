#pragma once

// The tabulated sampling density (docs/sampling.md, "The grid sampler"):
// every Table builds one at load with the default GridOptions, and
// sample() and pdf() of BSDF(table) draw from and report it; a SamplingGrid
// is the same density built with other options, for BSDF(table, grid).
// Both still describe one density exactly (pdf() is the density sample()
// draws from), and eval() is unchanged; the density only approximates
// F+ / rho+, so the weights eval / pdf vary a little more than F / rho would.
//
// Per incident node i the density of outgoing directions is piecewise
// constant on bins of (mu_o, phi_d): each mu_o spline segment split into
// `mu_bins` equal parts, phi_d in [0, pi] into B equal parts mirrored onto
// (pi, 2 pi) (an isotropic series is even), B a power of two per row. A
// row's fine B comes from the longest series of the segment's pairs, a fine
// bin's mass is the integral of the luminance F over it (at least the
// trapezoid rule of F+ = max(0, F) at its edges), and rows are then merged
// pairwise, over all components at once, where that costs the least
// variance for the bytes (detail/table/grid_build.hpp). Between incident nodes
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
// even in phi_d); node P - q is stored as node q read at -phi_d (a stored
// table is even in (phi_s, phi_d) together, GridData::component). The
// mixture is bilinear in (mu_i, phi_i) over the four components around the
// incident direction. At fixed phi_i the series is
//   F(phi_d) = Re sum_m C_m exp(i m phi_d),  C_m = sum_{s + d = m} A[s, d] exp(2 i s phi_i)
// (s phi_s + d phi_d = 2 s phi_i + (s + d) phi_d), integrated by FFTs per
// pair as in the isotropic case.
//
// Immutable after construction; the queries only read it (thread-safe). It
// keeps no pointer to the table, but must be built from the table the BSDF
// views. The arrays and their build are detail::GridData
// (detail/table/grid.hpp, grid_build.hpp); this class only owns one.

#include "detail/table/grid.hpp"
#include "detail/table/grid_build.hpp"
#include "table.hpp"

FBSDF_NO_CONTRACT_BEGIN
namespace fbsdf {

class SamplingGrid : private detail::GridData {
public:
    SamplingGrid() = default;  // empty: a BSDF made with it uses the table's own density
    explicit SamplingGrid(const Table &t, const GridOptions &o = GridOptions()) {
        build(detail::table_state(t), o);
    }

    // The accessors of detail::GridData (detail/table/grid.hpp).
    using GridData::component;
    using GridData::components;
    using GridData::defensive;
    using GridData::empty;
    using GridData::full_circle;
    using GridData::kMarginalGuide;
    using GridData::kPhiCdfUnit;
    using GridData::marginal;
    using GridData::marginal_guide;
    using GridData::memory_bytes;
    using GridData::mirrored;
    using GridData::mu_bins;
    using GridData::node_count;
    using GridData::node_ok;
    using GridData::outgoing_bins;
    using GridData::phi_bits;
    using GridData::phi_cdf;
    using GridData::phi_i_nodes;
    using GridData::row;
    using GridData::row_bits;
    using GridData::row_cdf;
    using GridData::inv_bin_width;
    using GridData::bin_lower;

    // What the queries read.
    const detail::GridData &data() const noexcept { return *this; }
};

}  // namespace fbsdf
FBSDF_NO_CONTRACT_END
