// The analytic models of build/analytic.hpp, the ground truth of `fbsdf make`:
// normalization of the distributions, Fresnel limits, reciprocity, energy.

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <random>

#include <fourierbsdf/build/analytic.hpp>

namespace test_analytic {

namespace {

namespace an = fbsdf::analytic;
using an::kPi;

an::Vec3 sph(double theta, double phi) {
    return {std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta)};
}

an::Vec3 random_dir(std::mt19937 &rng, bool upper) {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    double z = 0.05 + 0.95 * u(rng);
    double s = std::sqrt(1 - z * z), p = 2 * kPi * u(rng);
    return {s * std::cos(p), s * std::sin(p), upper ? z : -z};
}

// Integral over the upper hemisphere of g(m) d omega, in theta with a
// substitution that concentrates points near the pole (narrow lobes):
// theta = (pi/2) v^2.
template <class G>
double hemisphere_integral(const G &g, int nt = 1500, int np = 96) {
    double sum = 0;
    for (int a = 0; a < nt; ++a) {
        double v = (a + 0.5) / nt, theta = 0.5 * kPi * v * v, dtheta = kPi * v / nt;
        for (int b = 0; b < np; ++b) {
            double phi = 2 * kPi * (b + 0.5) / np;
            sum += g(sph(theta, phi)) * std::sin(theta) * dtheta * (2 * kPi / np);
        }
    }
    return sum;
}

}  // namespace

TEST_CASE("microfacet distributions are normalized", "[analytic]") {
    for (auto type : {an::Distribution::GGX, an::Distribution::Beckmann})
        for (auto a : {std::pair<double, double>{0.1, 0.1}, {0.3, 0.3}, {0.1, 0.4}, {0.6, 0.2}}) {
            an::Microfacet mf{type, a.first, a.second};
            double integral = hemisphere_integral([&](const an::Vec3 &m) { return mf.D(m) * m.z; });
            INFO(an::distribution_name(type) << " " << a.first << " x " << a.second);
            // GGX's tail beyond the grid is O(alpha^2 (pi/2 - theta)^2): 1e-3.
            REQUIRE(integral == Approx(1.0).epsilon(2e-3));
        }
}

TEST_CASE("Fresnel terms have their closed-form limits", "[analytic]") {
    // Conductor at normal incidence: ((n - 1)^2 + k^2) / ((n + 1)^2 + k^2).
    for (auto nk : {std::pair<double, double>{0.18, 3.42}, {1.35, 7.47}, {3.1, 3.3}}) {
        double n = nk.first, k = nk.second;
        double expect = ((n - 1) * (n - 1) + k * k) / ((n + 1) * (n + 1) + k * k);
        REQUIRE(an::fresnel_conductor(1.0, n, k) == Approx(expect).epsilon(1e-12));
        REQUIRE(an::fresnel_conductor(0.0, n, k) == Approx(1.0).epsilon(1e-12));
    }
    REQUIRE(an::fresnel_conductor(0.4, 0.0, std::numeric_limits<double>::infinity()) == 1.0);
    // Dielectric: ((eta - 1) / (eta + 1))^2 at normal incidence, from either side.
    for (double eta : {1.33, 1.5, 2.4}) {
        double r0 = (eta - 1) * (eta - 1) / ((eta + 1) * (eta + 1));
        REQUIRE(an::fresnel_dielectric(1.0, eta) == Approx(r0).epsilon(1e-12));
        REQUIRE(an::fresnel_dielectric(-1.0, eta) == Approx(r0).epsilon(1e-12));
        // Total internal reflection beyond the critical angle, from inside.
        double critical = std::sqrt(1 - 1 / (eta * eta));
        REQUIRE(an::fresnel_dielectric(-0.99 * critical, eta) == 1.0);
        REQUIRE(an::fresnel_dielectric(-1.01 * critical, eta) < 1.0);
        // Snell pairs reflect the same from both sides.
        double ci = 0.7, si = std::sqrt(1 - ci * ci), st = si / eta, ct = std::sqrt(1 - st * st);
        REQUIRE(an::fresnel_dielectric(ci, eta) ==
                Approx(an::fresnel_dielectric(-ct, eta)).epsilon(1e-12));
    }
}

TEST_CASE("the models are reciprocal", "[analytic]") {
    std::mt19937 rng(4);
    an::Conductor cu;
    an::find_metal("cu", cu.eta, cu.k);  // names are case-insensitive
    cu.alpha_u = 0.15;
    cu.alpha_v = 0.4;
    an::Dielectric glass;
    glass.alpha = 0.25;
    glass.eta = 1.5;
    for (int k = 0; k < 5000; ++k) {
        an::Vec3 wi = random_dir(rng, true), wo = random_dir(rng, k % 2 == 0);
        if (k % 2 == 0) {
            // f |wo.z| / |wo.z| symmetric: F(wi, wo) / |wo.z| = F(wo, wi) / |wi.z|.
            for (auto dist : {an::Distribution::GGX, an::Distribution::Beckmann}) {
                cu.distribution = dist;
                auto a = cu.eval(wi, wo), b = cu.eval(wo, wi);
                for (int c = 0; c < 3; ++c)
                    REQUIRE(a[c] / wo.z == Approx(b[c] / wi.z).epsilon(1e-10).margin(1e-14));
            }
        }
        // Generalized reciprocity f(wi, wo) / n(wo)^2 = f(wo, wi) / n(wi)^2.
        auto n2 = [&](const an::Vec3 &w) { return w.z < 0 ? glass.eta * glass.eta : 1.0; };
        double a = glass.eval(wi, wo)[0] / std::abs(wo.z) / n2(wo);
        double b = glass.eval(wo, wi)[0] / std::abs(wi.z) / n2(wi);
        REQUIRE(a == Approx(b).epsilon(1e-9).margin(1e-14));
    }
}

