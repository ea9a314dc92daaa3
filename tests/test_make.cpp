// Tables made from the analytic models (build/project.hpp) against the models
// themselves (build/analytic.hpp): accuracy within the errors docs/make.md
// states (measured by build/model_check.hpp), reciprocity, energy, the exact Lambert table.

#include <catch2/catch.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include <fourierbsdf/build/analytic.hpp>
#include <fourierbsdf/bsdf.hpp>
#include <fourierbsdf/build/model_check.hpp>
#include <fourierbsdf/build/project.hpp>

namespace test_make {

namespace {

namespace an = fbsdf::analytic;

struct V3 {
    double x, y, z;
};

V3 from_z_phi(double z, double phi) {
    double s = std::sqrt(std::max(0.0, 1.0 - z * z));
    return {s * std::cos(phi), s * std::sin(phi), z};
}

V3 normalized(V3 v) {
    double l = std::sqrt(v.x * v.x + v.y * v.y + v.z * v.z);
    return {v.x / l, v.y / l, v.z / l};
}

struct Case {
    const char *name;
    int kind;  // 0 conductor GGX, 1 conductor Beckmann, 2 dielectric, 3 anisotropic GGX
    double alpha_u, alpha_v;
    int nodes, max_order_s, max_order_d;
    double stated;  // docs/make.md, "Accuracy"
};

bool measuring() { return std::getenv("FBSDF_MEASURE") != nullptr; }

}  // namespace

TEST_CASE("made tables match their analytic models", "[make][accuracy]") {
    // The settings and stated errors of docs/make.md ("Accuracy").
    const Case cases[] = {
        {"conductor ggx 0.5", 0, 0.5, 0.5, 0, 0, 0, 0.02},
        {"conductor ggx 0.2", 0, 0.2, 0.2, 0, 0, 0, 0.01},
        {"conductor ggx 0.05", 0, 0.05, 0.05, 160, 0, 512, 0.02},
        {"conductor beckmann 0.5", 1, 0.5, 0.5, 0, 0, 0, 0.02},
        {"conductor beckmann 0.2", 1, 0.2, 0.2, 0, 0, 0, 0.01},
        {"conductor beckmann 0.05", 1, 0.05, 0.05, 160, 0, 512, 0.02},
        {"dielectric 0.5", 2, 0.5, 0.5, 0, 0, 0, 0.05},
        {"dielectric 0.2", 2, 0.2, 0.2, 0, 0, 512, 0.06},
        // (Node counts given: +12 for the grazing guards and ladders, so that
        // the Lobatto nodes stay those of 320 and 32 nodes before them.)
        {"dielectric 0.05", 2, 0.05, 0.05, 332, 0, 384, 0.08},
        {"anisotropic ggx 0.05 x 0.3", 3, 0.05, 0.3, 42, 24, 96, 0.5},
    };
    for (const Case &c : cases) {
        INFO(c.name);
        fbsdf::ProjectOptions opt;
        opt.nodes = c.nodes;
        opt.max_order_s = c.max_order_s;
        opt.max_order_d = c.max_order_d;
        double err;
        const auto t0 = std::chrono::steady_clock::now();
        if (c.kind == 2) {
            an::Dielectric m;
            m.alpha = c.alpha_u;
            m.eta = 1.5;
            opt.channels = 1;
            fbsdf::Table t = fbsdf::Table::from_data(fbsdf::project(m, opt));
            err = fbsdf::check_against_model(m, t).max_error;
        } else {
            an::Conductor m;
            an::find_metal("Au", m.eta, m.k);
            m.distribution = c.kind == 1 ? an::Distribution::Beckmann : an::Distribution::GGX;
            m.alpha_u = c.alpha_u;
            m.alpha_v = c.alpha_v;
            fbsdf::Table t = fbsdf::Table::from_data(fbsdf::project(m, opt));
            err = fbsdf::check_against_model(m, t).max_error;
        }
        if (measuring())
            std::printf("%-28s max |table - model| / P(wi) = %.3g (stated %.3g), %.1f s\n",
                        c.name, err, c.stated,
                        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
                            .count());
        CHECK(err <= c.stated);
    }
}

TEST_CASE("a Lambert table equals albedo cos / pi", "[make]") {
    an::Lambert m;
    m.albedo = {0.8, 0.45, 0.1};
    fbsdf::Table t = fbsdf::Table::from_data(fbsdf::project(m, fbsdf::ProjectOptions()));
    fbsdf::BSDF<double> b(t);
    std::mt19937 rng(9);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int k = 0; k < 20000; ++k) {
        double zi = (u(rng) < 0.5 ? 1 : -1) * (0.2 + 0.8 * u(rng));
        double zo = (u(rng) < 0.5 ? 1 : -1) * (0.2 + 0.8 * u(rng));
        V3 wi = from_z_phi(zi, 2 * fbsdf::kPi * u(rng)), wo = from_z_phi(zo, 2 * fbsdf::kPi * u(rng));
        auto v = b.eval(wi, wo);
        for (int c = 0; c < 3; ++c) {
            double expect = zi * zo > 0 ? m.albedo[c] * std::abs(zo) / fbsdf::kPi : 0.0;
            REQUIRE(std::abs(v[c] - expect) <= 1e-4);
        }
    }
}

