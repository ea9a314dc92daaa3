// Sampling on tables that ring (issue 7, docs/sampling.md): sample() and
// pdf() must describe one density, positive wherever eval() is.
//
// The tables are built to ring in every way a real file does: a Dirichlet
// kernel in phi_d (a truncated series with negative side lobes at every node
// pair) times a radial ridge narrower than the node spacing (the Catmull-Rom
// blend overshoots below zero between nodes, so even the marginal goes
// negative, and F+ is positive where the marginal is not: the defensive lobe).
//
// Chi-square: 1e6 samples per case, 16 x 32 cells over (cos theta_o, phi_o),
// fixed seeds, overall significance 0.01 over all cases of this file (Sidak).
// The density is piecewise smooth (the floor is constant per bin of phi_d),
// so the expected counts use 6 x 6 Gauss-Legendre pieces per cell.

#include <catch2/catch.hpp>

#include <cmath>
#include <string>
#include <vector>

#include "support/chi2.hpp"
#include "support/test_tables.hpp"

using namespace fbsdf_test;

namespace {

// Dirichlet kernel 1 + 2 sum_{d=1}^{N} cos(d phi_d) plus an offset, scaled:
// negative between its lobes (minimum about -0.22 (2N + 1) + offset).
std::vector<Term> dirichlet_terms(int N, double offset, double scale) {
    std::vector<Term> t{{0, 0, scale * (1.0 + offset)}};
    for (int d = 1; d <= N; ++d)
        t.push_back({0, d, scale * 2.0});
    return t;
}

// Ridge of width 0.06 (nodes are ~0.1 apart) around the mirror cosine, and a
// weaker one in transmission when `both`.
LobeTable ringing_table(bool aniso, bool both, int channels) {
    LobeTable t;
    t.nodes = make_nodes(12, true);
    t.channels = channels;
    t.eta = 1.3f;
    std::vector<float> x = t.nodes;
    t.radial = [x, both](int i, int o) {
        const int si = node_side(x, i), so = node_side(x, o);
        const double mi = x[i], mo = x[o];
        if (si == so) {
            if (!both)
                return 0.0;
            const double d = mo - 0.8 * mi;
            return 0.3 * std::fabs(mi * mo) * (0.02 + std::exp(-d * d / (2 * 0.06 * 0.06)));
        }
        const double d = mo + mi;
        return std::fabs(mi * mo) * (0.02 + std::exp(-d * d / (2 * 0.06 * 0.06)));
    };
    t.terms = dirichlet_terms(7, 1.5, 1.0 / 15.0);
    if (aniso) {
        std::vector<Term> in{{0, 0, 1.0}, {1, -1, 0.5}};  // 1 + 0.5 cos 2 phi_i
        t.terms = multiply(in, t.terms);
    }
    return t;
}

struct Case {
    std::string name;
    LobeTable table;
    std::vector<double> phis;
    std::vector<int> sides;
};

std::vector<Case> cases() {
    return {{"isotropic ringing", ringing_table(false, false, 1), {0.0}, {1}},
            {"anisotropic ringing", ringing_table(true, false, 3), {0.4, 2.1}, {1}},
            {"transmissive ringing", ringing_table(false, true, 1), {1.3}, {1, -1}}};
}
const double kIncidentCosines[] = {1.0, 0.5, 0.1, 0.02};
constexpr int kChi2Cases = 2 * (4 + 4 * 2 + 4 * 2);  // {float, double} x cases

// The raw luminance series at table angles, from the stored coefficients and
// the Catmull-Rom weights: independent of the sampling code.
double raw_series(const fbsdf::Table &t, double mu_i, double phi_i, double mu_o, double phi_o) {
    int oi, oo;
    double wi[4], wo[4];
    const int n = t.node_count();
    if (!fbsdf::catmull_rom_weights(t.nodes(), n, mu_i, oi, wi) ||
        !fbsdf::catmull_rom_weights(t.nodes(), n, mu_o, oo, wo))
        return 0;
    double v = 0;
    for (int a = 0; a < 4; ++a)
        for (int b = 0; b < 4; ++b) {
            const int i = oi + a, o = oo + b;
            if (i < 0 || i >= n || o < 0 || o >= n || wi[a] * wo[b] == 0)
                continue;
            const auto &p = t.pair(i, o);
            const int K = int(p.ms / 2);
            for (int s = -K; s <= K; ++s)
                for (int d = 0; d < int(p.md); ++d)
                    v += wi[a] * wo[b] * t.coeffs(p)[(s + K) * p.md + d] *
                         std::cos(s * (phi_o + phi_i) + d * (phi_o - phi_i));
        }
    return v;
}

}  // namespace

