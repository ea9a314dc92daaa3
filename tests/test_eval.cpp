// eval / pdf / eval_pdf on tables built in code (tests/support/test_tables.hpp):
// exact at node pairs, exact for a spline-reproducible closed form, same
// results through every vector type and the angle-level API.

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <utility>
#include <vector>

#include <glm/vec3.hpp>

#include "support/chi2.hpp"
#include "support/test_tables.hpp"

namespace test_eval {

using namespace fbsdf_test;

namespace {

// The closed form F = R * P of a LobeTable at table-convention angles.
double closed_form(const LobeTable &t, double radial, double phi_i, double phi_o) {
    return radial * eval_terms(t.terms, phi_o + phi_i, phi_o - phi_i);
}

// Magnitude of a LobeTable's terms: coefficients are stored as float, so
// errors scale with R * sum |amp|.
double term_scale(const LobeTable &t) {
    double s = 0;
    for (const Term &x : t.terms)
        s += std::fabs(x.amp);
    return s;
}

// Y, R, B of a 3-channel LobeTable -> R, G, B as the library converts them.
void expected_rgb(double y, const LobeTable &t, double out[3]) {
    double r = y * t.r_over_y, b = y * t.b_over_y;
    double g = 1.39829 * y - 0.100913 * b - 0.297375 * r;
    out[0] = r;
    out[1] = g;
    out[2] = b;
    if (y <= 0)
        out[0] = out[1] = out[2] = 0;
}

}  // namespace

TEMPLATE_TEST_CASE("eval at exact node pairs equals the stored series", "[eval]", float, double) {
    // (Anisotropic pairs of fewer than eight orders too: their rows go
    // through the masked window below each row.)
    for (const LobeTable &lt : {iso_reflection_table(1), aniso_reflection_table(3),
                                aniso_reflection_table(3, 4), aniso_reflection_table(1, 5),
                                transmissive_table(3)}) {
        fbsdf::Table table = lt.table();
        fbsdf::BSDF<TestType> bsdf(table);
        const double tol = (sizeof(TestType) == 4 ? 1e-5 : 1e-6) * term_scale(lt);
        std::mt19937_64 rng(6);
        std::uniform_real_distribution<double> u(0.0, 2 * kPi);
        int n = table.node_count();
        for (int i = 0; i < n; ++i)
            for (int o = 0; o < n; o += 3) {
                // A doubled zero node: the spline takes the second copy.
                if (i + 1 < n && lt.nodes[i] == 0.0f && lt.nodes[i + 1] == 0.0f)
                    continue;
                if (o + 1 < n && lt.nodes[o] == 0.0f && lt.nodes[o + 1] == 0.0f)
                    continue;
                double phi_i = u(rng), phi_o = u(rng);
                double y = closed_form(lt, lt.radial(i, o), phi_i, phi_o);
                auto v = bsdf.eval_table(TestType(lt.nodes[i]), TestType(phi_i),
                                         TestType(lt.nodes[o]), TestType(phi_o));
                double e[3];
                if (table.channels() == 1)
                    e[0] = e[1] = e[2] = std::max(0.0, y);
                else
                    expected_rgb(y, lt, e);
                for (int c = 0; c < 3; ++c)
                    REQUIRE(double(v[c]) == Approx(e[c]).margin(tol * lt.radial(i, o)));
            }
    }
}

TEMPLATE_TEST_CASE("eval of a bilinear closed-form lobe matches it between nodes", "[eval]",
                   float, double) {
    LobeTable lt = bilinear_table(1);
    fbsdf::Table table = lt.table();
    fbsdf::BSDF<TestType> bsdf(table);
    const double tol = (sizeof(TestType) == 4 ? 1e-5 : 1e-6) * term_scale(lt);
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int k = 0; k < 5000; ++k) {
        double mu_i = u(rng), mu_o = u(rng), phi_i = (u(rng) + 1) * kPi, phi_o = (u(rng) + 1) * kPi;
        double y = closed_form(lt, bilinear(mu_i, mu_o), phi_i, phi_o);
        auto v = bsdf.eval_table(TestType(mu_i), TestType(phi_i), TestType(mu_o), TestType(phi_o));
        REQUIRE(double(v[0]) == Approx(std::max(0.0, y)).margin(tol));
        // The same query in the API convention: wi, and wo = -(direction of mu_o, phi_o).
        Vec3 wi = direction<Vec3>(mu_i, phi_i), wo = direction<Vec3>(-mu_o, phi_o + kPi);
        auto w = bsdf.eval(wi, wo);
        REQUIRE(double(w[0]) == Approx(double(v[0])).margin(10 * tol));
    }
}