TEST_CASE("a k -> infinity conductor never reflects more than it receives", "[analytic]") {
    for (auto dist : {an::Distribution::GGX, an::Distribution::Beckmann})
        for (double alpha : {0.05, 0.2, 0.5, 1.0})
            for (double zi : {1.0, 0.7, 0.3, 0.1}) {
                an::Conductor mirror;  // eta 0, k = infinity: F = 1
                mirror.distribution = dist;
                mirror.alpha_u = mirror.alpha_v = alpha;
                an::Vec3 wi{std::sqrt(1 - zi * zi), 0.0, zi};
                // albedo = int F(wi, wo) d omega_o with d omega_o = 4 |wo.h| d omega_h:
                // integrated over half vectors, where the lobe is compact.
                double albedo = hemisphere_integral([&](const an::Vec3 &h) {
                    double c = an::dot(wi, h);
                    if (c <= 0)
                        return 0.0;
                    an::Vec3 wo{2 * c * h.x - wi.x, 2 * c * h.y - wi.y, 2 * c * h.z - wi.z};
                    if (wo.z <= 0)
                        return 0.0;
                    return mirror.eval(wi, wo)[0] * 4.0 * c;
                });
                INFO(an::distribution_name(dist) << " alpha " << alpha << " wi.z " << zi);
                REQUIRE(albedo <= 1.0 + 1e-3);  // quadrature error
                REQUIRE(albedo > 0.3);
            }
}

TEST_CASE("Lambert reflects its albedo and rejects bad directions", "[analytic]") {
    an::Lambert l;
    l.albedo = {0.2, 0.5, 0.9};
    an::Vec3 wi{0.3, 0.1, std::sqrt(1 - 0.1)};
    double albedo = hemisphere_integral([&](const an::Vec3 &wo) { return l.eval(wi, wo)[2]; },
                                        400, 32);
    REQUIRE(albedo == Approx(0.9).epsilon(1e-4));
    an::Vec3 below{0.0, 0.0, -1.0};
    REQUIRE(l.eval(wi, below)[0] == 0.0);
    an::Vec3 nan{std::nan(""), 0.0, 1.0}, zero{0.0, 0.0, 0.0};
    an::Conductor c;
    for (const an::Vec3 &bad : {nan, zero}) {
        REQUIRE(l.eval(wi, bad)[0] == 0.0);
        REQUIRE(c.eval(bad, wi)[1] == 0.0);
        REQUIRE(an::Dielectric().eval(wi, bad)[0] == 0.0);
    }
    an::RGB eta, k;
    REQUIRE(an::find_metal("Au", eta, k));
    REQUIRE_FALSE(an::find_metal("unobtainium", eta, k));
}

TEST_CASE("a dielectric's continued transmission equals it wherever it is not 0",
          "[analytic]") {
    // eval_continued (what the projection samples next to the horizon of the
    // generalized half vector) differs from eval only where eval is 0, and
    // there, for GGX, it continues the value eval jumps from (D(horizontal)).
    std::mt19937 rng(9);
    an::Dielectric glass;
    glass.alpha = 0.3;
    glass.eta = 1.33;
    int continued = 0;
    for (auto dist : {an::Distribution::GGX, an::Distribution::Beckmann}) {
        glass.distribution = dist;
        for (int k = 0; k < 20000; ++k) {
            const an::Vec3 wi = random_dir(rng, k % 2 == 0), wo = random_dir(rng, k % 3 == 0);
            const double v = glass.eval(wi, wo)[0], c = glass.eval_continued(wi, wo)[0];
            if (v > 0.0 || wi.z * wo.z > 0.0)
                REQUIRE(c == v);
            else if (c > 0.0)
                ++continued;
        }
    }
    REQUIRE(continued > 100);
    // Across the horizon (top -> bottom: mu_o = -mu_i / eta) the continuation
    // is continuous where eval jumps: wo at the refracted azimuth, just on
    // either side.
    glass.distribution = an::Distribution::GGX;
    const double mu_i = 0.8, s_i = std::sqrt(1.0 - mu_i * mu_i);
    const an::Vec3 wi{s_i, 0.0, mu_i};
    auto wo_at = [&](double mu) {
        const double s = std::sqrt(1.0 - mu * mu);
        return an::Vec3{-s, 0.0, -mu};
    };
    const double h = mu_i / glass.eta, d = 1e-7;
    const double inside = glass.eval(wi, wo_at(h + d))[0];
    REQUIRE(inside > 0.0);
    REQUIRE(glass.eval(wi, wo_at(h - d))[0] == 0.0);
    REQUIRE(glass.eval_continued(wi, wo_at(h - d))[0] == Approx(inside).epsilon(1e-4));
}

}  // namespace test_analytic