TEST_CASE("made tables are reciprocal", "[make]") {
    // f(wi, wo) |wi.z| |wo.z| / n(wo)^2 is symmetric (n = index on a side);
    // each value carries the table's error e P, so the two sides differ by at
    // most e (P(wi) |wi.z| + P(wo) |wo.z|) with the stated e of docs/make.md.
    an::Conductor gold;
    an::find_metal("Au", gold.eta, gold.k);
    gold.alpha_u = gold.alpha_v = 0.3;
    an::Dielectric glass;
    glass.alpha = 0.3;
    glass.eta = 1.5;
    fbsdf::ProjectOptions opt;
    fbsdf::Table tg = fbsdf::Table::from_data(fbsdf::project(gold, opt));
    opt.channels = 1;
    opt.nodes = 120;
    fbsdf::Table td = fbsdf::Table::from_data(fbsdf::project(glass, opt));
    std::mt19937 rng(17);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int which = 0; which < 2; ++which) {
        const fbsdf::Table &t = which ? td : tg;
        const double eta = which ? glass.eta : 1.0, stated = which ? 0.05 : 0.02;
        fbsdf::BSDF<double> b(t);
        // P(w): the table's largest value from w over a dense set of directions.
        auto peak = [&](const V3 &w) {
            double p = 0;
            for (int k = 0; k < 400; ++k) {
                double z = -1.0 + 2.0 * (k / 20 + 0.5) / 20.0;
                V3 o = from_z_phi(z, 2 * fbsdf::kPi * (k % 20) / 20.0);
                p = std::max(p, b.eval(w, o)[1]);
            }
            V3 mirror{-w.x, -w.y, w.z};
            return std::max(p, b.eval(w, mirror)[1]);
        };
        int compared = 0;
        for (int k = 0; k < 300; ++k) {
            double zi = (which && u(rng) < 0.5 ? -1 : 1) * (0.25 + 0.75 * u(rng));
            double zo = (which && u(rng) < 0.5 ? -1 : 1) * (0.25 + 0.75 * u(rng));
            V3 wi = from_z_phi(zi, 2 * fbsdf::kPi * u(rng));
            V3 wo = from_z_phi(zo, 2 * fbsdf::kPi * u(rng));
            if (k % 2)  // near the mirror direction
                wo = normalized({-wi.x + 0.2 * (u(rng) - 0.5), -wi.y + 0.2 * (u(rng) - 0.5), wi.z});
            if (std::abs(wo.z) < 0.25)
                continue;
            if (which && (fbsdf::near_model_feature(wi, wo, eta) ||
                          fbsdf::near_model_feature(wo, wi, eta)))
                continue;
            auto n2 = [&](const V3 &w) { return w.z < 0 ? eta * eta : 1.0; };
            double a = b.eval(wi, wo)[1] * std::abs(wi.z) / n2(wo);
            double c = b.eval(wo, wi)[1] * std::abs(wo.z) / n2(wi);
            double bound = stated * (peak(wi) * std::abs(wi.z) / n2(wo) +
                                     peak(wo) * std::abs(wo.z) / n2(wi));
            INFO("table " << which << " wi.z " << wi.z << " wo.z " << wo.z);
            REQUIRE(std::abs(a - c) <= bound);
            ++compared;
        }
        REQUIRE(compared > 100);
    }
}