TEST_CASE("the ringing tables ring: series and marginal negative, F+ positive there",
          "[ringing]") {
    for (const Case &c : cases()) {
        fbsdf::Table table = c.table.table();
        fbsdf::BSDF<double> bsdf(table);
        int negative = 0, positive = 0, f_pos_where_g_neg = 0;
        for (int a = 1; a < 60; ++a)
            for (int b = 1; b < 60; ++b) {
                const double mi = a / 60.0, mo = -b / 60.0;
                double g = 0;
                for (int k = 0; k < 64; ++k)
                    g += raw_series(table, mi, 0.3, mo, 0.3 + k * 2 * kPi / 64) / 64;
                for (double phi : {0.0, 0.7, 1.6, 2.5, 3.1}) {
                    const double v = raw_series(table, mi, 0.3, mo, 0.3 + phi);
                    negative += v < 0;
                    positive += v > 0;
                    if (g < 0 && v > 0)
                        ++f_pos_where_g_neg;
                }
            }
        INFO(c.name << ": " << negative << " negative, " << positive << " positive, "
                    << f_pos_where_g_neg << " with F > 0 where the marginal < 0");
        CHECK(negative > 100);
        CHECK(positive > 100);
        CHECK(f_pos_where_g_neg > 0);
        // And the certificates notice it.
        size_t proved = 0;
        for (auto v : table.ringing().azimuth_ok)
            proved += v;
        CHECK(proved < table.ringing().azimuth_ok.size());
        CHECK_FALSE(table.ringing().all_marginal_ok);
    }
}

TEMPLATE_TEST_CASE("chi-square on ringing tables", "[ringing][chi2]", double, float) {
    const double alpha = sidak(0.01, kChi2Cases);
    uint64_t seed = 7000 + sizeof(TestType) * 100;
    for (const Case &c : cases()) {
        fbsdf::Table table = c.table.table();
        fbsdf::BSDF<TestType> bsdf(table);
        for (int side : c.sides)
            for (double phi : c.phis)
                for (double mu : kIncidentCosines) {
                    Vec3 wi = direction<Vec3>(side * mu, phi);
                    Chi2Result r = chi2_test(bsdf, wi, 1000000, ++seed, 16, 32, 6);
                    INFO(c.name << " mu_i = " << side * mu << " phi_i = " << phi << ": "
                                << r.describe() << " (alpha per case " << alpha << ")");
                    CHECK(r.problem.empty());
                    CHECK(r.p_value > alpha);
                }
    }
}

TEST_CASE("pdf integrates to 1 on ringing tables", "[ringing]") {
    for (const Case &c : cases()) {
        fbsdf::Table table = c.table.table();
        fbsdf::BSDF<double> bsdf(table);
        for (int side : c.sides)
            for (double phi : c.phis)
                for (double mu : {1.0, 0.7, 0.5, 0.1, 0.02}) {
                    Vec3 wi = direction<Vec3>(side * mu, phi);
                    INFO(c.name << " mu_i = " << side * mu << " phi_i = " << phi);
                    CHECK(pdf_integral(bsdf, wi) == Approx(1.0).margin(1e-3));
                }
    }
}

TEMPLATE_TEST_CASE("ringing tables: sample's pdf is pdf(), weight * pdf is eval, pdf > 0 "
                   "wherever eval > 0",
                   "[ringing]", double, float) {
    const double tol = sizeof(TestType) == 4 ? 1e-4 : 1e-5;
    for (const Case &c : cases()) {
        fbsdf::Table table = c.table.table();
        fbsdf::BSDF<TestType> bsdf(table);
        std::mt19937_64 rng(23);
        long valid = 0, total = 0, unreachable = 0, zero_value = 0;
        for (int k = 0; k < 20000; ++k) {
            const int side = c.sides[k % c.sides.size()];
            const double mu = std::max(1e-3, uniform01<double>(rng));
            const Vec3 wi = direction<Vec3>(side * mu, 2 * kPi * uniform01<double>(rng));
            auto s = bsdf.sample(wi, uniform01<TestType>(rng), uniform01<TestType>(rng));
            ++total;
            // Reachability: a random direction with eval > 0 has pdf > 0.
            const Vec3 wr = direction<Vec3>(2 * uniform01<double>(rng) - 1,
                                            2 * kPi * uniform01<double>(rng));
            auto er = bsdf.eval_pdf(wi, wr);
            if (er.value[0] + er.value[1] + er.value[2] > 0 && !(er.pdf > 0))
                ++unreachable;
            if (!s.valid)
                continue;
            ++valid;
            INFO(c.name << " wi = " << wi.x << " " << wi.y << " " << wi.z);
            auto ep = bsdf.eval_pdf(wi, s.wo);
            REQUIRE(double(ep.pdf) == Approx(double(s.pdf)).epsilon(tol).margin(tol * 1e-2));
            REQUIRE(double(s.pdf) > 0);
            zero_value += ep.value.is_black();
            for (int ch = 0; ch < 3; ++ch)
                REQUIRE(double(s.weight[ch]) * double(s.pdf) ==
                        Approx(double(ep.value[ch])).epsilon(tol).margin(tol * 1e-2));
        }
        INFO(c.name << ": " << valid << " of " << total << " valid, " << zero_value
                    << " samples where F+ = 0, " << unreachable << " unreachable directions");
        CHECK(valid >= total * 999 / 1000);
        CHECK(unreachable == 0);
        // The floor sends few samples where F+ = 0.
        CHECK(zero_value < valid / 10);
    }
}
