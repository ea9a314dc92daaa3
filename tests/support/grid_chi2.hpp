#pragma once

// Chi-square of the grid sampler on the grid's own cells (docs/sampling.md
// "The grid sampler"): its density is piecewise constant, where a quadrature
// of pdf() over (cos theta_o, phi_o) cells errs by ~0.5 % at its steps; so
// the cells are the grid's bins (in the table convention: mu_o = -wo.z, phi_d
// the azimuth of -wo minus phi_i), each split in two in mu_o and in phi_d, on
// which the density is constant: a cell's expected count is pdf() at its
// centre times its solid angle, exactly. Cells under 5 expected are pooled.
// Shared by test_grid_sampling.cpp and test_layered.cpp.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include <fourierbsdf/fourierbsdf.hpp>

#include "chi2.hpp"

namespace fbsdf_test {

// Last node <= x, at most n - 2 (the library's segment convention).
inline int last_node(const fbsdf::Table &t, double x) {
    int k = 0;
    while (k + 2 < t.node_count() && double(t.nodes()[k + 1]) <= x)
        ++k;
    return k;
}

// The cells for incident direction wi: per mu_o bin as
// many as the finest row of the components of mu_i's two nodes has bins
// (for every phi_i node of an anisotropic grid), each split in two (and the
// mirror half of an isotropic row).
struct GridCells {
    std::vector<double> mu_lo, dmu;  // per mu cell (table convention)
    std::vector<int> phis, first;    // phi_d cells over [0, 2 pi) per mu cell, first index
    int total = 0;
};

inline GridCells grid_cells(const fbsdf::Table &t, const fbsdf::SamplingGrid &g, double mu_i) {
    GridCells c;
    const int n = t.node_count(), S = g.mu_bins(), k = last_node(t, mu_i);
    for (int j = 0; j + 1 < n; ++j) {
        const double w = double(t.nodes()[j + 1]) - double(t.nodes()[j]);
        if (!(w > 0))
            continue;
        for (int s = 0; s < S; ++s) {
            const int jb = j * S + s;
            int B = 1;
            for (int q = 0; q < g.phi_i_nodes(); ++q)
                B = std::max({B, 1 << g.phi_bits(g.component(k, q), jb),
                              1 << g.phi_bits(g.component(k + 1, q), jb)});
            const int cells = (g.full_circle() ? 2 : 4) * B;
            for (int half = 0; half < 2; ++half) {
                c.mu_lo.push_back(double(t.nodes()[j]) + w * (2 * s + half) / (2 * S));
                c.dmu.push_back(w / (2 * S));
                c.phis.push_back(cells);
                c.first.push_back(c.total);
                c.total += cells;
            }
        }
    }
    return c;
}

template <typename T>
Chi2Result grid_chi2_test(const fbsdf::BSDF<T> &bsdf, const fbsdf::Table &t,
                          const fbsdf::SamplingGrid &g, const Vec3 &wi, long samples,
                          uint64_t seed) {
    Chi2Result r;
    r.samples = samples;
    const double mu_i = double(wi.z), phi_i = std::atan2(double(wi.y), double(wi.x));
    const GridCells c = grid_cells(t, g, mu_i);
    std::vector<double> expected(size_t(c.total)), observed(size_t(c.total), 0.0);
    for (size_t m = 0; m < c.mu_lo.size(); ++m)
        for (int q = 0; q < c.phis[m]; ++q) {
            const double mu = c.mu_lo[m] + 0.5 * c.dmu[m], dphi = 2 * kPi / c.phis[m];
            const double ph = phi_i + (q + 0.5) * dphi, st = std::sqrt(1 - mu * mu);
            const Vec3 wo{float(-st * std::cos(ph)), float(-st * std::sin(ph)), float(-mu)};
            expected[size_t(c.first[m] + q)] = double(bsdf.pdf(wi, wo)) * c.dmu[m] * dphi;
        }
    std::mt19937_64 rng(seed);
    for (long k = 0; k < samples; ++k) {
        const auto s = bsdf.sample(wi, uniform01<T>(rng), uniform01<T>(rng));
        if (!s.valid)
            continue;
        ++r.valid;
        const double mu = -double(s.wo.z);
        size_t m = 0;
        while (m + 1 < c.mu_lo.size() && c.mu_lo[m + 1] <= mu)
            ++m;
        double ph = std::atan2(-double(s.wo.y), -double(s.wo.x)) - phi_i;
        ph -= 2 * kPi * std::floor(ph / (2 * kPi));
        const int q = std::min(c.phis[m] - 1, int(ph / (2 * kPi) * c.phis[m]));
        observed[size_t(c.first[m] + q)] += 1;
    }
    chi2_from_cells(expected, observed, r);
    return r;
}

}  // namespace fbsdf_test