TEST_CASE("the albedo of a k -> infinity conductor table never exceeds 1", "[make]") {
    for (double alpha : {0.1, 0.3, 0.6}) {
        for (auto dist : {an::Distribution::GGX, an::Distribution::Beckmann}) {
            an::Conductor mirror;  // default eta 0, k = infinity: F = 1
            mirror.alpha_u = mirror.alpha_v = alpha;
            mirror.distribution = dist;
            fbsdf::ProjectOptions opt;
            opt.channels = 1;
            opt.nodes = 60;  // 24 Lobatto intervals a side (48 nodes without the guards: 23)
            fbsdf::Table t = fbsdf::Table::from_data(fbsdf::project(mirror, opt));
            // The table's own albedo at each incident node: 2 pi times the
            // integral of its spline over mu_o (the last CDF entry).
            double best = 0;
            for (int i = 0; i < t.node_count(); ++i) {
                double albedo = 2 * fbsdf::kPi * fbsdf::detail::table_state(t).cdf(i, t.node_count() - 1)[0];
                INFO("alpha " << alpha << " mu_i " << t.nodes()[i]);
                REQUIRE(albedo <= 1.0 + fbsdf::automatic_tolerance(mirror));  // docs/make.md: within it
                best = std::max(best, albedo);
            }
            // ... and the table is not trivially dark: single scattering keeps
            // most of the energy at these roughnesses.
            REQUIRE(best > 0.7);
        }
    }
}

TEST_CASE("projection reports and bounds its truncation", "[make]") {
    an::Conductor gold;
    an::find_metal("Au", gold.eta, gold.k);
    gold.alpha_u = gold.alpha_v = 0.3;
    fbsdf::ProjectOptions opt;
    opt.nodes = 32;
    opt.max_order_d = 2048;  // no cap below what the tolerance asks
    // (The rows at the grazing guards, mu = 1e-4, have lobes of azimuthal
    // width ~ alpha mu that any cap stops: this test is about the cut.)
    opt.grazing_guards = false;
    double previous_coeffs = 1e300;
    for (double tol : {1e-4, 1e-3, 1e-2}) {
        opt.tolerance = tol;
        fbsdf::ProjectReport rep;
        fbsdf::TableData d = fbsdf::project(gold, opt, &rep);
        REQUIRE(rep.max_truncation_error <= tol);
        REQUIRE(double(d.coeffs.size()) < previous_coeffs);  // looser tolerance, fewer terms
        previous_coeffs = double(d.coeffs.size());
        REQUIRE(d.metadata.find("\"tolerance\"") != std::string::npos);
    }
    REQUIRE_THROWS_AS(fbsdf::project(gold, [] {
                          fbsdf::ProjectOptions o;
                          o.nodes = 7;
                          return o;
                      }()),
                      fbsdf::Error);
}