TEST_CASE("GLM vectors, plain structs, float and double give the same answers", "[eval]") {
    fbsdf::Table table = aniso_reflection_table(3).table();
    fbsdf::BSDF<float> bf(table);
    fbsdf::BSDF<double> bd(table);
    std::mt19937_64 rng(8);
    for (int k = 0; k < 2000; ++k) {
        double mi = uniform01<double>(rng), mo = uniform01<double>(rng);
        double pi = 2 * kPi * uniform01<double>(rng), po = 2 * kPi * uniform01<double>(rng);
        Vec3 wi = direction<Vec3>(mi, pi), wo = direction<Vec3>(mo, po);
        glm::vec3 gi(float(wi.x), float(wi.y), float(wi.z)), go(float(wo.x), float(wo.y), float(wo.z));
        glm::dvec3 di(wi.x, wi.y, wi.z), dout(wo.x, wo.y, wo.z);
        Vec3f fi{float(wi.x), float(wi.y), float(wi.z)}, fo{float(wo.x), float(wo.y), float(wo.z)};
        auto a = bd.eval_pdf(wi, wo);
        auto b = bd.eval_pdf(di, dout);
        auto c = bf.eval_pdf(gi, go);
        auto d = bf.eval_pdf(fi, fo);
        double scale = 1e-4 * (1 + double(a.value[0]));
        for (int ch = 0; ch < 3; ++ch) {
            REQUIRE(double(b.value[ch]) == double(a.value[ch]));
            REQUIRE(double(c.value[ch]) == Approx(double(a.value[ch])).margin(scale));
            REQUIRE(double(c.value[ch]) == double(d.value[ch]));
        }
        REQUIRE(double(c.pdf) == Approx(a.pdf).margin(1e-4 * (1 + a.pdf)));
        // eval_pdf is eval and pdf in one interpolation.
        auto e = bd.eval(wi, wo);
        for (int ch = 0; ch < 3; ++ch)
            REQUIRE(double(e[ch]) == Approx(double(a.value[ch])).epsilon(1e-12).margin(1e-300));
        REQUIRE(bd.pdf(wi, wo) == Approx(a.pdf).epsilon(1e-12).margin(1e-300));
        // Angle-level API.
        auto g = bd.eval_angles(mi, pi, mo, po);
        REQUIRE(double(g[0]) == Approx(double(a.value[0])).margin(1e-9));
        REQUIRE(bd.pdf_angles(mi, pi, mo, po) == Approx(a.pdf).margin(1e-9));
        // Directions need not be normalized.
        Vec3 wi2{3 * wi.x, 3 * wi.y, 3 * wi.z};
        REQUIRE(double(bd.eval(wi2, wo)[0]) == Approx(double(a.value[0])).margin(1e-9));
    }
}

TEST_CASE("radiance_scale is 1 in reflection and eta^-2 / eta^2 in transmission", "[eval]") {
    fbsdf::Table table = transmissive_table(1).table();
    fbsdf::BSDF<double> b(table);
    Vec3 up{0, 0.3, 0.9}, up2{0.2, 0, 0.5}, down{0.1, 0.1, -0.9};
    CHECK(b.radiance_scale(up, up2) == 1.0);
    CHECK(b.radiance_scale(up, down) == Approx(1.0 / (1.5 * 1.5)));
    CHECK(b.radiance_scale(down, up) == Approx(1.5 * 1.5));
}

TEST_CASE("isotropic tables depend on the azimuths only through their difference", "[eval]") {
    fbsdf::Table table = iso_reflection_table(1).table();
    fbsdf::BSDF<double> b(table);
    std::mt19937_64 rng(9);
    for (int k = 0; k < 500; ++k) {
        double mi = uniform01<double>(rng), mo = uniform01<double>(rng);
        double pi = 2 * kPi * uniform01<double>(rng), dp = 2 * kPi * uniform01<double>(rng);
        double rot = 2 * kPi * uniform01<double>(rng);
        auto a = b.eval_angles(mi, pi, mo, pi + dp);
        auto c = b.eval_angles(mi, pi + rot, mo, pi + dp + rot);
        REQUIRE(double(a[0]) == Approx(double(c[0])).margin(1e-9));
    }
}

TEST_CASE("float eval of a sharp isotropic lobe keeps its high orders' phase", "[eval]") {
    // A Fejer kernel of 300 orders in phi_d. Near its peak (phi_d near 0 or
    // pi, where cos phi_d is flat) float queries must agree with double ones
    // to about the float directions' precision times the order: an error e
    // in the cosines' frequency cos 8 phi_d shifts order d's phase by about
    // d e / (64 phi_d) (detail/query/series.inl, cosine_start), 1e-5 .. 1e-4
    // of the value where e is a float's rounding.
    const int order = 300;
    fbsdf::Table table = iso_reflection_table(3, order).table();
    fbsdf::BSDF<float> bf(table);
    fbsdf::BSDF<double> bd(table);
    std::mt19937_64 rng(31);
    std::vector<std::pair<fbsdf::Spectrum<double>, fbsdf::Spectrum<float>>> values;
    double peak = 0;
    for (int k = 0; k < 4000; ++k) {
        const double mi = 0.2 + 0.75 * uniform01<double>(rng);
        const double mo = 0.2 + 0.75 * uniform01<double>(rng);
        const double pi = 2 * kPi * uniform01<double>(rng);
        // Within 0.02 of the peak, mostly much closer.
        const double off = 0.02 * std::pow(uniform01<double>(rng), 3) * (k % 2 ? 1 : -1);
        for (double po : {pi + off, pi + kPi + off}) {
            const Vec3 wi = direction<Vec3>(mi, pi), wo = direction<Vec3>(mo, po);
            const Vec3f fi{float(wi.x), float(wi.y), float(wi.z)},
                fo{float(wo.x), float(wo.y), float(wo.z)};
            // The double query of the float directions: the exact answer for them.
            const Vec3 di{fi.x, fi.y, fi.z}, dout{fo.x, fo.y, fo.z};
            values.push_back({bd.eval(di, dout), bf.eval(fi, fo)});
            peak = std::max(peak, double(values.back().first[0]));
        }
    }
    double worst = 0;
    int checked = 0;
    for (const auto &v : values) {
        if (!(double(v.first[0]) > 0.4 * peak))
            continue;
        for (int ch = 0; ch < 3; ++ch)
            worst = std::max(worst, std::fabs(double(v.second[ch]) - double(v.first[ch])) /
                                        double(v.first[ch]));
        ++checked;
    }
    INFO("largest relative difference " << worst << " over " << checked << " queries");
    REQUIRE(checked > 200);
    REQUIRE(worst < 2e-5);
}
}  // namespace test_eval
