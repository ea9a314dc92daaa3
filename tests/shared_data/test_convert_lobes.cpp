// `fbsdf convert --tolerance` on a foreign dielectric (layerlab's
// rough_dielectric.bsdf, ../shared/data): the truncation error is measured
// against each pair's own reference (docs/format.md section 7), so the weak
// reflection lobe, 400 times dimmer than the transmitted peak of its rows,
// keeps the orders it needs.

#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <fourierbsdf/fourierbsdf.hpp>
#include <fourierbsdf/build/truncate.hpp>

namespace test_convert_lobes {

namespace {

struct Vec {
    double x, y, z;
};

Vec dir(double z, double phi) {
    const double s = std::sqrt(std::max(0.0, 1.0 - z * z));
    return {s * std::cos(phi), s * std::sin(phi), z};
}

}  // namespace

TEST_CASE("convert --tolerance 1e-3 keeps a dielectric's reflection lobes", "[shared][convert]") {
    const fbsdf::Table in =
        fbsdf::Table::load(std::string(FBSDF_SHARED_DATA_DIR) + "/rough_dielectric.bsdf");
    const std::vector<double> peaks = fbsdf::table_peaks(in);
    fbsdf::RetruncateOptions o;
    o.tolerance = 1e-3;
    const fbsdf::Table out = fbsdf::Table::from_data(fbsdf::retruncate(in, o, peaks), "cut");
    REQUIRE(fbsdf::conversion_error(in, out, peaks, o.floor).max_relative <= o.tolerance);
    REQUIRE(out.coeff_count() < in.coeff_count());  // it did cut
    fbsdf::BSDF<double> a(in), b(out);
    // The L1 difference of each lobe over random pairs (uniform in solid
    // angle, |z| >= 0.1), relative to the lobe's L1 in the original.
    for (int lobe = 0; lobe < 4; ++lobe) {
        const double si = lobe < 2 ? 1.0 : -1.0, so = (lobe == 0 || lobe == 3) ? 1.0 : -1.0;
        std::mt19937 rng(41u + unsigned(lobe));
        std::uniform_real_distribution<double> u(0.0, 1.0);
        double sum = 0.0, diff = 0.0;
        for (int k = 0; k < 20000; ++k) {
            const Vec wi = dir(si * (0.1 + 0.9 * u(rng)), 2 * fbsdf::kPi * u(rng));
            const Vec wo = dir(so * (0.1 + 0.9 * u(rng)), 2 * fbsdf::kPi * u(rng));
            const double x = a.eval(wi, wo)[0], y = b.eval(wi, wo)[0];
            sum += x;
            diff += std::abs(x - y);
        }
        INFO("lobe " << lobe << " (0, 2: reflection top, bottom; 1, 3: transmission)");
        REQUIRE(sum > 0.0);
        CHECK(diff / sum <= 0.02);
    }
}

}  // namespace test_convert_lobes