TEST_CASE("made dielectrics match their model in every lobe at the default tolerance",
          "[make][accuracy][lobes]") {
    // Each lobe on its own (model_check.hpp, check_lobes): reflection and
    // transmission from both sides, 3000 random pairs each with both
    // |cos| >= 0.3 (fixed seed). Truncation against the row's largest value
    // (the rule before) left the reflection lobe, 400 times dimmer than the
    // transmitted peak of its rows, a median error of 76 %. At alpha 0.5 the
    // reflection below (total internal reflection beyond a cusp the order cap
    // cannot resolve) had a p90 of 9 % (GGX) and 16 % (Beckmann) before the
    // taper of capped pairs (truncate.hpp), and Beckmann's transmission 5.6 %
    // before the dielectric's minimum node count (project.hpp).
    struct DielectricCase {
        an::Distribution dist;
        double alpha, eta;
    };
    for (const DielectricCase &dc : {DielectricCase{an::Distribution::GGX, 0.3, 1.5},
                                     DielectricCase{an::Distribution::Beckmann, 0.3, 1.5},
                                     DielectricCase{an::Distribution::GGX, 0.5, 1.33},
                                     DielectricCase{an::Distribution::Beckmann, 0.5, 1.33}}) {
        const an::Distribution dist = dc.dist;
        an::Dielectric m;
        m.distribution = dist;
        m.alpha = dc.alpha;
        m.eta = dc.eta;
        fbsdf::ProjectOptions opt;  // automatic tolerance, nodes and orders
        opt.channels = 1;
        const fbsdf::Table t = fbsdf::Table::from_data(fbsdf::project(m, opt));
        const fbsdf::LobeCheck c = fbsdf::check_lobes(m, t);
        for (int k = 0; k < 4; ++k) {
            const fbsdf::LobeError &e = c.lobe[k];
            INFO(an::distribution_name(dist) << " alpha " << dc.alpha << " eta " << dc.eta << ", "
                                             << fbsdf::lobe_name(k) << ": median " << e.median
                                             << ", p90 " << e.p90 << ", L1 " << e.l1 << " over "
                                             << e.pairs << " pairs");
            if (measuring())
                std::printf("dielectric %-8s alpha %.2f eta %.2f %-26s median %.4f p90 %.4f L1 "
                            "%.4f (%ld pairs)\n",
                            an::distribution_name(dist), dc.alpha, dc.eta, fbsdf::lobe_name(k),
                            e.median, e.p90, e.l1, e.pairs);
            REQUIRE(e.pairs > 500);
            CHECK(e.median <= 0.01);
            CHECK(e.p90 <= 0.05);
            CHECK(e.l1 <= 0.02);
        }
    }
}

TEST_CASE("made GGX dielectrics match their model under the plain relative error",
          "[make][accuracy][lobes]") {
    // The same pairs as above (check_lobes) under |table - model| / model,
    // without the floor, pairs where the model is 0 left out: the measure an
    // outside check (Mitsuba 3's roughdielectric) most likely takes. The
    // transmissions at eta 1.33 are the hardest of the 24 tables of
    // docs/make.md ("Per lobe"): before the continuation across the horizon
    // of the generalized half vector (analytic.hpp, project.hpp), the
    // tolerance 1e-5 and the floor 1e-4, their 90th percentiles were 10.3 %
    // (alpha 0.3) and 7.0 % (alpha 0.5).
    for (const double alpha : {0.3, 0.5}) {
        an::Dielectric m;
        m.distribution = an::Distribution::GGX;
        m.alpha = alpha;
        m.eta = 1.33;
        fbsdf::ProjectOptions opt;  // automatic tolerance, floor, nodes and orders
        opt.channels = 1;
        const fbsdf::Table t = fbsdf::Table::from_data(fbsdf::project(m, opt));
        const fbsdf::LobeCheck c = fbsdf::check_lobes(m, t);
        for (int k = 0; k < 4; ++k) {
            const fbsdf::LobeError &e = c.lobe[k];
            INFO("GGX alpha " << alpha << " eta 1.33, " << fbsdf::lobe_name(k) << ": plain median "
                              << e.plain_median << ", p90 " << e.plain_p90 << " over " << e.pairs
                              << " pairs");
            if (measuring())
                std::printf("dielectric ggx alpha %.2f eta 1.33 %-26s plain median %.4f p90 %.4f "
                            "(%ld pairs)\n",
                            alpha, fbsdf::lobe_name(k), e.plain_median, e.plain_p90, e.pairs);
            REQUIRE(e.pairs > 500);
            CHECK(e.plain_median <= 0.01);
            CHECK(e.plain_p90 <= 0.05);
        }
    }
}

