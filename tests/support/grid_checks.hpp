#pragma once

// Comparisons of sampling grids (detail::GridData) and of the samples they
// give: a grid read from an .fbsdf GRID section against the one a load
// builds (test_grid_store.cpp, test_hostile_files.cpp).

#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>

#include <fourierbsdf/fourierbsdf.hpp>

#include "chi2.hpp"

namespace fbsdf_test {

// Every value the queries read of grids a and b is the same bit for bit.
inline bool same_grid(const fbsdf::detail::GridData &a, const fbsdf::detail::GridData &b) {
    if (a.empty() != b.empty() || a.node_count() != b.node_count() ||
        a.mu_bins() != b.mu_bins() || a.phi_i_nodes() != b.phi_i_nodes() ||
        a.components() != b.components() ||
        a.full_circle() != b.full_circle() || a.defensive() != b.defensive() ||
        a.memory_bytes() != b.memory_bytes())
        return false;
    if (a.empty())
        return true;
    const int nb = a.outgoing_bins(), comps = a.components();
    for (int jb = 0; jb < nb; ++jb)
        if (a.inv_bin_width(jb) != b.inv_bin_width(jb) || a.bin_lower(jb) != b.bin_lower(jb))
            return false;
    for (int c = 0; c < comps; ++c) {
        if (a.node_ok(c) != b.node_ok(c) ||
            std::memcmp(a.marginal(c), b.marginal(c), sizeof(float) * size_t(nb + 1)) != 0 ||
            std::memcmp(a.marginal_guide(c), b.marginal_guide(c),
                        4 * size_t(a.kMarginalGuide)) != 0)
            return false;
        for (int jb = 0; jb < nb; ++jb) {
            if (a.row(c, jb) != b.row(c, jb))
                return false;
            const int lb = a.row_bits(a.row(c, jb));
            if (lb && std::memcmp(a.row_cdf(a.row(c, jb)), b.row_cdf(b.row(c, jb)),
                                  2 * (size_t(1) << lb)) != 0)
                return false;
        }
    }
    return true;
}

template <typename T>
inline bool same_bits(T a, T b) {
    return std::memcmp(&a, &b, sizeof(T)) == 0;
}

// `count` samples of BSDF(a) and BSDF(b) (their tables' own densities) from
// the same directions and numbers (seed): the same directions, pdfs and
// weights bit for bit, pdf(wi, wo) the sample's pdf exactly, and pdf() at
// the directions of a's samples the same from both. Returns the valid
// samples.
template <typename T>
inline int same_samples(const fbsdf::Table &a, const fbsdf::Table &b, uint64_t seed, int count) {
    const fbsdf::BSDF<T> ba(a), bb(b);
    std::mt19937_64 rng(seed);
    int valid = 0;
    for (int k = 0; k < count; ++k) {
        const double mu = (k % 2 ? 1.0 : -1.0) * std::max(1e-3, uniform01<double>(rng));
        const double phi = 2 * kPi * uniform01<double>(rng), st = std::sqrt(1.0 - mu * mu);
        const Vec3 wi{st * std::cos(phi), st * std::sin(phi), mu};
        const T u1 = uniform01<T>(rng), u2 = uniform01<T>(rng);
        const auto sa = ba.sample(wi, u1, u2), sb = bb.sample(wi, u1, u2);
        REQUIRE(sa.valid == sb.valid);
        if (!sa.valid)
            continue;
        ++valid;
        REQUIRE(same_bits(sa.wo.x, sb.wo.x));
        REQUIRE(same_bits(sa.wo.y, sb.wo.y));
        REQUIRE(same_bits(sa.wo.z, sb.wo.z));
        REQUIRE(same_bits(sa.pdf, sb.pdf));
        for (int c = 0; c < 3; ++c)
            REQUIRE(same_bits(sa.weight[c], sb.weight[c]));
        REQUIRE(ba.pdf(wi, sa.wo) == sa.pdf);
        REQUIRE(same_bits(bb.pdf(wi, sa.wo), ba.pdf(wi, sa.wo)));
    }
    return valid;
}

}  // namespace fbsdf_test
