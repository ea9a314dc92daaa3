// sample() against pdf(): chi-square goodness of fit, and the consistency of
// the sample's pdf and weight with pdf() and eval(); pdf integrates to 1.
//
// Chi-square: 1e6 samples per case, 16 x 32 cells over (cos theta_o, phi_o),
// 6 x 6 x 64 quadrature points per cell (the sampler's piecewise-constant floor
// on ringing cells needs them), fixed seeds, overall significance 0.01 over all kChi2Cases cases of this
// file with the Sidak correction (per case 1 - 0.99^(1/kChi2Cases)).

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "support/chi2.hpp"
#include "support/sample_checks.hpp"
#include "support/test_tables.hpp"

namespace test_sampling {

using namespace fbsdf_test;

namespace {

constexpr int kChi2Cases = 2 * (4 + 4 * 3 + 4 * 2);  // {float, double} x (iso + aniso + trans)
const double kIncidentCosines[] = {1.0, 0.5, 0.1, 0.02};

struct Case {
    std::string name;
    LobeTable table;
    std::vector<double> phis;  // incident azimuths
    std::vector<int> sides;    // +1: wi above, -1: below
};

std::vector<Case> cases() {
    return {{"isotropic", iso_reflection_table(1), {0.0}, {1}},
            {"anisotropic", aniso_reflection_table(3), {0.4, 2.1, 4.7}, {1}},
            {"transmissive", transmissive_table(1), {1.3}, {1, -1}}};
}

// The table's values at a fine grid are non-negative: the precondition of
// the chi-square test (a table that rings is the subject of test_ringing).
void require_non_negative(const fbsdf::Table &table) {
    fbsdf::BSDF<double> b(table);
    for (int a = 0; a <= 100; ++a)
        for (int c = 0; c <= 100; ++c)
            for (double phi : {0.0, 0.5, 1.7, 3.1, 4.5, 6.0}) {
                double mi = -1 + a / 50.0, mo = -1 + c / 50.0;
                REQUIRE(b.eval_table(mi, 0.3, mo, 0.3 + phi)[0] >= 0);
                // The luminance series itself, before clamping.
            }
}

}  // namespace

template <typename T>
void chi2_case(const Case &c, uint64_t seed) {
    const double alpha = sidak(0.01, kChi2Cases);
    fbsdf::Table table = c.table.table();
    // The Fourier density, smooth within the test's cells (the default
    // grid density is tested on cells along its bins, test_grid_sampling).
    fbsdf::BSDF<T> bsdf(table, fbsdf::Density::fourier);
    for (int side : c.sides)
        for (double phi : c.phis)
            for (double mu : kIncidentCosines) {
                Vec3 wi = direction<Vec3>(side * mu, phi);
                Chi2Result r = chi2_test(bsdf, wi, 1000000, ++seed, 16, 32, 6);
                INFO(c.name << " mu_i = " << side * mu << " phi_i = " << phi << ": " << r.describe()
                            << " (alpha per case " << alpha << ")");
                CHECK(r.problem.empty());
                CHECK(r.p_value > alpha);
            }
}

// One test case per table, so that ctest spreads them over the cores.
TEMPLATE_TEST_CASE("chi-square: sample() follows pdf(), isotropic", "[sampling][chi2]", double,
                   float) {
    chi2_case<TestType>(cases()[0], sizeof(TestType) * 1000);
}
TEMPLATE_TEST_CASE("chi-square: sample() follows pdf(), anisotropic", "[sampling][chi2]", double,
                   float) {
    chi2_case<TestType>(cases()[1], sizeof(TestType) * 1000 + 100);
}
TEMPLATE_TEST_CASE("chi-square: sample() follows pdf(), transmissive", "[sampling][chi2]", double,
                   float) {
    chi2_case<TestType>(cases()[2], sizeof(TestType) * 1000 + 200);
}

TEMPLATE_TEST_CASE("sample's pdf equals pdf() and weight * pdf equals eval", "[sampling]", double,
                   float) {
    const double tol = sizeof(TestType) == 4 ? 1e-4 : 1e-5;
    for (const Case &c : cases()) {
        fbsdf::Table table = c.table.table();
        // The default (the table's grid) and the Fourier density.
        for (const fbsdf::Density d : {fbsdf::Density::grid, fbsdf::Density::fourier}) {
            fbsdf::BSDF<TestType> bsdf(table, d);
            REQUIRE(bsdf.density() == d);
            const long total = 20000;
            const long valid =
                sample_sweep(bsdf, c.sides, kIncidentCosines, 11, int(total),
                             [&](const Vec3 &wi, const auto &s) {
                                 INFO(c.name << " wi = " << wi.x << " " << wi.y << " " << wi.z);
                                 require_consistent_sample(bsdf, wi, s, tol);
                             });
            INFO(c.name << ": " << valid << " of " << total << " valid");
            CHECK(valid == total);
        }
    }
}

// A transmissive table whose lobes end: pairs where the Gaussian ridge is
// below 1e-3 of its peak are empty, so the density has edges inside each
// hemisphere, not only at mu_o = 0.
LobeTable cut_lobe_table() {
    LobeTable t = transmissive_table(1, 12);
    std::vector<float> x = t.nodes;
    t.radial = [x](int i, int o) {
        const int si = node_side(x, size_t(i)), so = node_side(x, size_t(o));
        const double mi = x[size_t(i)], mo = x[size_t(o)];
        const double eta = si > 0 ? 1.5 : 1.0 / 1.5;
        const double mt = si * std::sqrt(std::max(0.0, 1 - (1 - mi * mi) / (eta * eta)));
        const double d = si != so ? mo + mi : mo - mt;
        const double v = std::exp(-d * d / (2 * 0.1 * 0.1));
        return v < 1e-3 ? 0.0 : std::fabs(mi * mo) * v;
    };
    return t;
}

// u1 at the ends of its range: rounding in the stored CDF leaves a sliver of
// mass past the last mu_o with azimuthal mass (docs/sampling.md), which
// gave no direction for about 2e-3 of these u1 before sample() retried
// there. Every query here has density, so every sample must be valid.
TEMPLATE_TEST_CASE("sample() gives a direction for u1 within 1e-5 of 0 and of 1",
                   "[sampling]", double, float) {
    using T = TestType;
    const double tol = sizeof(T) == 4 ? 1e-4 : 1e-5;
    fbsdf::ProjectOptions opt;
    opt.channels = 1;
    opt.nodes = 40;
    opt.max_order_d = 64;
    fbsdf::analytic::Dielectric glass;
    glass.alpha = 0.1;
    const struct {
        const char *name;
        fbsdf::Table table;
    } tables[] = {{"isotropic", iso_reflection_table(3).table()},
                  {"cut lobes", cut_lobe_table().table()},
                  {"projected dielectric", fbsdf::Table::from_data(fbsdf::project(glass, opt))}};
    for (const auto &c : tables) {
        const fbsdf::SamplingGrid grid(c.table);
        for (const fbsdf::BSDF<T> &bsdf :
             {fbsdf::BSDF<T>(c.table), fbsdf::BSDF<T>(c.table, grid),
              fbsdf::BSDF<T>(c.table, fbsdf::Density::fourier)})
            for (const bool top : {true, false}) {
                const std::vector<int> sides =
                    c.table.eta() != 1.0f ? std::vector<int>{1, -1} : std::vector<int>{1};
                const int total = 20000;
                const long valid = sample_sweep_u1(
                    bsdf, sides, kIncidentCosines, top ? 21 : 22, total,
                    [top](std::mt19937_64 &rng) {
                        const double v = 1e-5 * uniform01<double>(rng);
                        return T(top ? 1.0 - v : v);
                    },
                    [&](const Vec3 &wi, const auto &s) {
                        INFO(c.name << (top ? " u1 near 1" : " u1 near 0") << " wi = " << wi.x
                                    << " " << wi.y << " " << wi.z);
                        require_consistent_sample(bsdf, wi, s, tol);
                    });
                INFO(c.name << (top ? " top" : " bottom") << ": " << valid << " of " << total
                            << " valid");
                CHECK(valid == total);
            }
    }
}

TEST_CASE("pdf integrates to 1 over the sphere", "[sampling]") {
    for (const Case &c : cases()) {
        fbsdf::Table table = c.table.table();
        require_non_negative(table);
        // The Fourier density, smooth for the quadrature (the grid's
        // integral: test_grid_sampling).
        fbsdf::BSDF<double> bsdf(table, fbsdf::Density::fourier);
        for (int side : c.sides)
            for (double phi : c.phis)
                for (double mu : {1.0, 0.7, 0.5, 0.1, 0.02}) {
                    Vec3 wi = direction<Vec3>(side * mu, phi);
                    INFO(c.name << " mu_i = " << side * mu << " phi_i = " << phi);
                    CHECK(pdf_integral(bsdf, wi) == Approx(1.0).margin(1e-3));
                }
    }
}

}  // namespace test_sampling
