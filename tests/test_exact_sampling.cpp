// Sampling stays exact on the foreign files of ../shared/data, which ring
// (the density of sample() is exact on tables that ring, docs/sampling.md):
// chi-square of sample() against pdf() at incident cosines 0.9,
// 0.4 and 0.05, and pdf integrating to 1. Skipped, with a warning, when the
// folder is absent.
//
// Chi-square: 2e5 samples per case, 20 x 40 cells over (cos theta_o, phi_o)
// (the figures quoted in the issue for the other implementations), fixed
// seeds, overall significance 0.01 over all cases of this file (Sidak).

#include <catch2/catch.hpp>

#include <fstream>
#include <string>
#include <vector>

#include "support/chi2.hpp"

namespace test_exact_sampling {

using namespace fbsdf_test;

namespace {

struct FileCase {
    const char *file;
    std::vector<double> phis;
    std::vector<int> sides;
};

const std::vector<FileCase> &file_cases() {
    static const std::vector<FileCase> c = {
        {"roughgold_alpha_0.2.bsdf", {0.3}, {1}},
        {"coated_gold.bsdf", {0.3}, {1}},
        {"rough_dielectric.bsdf", {0.3}, {1, -1}},
        {"aniso_gold_rgb_a0.2_0.4.bsdf", {0.3, 1.9}, {1}},
    };
    return c;
}
const double kCosines[] = {0.9, 0.4, 0.05};
constexpr int kCases = 3 * (1 + 1 + 2 + 2);

bool data_present(const std::string &path) { return std::ifstream(path).good(); }

}  // namespace

TEST_CASE("chi-square on the shared reference files (which ring)", "[ringing][chi2][shared]") {
    const std::string dir = FBSDF_SHARED_DATA_DIR;
    if (!data_present(dir + "/roughgold_alpha_0.2.bsdf")) {
        WARN("SKIPPED: " << dir << " is absent");
        return;
    }
    const double alpha = sidak(0.01, kCases);
    uint64_t seed = 90210;
    for (const FileCase &fc : file_cases()) {
        const fbsdf::Table table = fbsdf::Table::load(dir + "/" + fc.file);
        fbsdf::BSDF<double> bsdf(table, fbsdf::Density::fourier);
        for (int side : fc.sides)
            for (double phi : fc.phis)
                for (double mu : kCosines) {
                    const Vec3 wi = direction<Vec3>(side * mu, phi);
                    const Chi2Result r = chi2_test(bsdf, wi, 200000, ++seed, 20, 40, 6);
                    INFO(fc.file << " mu_i = " << side * mu << " phi_i = " << phi << ": "
                                 << r.describe() << " (alpha per case " << alpha << ")");
                    CHECK(r.problem.empty());
                    CHECK(r.p_value > alpha);
                    // 6 x 6 x 64 points per cell still leave ~3e-3 of quadrature
                    // error on coated_gold's grazing lobe; the 1e-3 normalisation
                    // is asserted on the ringing tables (test_ringing.cpp).
                    CHECK(r.expected_total == Approx(1.0).margin(5e-3));
                }
    }
}

}  // namespace test_exact_sampling