TEST_CASE("a made Lambert table keeps its value at grazing incidence", "[make][grazing]") {
    // The grazing guards (project.hpp, docs/make.md): without them the table
    // fell to 0 within the first node segment next to mu = 0, 33 % too dark
    // at mu_i = 0.03.
    an::Lambert m;
    m.albedo = {0.5, 0.5, 0.5};
    const fbsdf::Table t = fbsdf::Table::from_data(fbsdf::project(m, fbsdf::ProjectOptions()));
    fbsdf::BSDF<double> b(t);
    std::mt19937 rng(23);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const double f = 0.5 / fbsdf::kPi;
    double worst = 0;
    for (double mu : {0.01, 0.03, -0.01, -0.03}) {
        for (int k = 0; k < 2000; ++k) {
            const V3 wi = from_z_phi(mu, 2 * fbsdf::kPi * u(rng));
            const double zo = (mu > 0 ? 1 : -1) * (1e-3 + (1 - 1e-3) * u(rng));
            const V3 wo = from_z_phi(zo, 2 * fbsdf::kPi * u(rng));
            // value = f |wo.z|: the error of f, at most 1 % of albedo / pi.
            const double e = std::abs(b.eval(wi, wo)[1] / std::abs(zo) - f);
            worst = std::max(worst, e);
            INFO("mu_i " << mu << " wo.z " << zo);
            REQUIRE(e <= 0.01 * f);
        }
    }
    if (measuring())
        std::printf("lambert at mu_i = +-0.01, +-0.03: max |f - albedo / pi| = %.3g of albedo / pi\n",
                    worst / f);
}

TEST_CASE("made reflection tables are reciprocal pair by pair", "[make][grazing]") {
    // |f(wi, wo) - f(wo, wi)| / f at the 99th percentile over random pairs
    // (uniform over the hemisphere, grazing ones included; fixed seed). The
    // fall to 0 next to mu = 0 made 1 % of the pairs of a Lambert table
    // differ by up to 90 %.
    an::Lambert lambert;
    lambert.albedo = {0.5, 0.5, 0.5};
    an::Conductor gold;
    an::find_metal("Au", gold.eta, gold.k);
    gold.alpha_u = gold.alpha_v = 0.3;
    const fbsdf::Table tables[2] = {
        fbsdf::Table::from_data(fbsdf::project(lambert, fbsdf::ProjectOptions())),
        fbsdf::Table::from_data(fbsdf::project(gold, fbsdf::ProjectOptions()))};
    for (int which = 0; which < 2; ++which) {
        fbsdf::BSDF<double> b(tables[which]);
        std::mt19937 rng(29);
        std::uniform_real_distribution<double> u(0.0, 1.0);
        std::vector<double> rel;
        for (int k = 0; k < 20000; ++k) {
            const V3 wi = from_z_phi(u(rng), 2 * fbsdf::kPi * u(rng));
            const V3 wo = from_z_phi(u(rng), 2 * fbsdf::kPi * u(rng));
            if (!(wi.z > 0 && wo.z > 0))
                continue;
            const double a = b.eval(wi, wo)[1] / wo.z, c = b.eval(wo, wi)[1] / wi.z;
            if (a + c > 0)
                rel.push_back(std::abs(a - c) / (0.5 * (a + c)));
        }
        REQUIRE(rel.size() > 10000);
        std::sort(rel.begin(), rel.end());
        const double p99 = rel[size_t(0.99 * double(rel.size()))];
        if (measuring())
            std::printf("%s: reciprocity p99 %.3g\n", which ? "gold GGX 0.3" : "lambert", p99);
        INFO((which ? "gold GGX 0.3" : "lambert") << ": p99 " << p99);
        CHECK(p99 <= 0.01);
    }
}

}  // namespace test_make
