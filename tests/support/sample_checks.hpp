#pragma once

// What every sampler test asks of sample() (docs/api.md, "Queries"): a sweep
// of incident directions, and the consistency of each sample with pdf(), eval_pdf() and
// eval(). Shared by test_sampling.cpp (the Fourier density) and
// test_grid_sampling.cpp (the grid sampler).

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "chi2.hpp"

namespace fbsdf_test {

// `count` samples of bsdf, wi on the sides given in turn (+1 above, -1
// below): the first 100 at cosines[k % 4], the others uniform in mu (at
// least 1e-3), the azimuth uniform; u1 = draw_u1(rng), u2 uniform.
// check(wi, s) sees each valid sample; returns how many were valid.
template <typename T, typename U1, typename F>
long sample_sweep_u1(const fbsdf::BSDF<T> &bsdf, const std::vector<int> &sides,
                     const double *cosines, uint64_t seed, int count, U1 draw_u1, F check) {
    std::mt19937_64 rng(seed);
    long valid = 0;
    for (int k = 0; k < count; ++k) {
        const int side = sides[size_t(k) % sides.size()];
        const double mu = k < 100 ? cosines[k % 4] : uniform01<double>(rng);
        const Vec3 wi =
            direction<Vec3>(side * std::max(mu, 1e-3), 2 * kPi * uniform01<double>(rng));
        const auto s = bsdf.sample(wi, draw_u1(rng), uniform01<T>(rng));
        if (!s.valid)
            continue;
        ++valid;
        check(wi, s);
    }
    return valid;
}
// The same with u1 uniform.
template <typename T, typename F>
long sample_sweep(const fbsdf::BSDF<T> &bsdf, const std::vector<int> &sides,
                  const double *cosines, uint64_t seed, int count, F check) {
    return sample_sweep_u1(
        bsdf, sides, cosines, seed, count, [](std::mt19937_64 &r) { return uniform01<T>(r); },
        check);
}

// A valid sample is a unit direction on the side it says, its pdf is
// exactly pdf() and eval_pdf() there (sample() evaluates at the direction it
// returns, so MIS weights agree), positive, and its weight is value / pdf.
// tol: relative, 1e-5 in double and 1e-4 in float.
template <typename T, typename S>
void require_consistent_sample(const fbsdf::BSDF<T> &bsdf, const Vec3 &wi, const S &s,
                               double tol) {
    REQUIRE(std::fabs(s.wo.x * s.wo.x + s.wo.y * s.wo.y + s.wo.z * s.wo.z - 1) < 10 * tol);
    REQUIRE(s.reflection == (s.wo.z * wi.z > 0));
    const auto ep = bsdf.eval_pdf(wi, s.wo);
    // Relative tolerance, with an absolute floor for values far below the
    // series' magnitude (where float cancellation sets the error).
    REQUIRE(double(ep.pdf) == Approx(double(s.pdf)).epsilon(tol).margin(tol * 1e-2));
    REQUIRE(ep.pdf == s.pdf);
    REQUIRE(bsdf.pdf(wi, s.wo) == s.pdf);
    for (int ch = 0; ch < 3; ++ch)
        REQUIRE(s.weight[ch] == ep.value[ch] / ep.pdf);
    REQUIRE(double(s.pdf) > 0);
    for (int ch = 0; ch < 3; ++ch)
        REQUIRE(double(s.weight[ch]) * double(s.pdf) ==
                Approx(double(ep.value[ch])).epsilon(tol).margin(tol * 1e-3));
}

}  // namespace fbsdf_test
