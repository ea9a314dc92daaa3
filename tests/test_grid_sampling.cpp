// The grid sampler (sampling_grid.hpp, docs/sampling.md "The grid sampler"):
// BSDF(table, grid) with a SamplingGrid grid(table) draws from and reports
// one density.
//
// Chi-square: 1e6 samples per case, fixed seeds, overall significance 0.01
// over the kGridChi2Cases cases of this file with the Sidak correction, on
// the grid's own cells (support/grid_chi2.hpp).

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "support/chi2.hpp"
#include "support/grid_chi2.hpp"
#include "support/sample_checks.hpp"
#include "support/test_tables.hpp"

namespace test_grid_sampling {

using namespace fbsdf_test;

namespace {

const double kGridCosines[] = {1.0, 0.5, 0.1, 0.02};
// {float, double} x (isotropic 4 + transmissive 2 x 4 + ringing 4 +
// anisotropic 4 x 3 phi_i).
constexpr int kGridChi2Cases = 2 * (4 + 8 + 4 + 12);

struct GridCase {
    std::string name;
    LobeTable table;
    std::vector<int> sides;
    std::vector<double> phis = {0.7};  // incident azimuths of the chi-square
};

std::vector<GridCase> grid_cases() {
    return {{"isotropic", iso_reflection_table(3), {1}},
            {"transmissive", transmissive_table(1), {1, -1}},
            {"ringing", ringing_table(false, true, 1), {1}},
            {"anisotropic", aniso_reflection_table(1), {1}, {0.4, 2.1, 4.7}}};
}

// Where (mu_i, mu_o) falls on the grid: mu_i's segment k and its t, mu_o's
// bin jb.
struct GridPlace {
    int k, jb;
    double t;
};
GridPlace grid_place(const fbsdf::Table &tb, const fbsdf::SamplingGrid &g, double mu_i,
                     double mu_o) {
    const float *nd = tb.nodes();
    const int k = last_node(tb, mu_i), jo = last_node(tb, mu_o), S = g.mu_bins();
    const double w = double(nd[jo + 1]) - double(nd[jo]);
    return {k, jo * S + std::min(S - 1, int((mu_o - double(nd[jo])) * S / w)),
            (mu_i - double(nd[k])) / (double(nd[k + 1]) - double(nd[k]))};
}

// Component c's density in mu_o bin jb at azimuth phi, its row covering
// [0, span) (pi mirrored, or 2 pi), the bin as floor(phi B / span) with the
// product rounded as the library rounds it (exactly on an edge a quotient
// phi * B / pi may round the other way).
double row_pdf(const fbsdf::SamplingGrid &g, int c, int jb, double phi, double span) {
    const int lb = g.phi_bits(c, jb);
    if (!lb)
        return 0.0;
    const int B = 1 << lb;
    const int b = std::min(B - 1, int(std::floor(phi * (double(B) * (1.0 / span)))));
    const float *m = g.marginal(c);
    const uint16_t *cdf = g.phi_cdf(c, jb);
    const double unit = fbsdf::SamplingGrid::kPhiCdfUnit;
    const double pb = ((b + 1 < B ? double(cdf[b + 1]) : unit) - double(cdf[b])) / unit;
    return (double(m[jb + 1]) - double(m[jb])) * pb * g.inv_bin_width(jb) * B / (2 * kPi);
}

template <typename T>
void grid_chi2(const GridCase &c, uint64_t seed) {
    const double alpha = sidak(0.01, kGridChi2Cases);
    const fbsdf::Table table = c.table.table();
    // The default path, BSDF(table): the table's own grid, built as
    // SamplingGrid(table) is (the cells follow that one's bins).
    const fbsdf::SamplingGrid grid(table);
    REQUIRE(!grid.empty());
    REQUIRE(table.has_sampling_grid());
    REQUIRE(table.sampling_grid_bytes() == grid.memory_bytes());
    const fbsdf::BSDF<T> bsdf(table), explicit_grid(table, grid);
    REQUIRE(bsdf.density() == fbsdf::Density::grid);
    {
        std::mt19937_64 rng(seed);
        for (int k = 0; k < 200; ++k) {
            const Vec3 wi = direction<Vec3>(uniform01<double>(rng), 6.0 * uniform01<double>(rng));
            const Vec3 wo = direction<Vec3>(uniform01<double>(rng), 6.0 * uniform01<double>(rng));
            REQUIRE(bsdf.pdf(wi, wo) == explicit_grid.pdf(wi, wo));
        }
    }
    for (int side : c.sides)
        for (double phi : c.phis)
            for (double mu : kGridCosines) {
                const Vec3 wi = direction<Vec3>(side * mu, phi);
                const Chi2Result r = grid_chi2_test(bsdf, table, grid, wi, 1000000, ++seed);
                INFO(c.name << " mu_i = " << side * mu << " phi_i = " << phi << ": "
                            << r.describe() << " (alpha per case " << alpha << ")");
                CHECK(r.problem.empty());
                CHECK(r.p_value > alpha);
                CHECK(r.expected_total == Approx(1.0).margin(1e-5));
            }
}

// Relative variance of the luminance-like weight sum over n samples at wi.
template <typename T>
double weight_variance(const fbsdf::BSDF<T> &b, const Vec3 &wi, int n, uint64_t seed) {
    std::mt19937_64 rng(seed);
    double s = 0, s2 = 0;
    for (int k = 0; k < n; ++k) {
        const auto r = b.sample(wi, uniform01<T>(rng), uniform01<T>(rng));
        const double w = r.valid ? double(r.weight[0] + r.weight[1] + r.weight[2]) : 0.0;
        s += w;
        s2 += w * w;
    }
    s /= n;
    return s > 0 ? s2 / n / (s * s) - 1 : 1e30;
}

}  // namespace

TEMPLATE_TEST_CASE("grid sampler chi-square: sample() follows pdf(), isotropic",
                   "[grid][chi2]", double, float) {
    grid_chi2<TestType>(grid_cases()[0], sizeof(TestType) * 1000 + 300);
}
TEMPLATE_TEST_CASE("grid sampler chi-square: sample() follows pdf(), transmissive",
                   "[grid][chi2]", double, float) {
    grid_chi2<TestType>(grid_cases()[1], sizeof(TestType) * 1000 + 400);
}
TEMPLATE_TEST_CASE("grid sampler chi-square: sample() follows pdf(), ringing table",
                   "[grid][chi2]", double, float) {
    grid_chi2<TestType>(grid_cases()[2], sizeof(TestType) * 1000 + 500);
}

TEMPLATE_TEST_CASE("grid sampler chi-square: sample() follows pdf(), anisotropic",
                   "[grid][chi2]", double, float) {
    grid_chi2<TestType>(grid_cases()[3], sizeof(TestType) * 1000 + 600);
}

TEMPLATE_TEST_CASE("grid sampler: sample's pdf and weight are pdf() and eval() / pdf()", "[grid]",
                   double, float) {
    const double tol = sizeof(TestType) == 4 ? 1e-4 : 1e-5;
    for (const GridCase &c : grid_cases()) {
        const fbsdf::Table table = c.table.table();
        const fbsdf::SamplingGrid grid(table);
        const fbsdf::BSDF<TestType> bsdf(table, grid), plain(table);
        const long total = 20000;
        const long valid = sample_sweep(
            bsdf, c.sides, kGridCosines, 17, int(total), [&](const Vec3 &wi, const auto &s) {
                INFO(c.name << " wi = " << wi.x << " " << wi.y << " " << wi.z);
                require_consistent_sample(bsdf, wi, s, tol);
                // eval does not depend on the sampler.
                const auto ev = plain.eval(wi, s.wo);
                const auto ep = bsdf.eval_pdf(wi, s.wo);
                for (int ch = 0; ch < 3; ++ch)
                    REQUIRE(ep.value[ch] == ev[ch]);
            });
        INFO(c.name << ": " << valid << " of " << total << " valid");
        CHECK(valid == total);
    }
}

// Exactly, as the sum over the cells of constant density; and by the
// quadrature of the other tests to its accuracy at the density's steps.
TEST_CASE("grid sampler: pdf integrates to 1 over the sphere", "[grid]") {
    for (const GridCase &c : grid_cases()) {
        const fbsdf::Table table = c.table.table();
        const fbsdf::SamplingGrid grid(table);
        const fbsdf::BSDF<double> bsdf(table, grid);
        for (int side : c.sides)
            for (double mu : {1.0, 0.7, 0.5, 0.1, 0.02}) {
                const Vec3 wi = direction<Vec3>(side * mu, 2.2);
                INFO(c.name << " mu_i = " << side * mu);
                const GridCells cells = grid_cells(table, grid, double(wi.z));
                double sum = 0;
                for (size_t m = 0; m < cells.mu_lo.size(); ++m)
                    for (int q = 0; q < cells.phis[m]; ++q) {
                        const double mo = cells.mu_lo[m] + 0.5 * cells.dmu[m],
                                     dphi = 2 * kPi / cells.phis[m], ph = 2.2 + (q + 0.5) * dphi,
                                     st = std::sqrt(1 - mo * mo);
                        const Vec3 wo{float(-st * std::cos(ph)), float(-st * std::sin(ph)),
                                      float(-mo)};
                        sum += bsdf.pdf(wi, wo) * cells.dmu[m] * dphi;
                    }
                CHECK(sum == Approx(1.0).margin(1e-5));
                CHECK(pdf_integral(bsdf, wi) == Approx(1.0).margin(1e-2));
            }
    }
}

// The grid follows the lobe: its weights vary about as little as those of
// the Fourier density, which is proportional to F where the table does not
// ring (a uniform or a misplaced grid gives a relative variance of order 1
// and more on these lobes).
TEST_CASE("grid sampler: importance sampling about as good as the Fourier density", "[grid]") {
    for (const GridCase &c : grid_cases()) {
        const fbsdf::Table table = c.table.table();
        const fbsdf::SamplingGrid grid(table);
        const fbsdf::BSDF<double> g(table, grid), f(table, fbsdf::Density::fourier);
        for (double mu : {0.9, 0.5, 0.2}) {
            const Vec3 wi = direction<Vec3>(mu, 0.3);
            const double vg = weight_variance(g, wi, 50000, 5), vf = weight_variance(f, wi, 50000, 6);
            INFO(c.name << " mu_i = " << mu << ": relative variance grid " << vg << ", Fourier "
                        << vf);
            CHECK(vg <= 1.5 * vf + 0.01);
        }
    }
}

// The grid's density is the lobe's, in place and oriented: per (cos theta_o,
// phi_o) cell of 32 x 64 its mass is that of the luminance F+ (eval's
// 0.2126 R + 0.7152 G + 0.0722 B) over its integral, to an L1 distance of
// 0.1 in all: measured 0.018 - 0.060 on these tables. An anisotropic grid
// whose phi_i rotation had the wrong sign measured 0.15 and 0.24 at two of
// the four phi_i (0.098 at a third). phi_i = 2.1 lies between mirrored
// phi_i nodes (5 and 6 of the anisotropic case's 8, GridData::component):
// read at phi_d instead of 2 pi - phi_d they measured 0.22 there (0.69 -
// 0.86 on the anisotropic gold reference file). (The Fourier density is
// farther on tables that ring: 0.14 - 0.74 on these, 0.43 - 0.58 on the
// anisotropic gold reference file; 0.004 on rough gold.)
TEST_CASE("grid sampler: the density is the lobe's in place and oriented", "[grid]") {
    for (const GridCase &c : grid_cases()) {
        // Not the ringing table: its F+ has kinks and narrow lobes where the
        // series crosses zero, which bins of 2 per order average out (0.13 -
        // 0.39 there).
        if (c.name == "ringing")
            continue;
        const fbsdf::Table table = c.table.table();
        const fbsdf::SamplingGrid grid(table);
        const fbsdf::BSDF<double> g(table, grid);
        for (int side : c.sides)
            for (double phi : {0.4, 1.3, 2.1, 4.7})
                for (double mu : {0.9, 0.5, 0.2}) {
                    const Vec3 wi = direction<Vec3>(side * mu, phi);
                    const std::vector<double> eg = integrate_pdf_cells(g, wi, 32, 64, 1);
                    const std::vector<double> ef = integrate_cells<Vec3>(
                        [&](const Vec3 &wo) {
                            const auto v = g.eval(wi, wo);
                            return 0.2126 * v[0] + 0.7152 * v[1] + 0.0722 * v[2];
                        },
                        32, 64, 1);
                    double tg = 0, tf = 0;
                    for (size_t k = 0; k < eg.size(); ++k) {
                        tg += eg[k];
                        tf += ef[k];
                    }
                    double l1 = 0;
                    for (size_t k = 0; k < eg.size(); ++k)
                        l1 += std::fabs(eg[k] / tg - ef[k] / tf);
                    INFO(c.name << " mu_i = " << side * mu << " phi_i = " << phi << ": L1 " << l1);
                    CHECK(l1 < 0.1);
                }
    }
}

// An anisotropic table's grid has phi_i nodes (next_pow2(4 K) in [8, 64] by
// default) and full-circle rows; an empty grid gives the table's own density
// (its default grid), bit for bit, and Density::fourier another.
TEST_CASE("grid sampler: phi_i nodes on anisotropic tables, an empty grid is the table's own",
          "[grid]") {
    const fbsdf::Table table = aniso_reflection_table(3).table();
    REQUIRE(table.max_order_s() == 2);
    const fbsdf::SamplingGrid grid(table);
    CHECK(!grid.empty());
    CHECK(grid.full_circle());
    CHECK(grid.phi_i_nodes() == 8);
    fbsdf::GridOptions o;
    o.phi_i_nodes = 3;
    CHECK(fbsdf::SamplingGrid(table, o).phi_i_nodes() == 3);
    CHECK(!fbsdf::SamplingGrid(iso_reflection_table(1).table()).full_circle());
    CHECK(fbsdf::SamplingGrid(iso_reflection_table(1).table()).phi_i_nodes() == 1);
    const fbsdf::SamplingGrid none;
    CHECK(none.empty());
    CHECK(none.memory_bytes() == 0);
    const fbsdf::BSDF<float> a(table, none), b(table), f(table, fbsdf::Density::fourier);
    CHECK(a.density() == fbsdf::Density::grid);
    CHECK(f.density() == fbsdf::Density::fourier);
    std::mt19937_64 rng(3);
    int differ = 0;
    for (int k = 0; k < 2000; ++k) {
        const Vec3 wi = direction<Vec3>(uniform01<double>(rng), 6.0 * uniform01<double>(rng));
        const Vec3 wo = direction<Vec3>(uniform01<double>(rng), 6.0 * uniform01<double>(rng));
        REQUIRE(a.pdf(wi, wo) == b.pdf(wi, wo));
        differ += f.pdf(wi, wo) != b.pdf(wi, wo);
        const float u1 = uniform01<float>(rng), u2 = uniform01<float>(rng);
        const auto sa = a.sample(wi, u1, u2), sb = b.sample(wi, u1, u2);
        REQUIRE(sa.valid == sb.valid);
        REQUIRE(sa.pdf == sb.pdf);
        REQUIRE(sa.wo.z == sb.wo.z);
    }
    CHECK(differ > 1900);
    // Loaded without its grid, a table samples the Fourier density.
    fbsdf::LoadOptions bare;
    bare.sampling_grid = false;
    const fbsdf::Table skipped = fbsdf::Table::from_data(table.copy_data(), "<memory>", bare);
    CHECK(!skipped.has_sampling_grid());
    CHECK(skipped.sampling_grid_bytes() == 0);
    CHECK(fbsdf::BSDF<float>(skipped).density() == fbsdf::Density::fourier);
}

// A row's cumulative masses are 16-bit units from 0, non-decreasing (what
// the sampler's search needs), and no bin that carries a share of the row
// is left without units: every bin whose F+ at its centre is at least 4
// units' worth of the row's (the sum of F+ over the bin centres) has one.
TEST_CASE("grid sampler: rows of 16-bit cumulative units", "[grid]") {
    const double unit = fbsdf::SamplingGrid::kPhiCdfUnit;
    for (const GridCase &c : grid_cases()) {
        const fbsdf::Table table = c.table.table();
        const fbsdf::SamplingGrid grid(table);
        const fbsdf::BSDF<double> bsdf(table);
        const int P = grid.phi_i_nodes();
        const double span = grid.full_circle() ? 2 * kPi : kPi;
        long rows = 0, shares = 0, empty = 0, decreasing = 0;
        for (int i = 0; i < grid.node_count(); ++i)
            for (int q = 0; q < P; ++q)
                for (int jb = 0; jb < grid.outgoing_bins(); ++jb) {
                    const int comp = grid.component(i, q), lb = grid.phi_bits(comp, jb);
                    if (!lb)
                        continue;
                    const int B = 1 << lb;
                    const uint16_t *u = grid.phi_cdf(comp, jb);
                    REQUIRE(u[0] == 0);
                    ++rows;
                    const double mu_i = table.nodes()[i], phi_i = q * kPi / P;
                    const double mu_o = grid.bin_lower(jb) + 0.5 / grid.inv_bin_width(jb);
                    // phi_i node P - q is node q's row read at -phi_d.
                    const double sign = grid.mirrored(q) ? -1.0 : 1.0;
                    std::vector<double> y(static_cast<size_t>(B));
                    double sum = 0.0;
                    for (int b = 0; b < B; ++b) {
                        const auto v = bsdf.eval_table(mu_i, phi_i, mu_o,
                                                       phi_i + sign * (b + 0.5) * span / B);
                        y[size_t(b)] =
                            std::max(0.0, 0.2126 * v[0] + 0.7152 * v[1] + 0.0722 * v[2]);
                        sum += y[size_t(b)];
                    }
                    for (int b = 0; b < B; ++b) {
                        const double width = (b + 1 < B ? double(u[b + 1]) : unit) - double(u[b]);
                        decreasing += width < 0;
                        if (sum > 0 && y[size_t(b)] / sum * unit >= 4) {
                            ++shares;
                            empty += width < 1;
                        }
                    }
                }
        INFO(c.name << ": " << rows << " rows, " << shares << " bins with a share");
        CHECK(rows > 0);
        CHECK(shares > 0);
        CHECK(decreasing == 0);
        CHECK(empty == 0);
    }
}

// pdf() is the density of sampling_grid.hpp, term by term from the grid's
// arrays, with the azimuthal bin floor(atan2(|sin phi_d|, cos phi_d) B / pi):
// also for phi_d within 1e-12 to 1e-6 of bin edges, where a bin taken one off
// changes the value by the ratio of two neighbouring bins.
TEST_CASE("grid sampler: pdf is the documented density, next to bin edges too", "[grid]") {
    const fbsdf::Table table = ringing_table(false, true, 1).table();
    const fbsdf::SamplingGrid grid(table);
    const fbsdf::BSDF<double> bsdf(table, grid);
    std::mt19937_64 rng(8);
    long near_edges = 0, differ = 0;
    for (int q = 0; q < 20000; ++q) {
        const double mu_i = uniform01<double>(rng) * 0.98 + 0.01, mu_o = -uniform01<double>(rng);
        // Edges j pi / 64 (every B's edges include them), nudged.
        const int j = int(uniform01<double>(rng) * 64);
        const double nudge[] = {0.0, 1e-12, -1e-12, 1e-9, -1e-9, 1e-6, -1e-6};
        const double phi_d = q % 2 ? 2 * kPi * uniform01<double>(rng)
                                   : j * kPi / 64 + nudge[q / 2 % 7] * (q % 4 < 2 ? 1 : -1);
        const double phi_i = 2 * kPi * uniform01<double>(rng);
        const double got = bsdf.pdf_table(mu_i, phi_i, mu_o, phi_i + phi_d);
        // The expected value from the same frame: cos / sin of phi_d as angle_frame takes them.
        const double cd = std::cos(phi_i + phi_d - phi_i), sd = std::sin(phi_i + phi_d - phi_i);
        const double phi = std::atan2(std::fabs(sd), cd);
        const GridPlace at = grid_place(table, grid, mu_i, mu_o);
        const int k = at.k, jb = at.jb;
        const double t = at.t;
        double a0 = grid.node_ok(k) ? 1 - t : 0, a1 = grid.node_ok(k + 1) ? t : 0;
        const double sum = a0 + a1;
        a0 /= sum;
        a1 /= sum;
        const double eps = grid.defensive();
        const double want =
            (1 - eps) * (a0 * row_pdf(grid, k, jb, phi, kPi) +
                         a1 * row_pdf(grid, k + 1, jb, phi, kPi)) +
            eps / (4 * kPi);
        near_edges += q % 2 == 0;
        INFO("mu_i " << mu_i << " mu_o " << mu_o << " phi_d " << phi_d);
        differ += std::fabs(got - want) > 1e-12 * want;
        REQUIRE(got == Approx(want).epsilon(1e-12));
    }
    CHECK(near_edges == 10000);
    CHECK(differ == 0);
}

// On an anisotropic table pdf() is the bilinear mixture of sampling_grid.hpp
// over (mu_i, phi_i): nodes k, k + 1 of mu_i's segment times phi_i nodes
// q, q + 1 (phi_i modulo pi, spacing pi / P, cyclic), components without
// density dropped and the weights renormalized, each component's row over
// phi_d in [0, 2 pi), node q > P / 2 the row of node P - q at 2 pi - phi_d.
TEST_CASE("grid sampler: anisotropic pdf is the documented bilinear mixture", "[grid]") {
    const fbsdf::Table table = aniso_reflection_table(1).table();
    const fbsdf::SamplingGrid grid(table);
    REQUIRE(grid.full_circle());
    const fbsdf::BSDF<double> bsdf(table, grid);
    const int P = grid.phi_i_nodes();
    std::mt19937_64 rng(9);
    long positive = 0;
    for (int k0 = 0; k0 < 20000; ++k0) {
        const double mu_i = uniform01<double>(rng) * 0.98 + 0.01, mu_o = -uniform01<double>(rng);
        const double phi_i = 2 * kPi * uniform01<double>(rng) - kPi;
        const double phi_o = 2 * kPi * uniform01<double>(rng);
        const double got = bsdf.pdf_table(mu_i, phi_i, mu_o, phi_o);
        double phi = std::atan2(std::sin(phi_o - phi_i), std::cos(phi_o - phi_i));
        if (phi < 0)
            phi += 2 * kPi;
        const GridPlace at = grid_place(table, grid, mu_i, mu_o);
        const int k = at.k;
        const double t = at.t;
        double u = std::atan2(std::sin(phi_i), std::cos(phi_i)) * P / kPi;
        u -= P * std::floor(u / P);
        const int q0 = std::min(P - 1, int(std::floor(u))), q1 = (q0 + 1) % P;
        const double tp = u - std::floor(u);
        // Nodes q <= P / 2 are stored, q > P / 2 is node P - q at 2 pi - phi_d.
        const int qs[4] = {q0, q1, q0, q1}, ks[4] = {k, k, k + 1, k + 1};
        const double ws[4] = {(1 - t) * (1 - tp), (1 - t) * tp, t * (1 - tp), t * tp};
        double sum = 0, mix = 0;
        for (int c = 0; c < 4; ++c) {
            const bool flip = 2 * qs[c] > P;
            const int comp = ks[c] * (P / 2 + 1) + (flip ? P - qs[c] : qs[c]);
            if (grid.node_ok(comp)) {
                sum += ws[c];
                mix += ws[c] * row_pdf(grid, comp, at.jb, flip ? 2 * kPi - phi : phi, 2 * kPi);
            }
        }
        const double eps = grid.defensive();
        const double want = (1 - eps) * (sum > 0 ? mix / sum : 0.0) + eps / (4 * kPi);
        positive += mix > 0;
        INFO("mu_i " << mu_i << " phi_i " << phi_i << " mu_o " << mu_o << " phi_o " << phi_o);
        REQUIRE(got == Approx(want).epsilon(1e-9));
    }
    CHECK(positive > 15000);
}

// sample() inverts the grid's cumulative masses: mu_o from the marginal's
// bin and the linear map within it, phi_d from the row's bin of 16-bit
// units and the linear map within that, the bins found here by
// std::upper_bound. At normal incidence (wi = +-z: the end node's component
// alone, weight 1, phi_i = 0) the numbers sample() inverts are known: u1
// rescaled past the defensive lobe, and u2 times the row's units (doubled
// over [0, pi] and its mirror). The targets sit on and next to the
// cumulative values, where a search taken one off, or the marginal guide's
// bucket one off, moves the direction.
TEST_CASE("grid sampler: sample() inverts the grid's cumulative masses", "[grid]") {
    const double unit = fbsdf::SamplingGrid::kPhiCdfUnit;
    struct Case {
        const char *name;
        LobeTable lobes;
        double wz;
    };
    const Case cases[] = {{"isotropic", iso_reflection_table(3), 1.0},
                          {"transmissive, from above", transmissive_table(1), 1.0},
                          {"transmissive, from below", transmissive_table(1), -1.0},
                          {"anisotropic", aniso_reflection_table(1), 1.0}};
    std::mt19937_64 rng(12);
    for (const Case &cs : cases) {
        const fbsdf::Table table = cs.lobes.table();
        const fbsdf::SamplingGrid grid(table);
        const fbsdf::BSDF<double> bsdf(table, grid);
        const int n = table.node_count(), nb = grid.outgoing_bins();
        REQUIRE(double(table.nodes()[cs.wz > 0 ? n - 1 : 0]) == cs.wz);
        const int comp = grid.component(cs.wz > 0 ? n - 1 : 0, 0);
        REQUIRE(grid.node_ok(comp));
        const float *m = grid.marginal(comp);
        const bool full = grid.full_circle();
        const double eps = grid.defensive(), one_minus = 1.0 - 0x1p-52;
        long checked = 0, azimuths = 0;
        for (int jb = 0; jb < nb; ++jb) {
            if (!(m[jb + 1] > m[jb]))
                continue;
            const double w = double(m[jb + 1]) - double(m[jb]);
            // On the bin's lower edge, just above it, inside, just below the
            // next; and on the guide's bucket edges k / 64 inside the bin.
            std::vector<double> targets = {double(m[jb]), double(m[jb]) + 1e-12 * w,
                                           double(m[jb]) + 0.37 * w, double(m[jb + 1]) - 1e-12 * w};
            for (int k = int(double(m[jb]) * 64); k <= int(double(m[jb + 1]) * 64); ++k)
                if (k / 64.0 >= double(m[jb]) && k / 64.0 < double(m[jb + 1]))
                    targets.push_back(k / 64.0);
            for (const double target : targets) {
                const double u1 = std::min(eps + target * (1 - eps), one_minus);
                // The u the grid's search gets.
                const double u = std::min((u1 - eps) / (1 - eps), one_minus);
                const int j = int(std::upper_bound(m, m + nb, u) - m) - 1;
                const double m0 = double(m[j]), m1 = double(m[j + 1]);
                const double fr = std::min(1.0, std::max(0.0, (u - m0) / (m1 - m0)));
                const double want_mu =
                    std::min(1.0, std::max(-1.0, grid.bin_lower(j) + fr / grid.inv_bin_width(j)));
                const int lb = grid.phi_bits(comp, j);
                REQUIRE(lb > 0);
                const int B = 1 << lb;
                const uint16_t *c = grid.phi_cdf(comp, j);
                // A random bin of the row with units: on its first unit, half
                // a unit in, and a quarter unit before its end.
                int b0 = int(uniform01<double>(rng) * B);
                while ((b0 + 1 < B ? double(c[b0 + 1]) : unit) <= double(c[b0]))
                    b0 = (b0 + 1) % B;
                const double e0 = double(c[b0]), e1 = b0 + 1 < B ? double(c[b0 + 1]) : unit;
                for (const double vt : {e0, e0 + 0.5, e1 - 0.25})
                    for (const bool mirror : {false, true}) {
                        if (full && mirror)
                            continue;
                        const double u2 = full ? vt / unit : mirror ? (vt / unit + 1) / 2
                                                                    : vt / unit / 2;
                        const double v =
                            std::min((full ? u2 : mirror ? 2.0 * u2 - 1.0 : 2.0 * u2) * unit,
                                     unit - 0x1p-20);
                        const int b = int(std::upper_bound(c, c + B, v) - c) - 1;
                        const double c0 = double(c[b]), c1 = b + 1 < B ? double(c[b + 1]) : unit;
                        const double fr2 = std::min(1.0, std::max(0.0, (v - c0) / (c1 - c0)));
                        const double phi = (b + fr2) * ((full ? 2 * kPi : kPi) / B);
                        const auto s = bsdf.sample(fbsdf_test::Vec3{0.0, 0.0, cs.wz}, u1, u2);
                        INFO(cs.name << ": bin " << jb << " u " << u << " v " << v);
                        REQUIRE(s.valid);
                        CHECK(-s.wo.z == Approx(want_mu).margin(1e-12));
                        ++checked;
                        if (1 - want_mu * want_mu < 1e-6)
                            continue;
                        // phi_o of -wo, = phi_d (phi_i = 0).
                        double got = std::atan2(-s.wo.y, -s.wo.x);
                        if (got < 0)
                            got += 2 * kPi;
                        const double want = mirror ? 2 * kPi - phi : phi;
                        CHECK(std::fabs(std::remainder(got - want, 2 * kPi)) < 1e-9);
                        ++azimuths;
                    }
            }
        }
        INFO(cs.name);
        CHECK(checked > 100);
        CHECK(azimuths > 100);
    }
}

// A table whose pairs in the band |mu_o| < 0.5 keep only 3 orders: the
// segments there get rows of fewer phi_d bins than their neighbours, and
// the pairs at the band's edges serve segments of both sizes.
fbsdf::Table banded_orders_table(const LobeTable &lobes) {
    const fbsdf::TableData full = lobes.data();
    fbsdf::TableData td = full;
    td.coeffs.clear();
    const int n = int(td.nodes.size());
    for (int i = 0; i < n; ++i)
        for (int o = 0; o < n; ++o) {
            const fbsdf::TableData::Pair &src = full.pairs[size_t(i * n + o)];
            fbsdf::TableData::Pair &p = td.pairs[size_t(i * n + o)];
            if (!src.md)
                continue;
            p.md = std::fabs(td.nodes[size_t(o)]) < 0.5f ? uint16_t(std::min(3, int(src.md)))
                                                          : src.md;
            p.offset = uint32_t(td.coeffs.size());
            for (int ch = 0; ch < td.channels; ++ch)
                for (int r = 0; r < src.ms; ++r)
                    for (int d = 0; d < p.md; ++d)
                        td.coeffs.push_back(
                            full.coeffs[src.offset + size_t((ch * src.ms + r) * src.md + d)]);
        }
    return fbsdf::Table::from_data(td, "<banded orders>");
}

// Every fine phi_d bin's share of its row and every mu_o bin's share of the
// marginal are as docs/sampling.md defines them (without merging:
// GridOptions::coarsen 0): the larger of the integral of F (the luminance,
// at the incident node, phi_i = 0 on an anisotropic grid) over the bin and
// the trapezoid rule of F+ at its phi_d edges, from eval_table here by
// Simpson's rule, 3 points in mu_o (exact for the cubic spline) by 129 in
// phi_d: on a table whose pairs' orders
// differ from segment to segment, so that rows of different bin counts take
// their values from the same pairs.
TEST_CASE("grid sampler: fine bins hold the integral of F where the orders change",
          "[grid]") {
    const double unit = fbsdf::SamplingGrid::kPhiCdfUnit;
    for (const bool aniso : {false, true}) {
        const fbsdf::Table table =
            banded_orders_table(aniso ? aniso_reflection_table(1) : iso_reflection_table(1));
        fbsdf::GridOptions fine;
        fine.coarsen = 0.0;
        const fbsdf::SamplingGrid grid(table, fine);
        const fbsdf::BSDF<double> bsdf(table);
        REQUIRE(grid.full_circle() == aniso);
        const double span = aniso ? 2 * kPi : kPi;
        const int n = table.node_count(), nb = grid.outgoing_bins();
        int sizes_lo = 1 << 30, sizes_hi = 0;
        long rows = 0, worst_units = 0;
        double worst_marginal = 0;
        for (const int i : {1, n / 2 - 2, n / 2 + 3, n - 2}) {
            const int comp = grid.component(i, 0);
            if (!grid.node_ok(comp))
                continue;
            const double mu_i = table.nodes()[i];
            std::vector<double> row_mass(size_t(nb), 0.0);
            std::vector<std::vector<double>> bin_mass(static_cast<size_t>(nb));
            for (int jb = 0; jb < nb; ++jb) {
                const int lb = grid.phi_bits(comp, jb);
                if (!lb || !(grid.inv_bin_width(jb) > 0))
                    continue;
                const int B = 1 << lb;
                sizes_lo = std::min(sizes_lo, B);
                sizes_hi = std::max(sizes_hi, B);
                const double dmu = 1.0 / grid.inv_bin_width(jb), lo = grid.bin_lower(jb);
                auto &m = bin_mass[size_t(jb)];
                m.assign(size_t(B), 0.0);
                static const double sw[3] = {1, 4, 1};
                constexpr int L = 64;  // Simpson intervals in phi_d
                for (int b = 0; b < B; ++b) {
                    double integral = 0, trapezoid = 0;
                    for (int a = 0; a < 3; ++a)
                        for (int c = 0; c <= 2 * L; ++c) {
                            const auto v = bsdf.eval_table(mu_i, 0.0, lo + dmu * a / 2,
                                                           (b + c / (2.0 * L)) * span / B);
                            const double wc = c == 0 || c == 2 * L ? 1 : c % 2 ? 4 : 2;
                            integral += sw[a] * wc * double(v[0]);
                            if (c == 0 || c == 2 * L)
                                trapezoid += sw[a] * double(v[0]);
                        }
                    m[size_t(b)] = std::max(integral / (36 * L), trapezoid / 12) * dmu *
                                   (2 * kPi / B);
                    row_mass[size_t(jb)] += m[size_t(b)];
                }
            }
            double total = 0;
            for (double r : row_mass)
                total += r;
            REQUIRE(total > 0);
            const float *marg = grid.marginal(comp);
            for (int jb = 0; jb < nb; ++jb) {
                const double got = double(marg[jb + 1]) - double(marg[jb]);
                worst_marginal =
                    std::max(worst_marginal, std::fabs(got - row_mass[size_t(jb)] / total));
                if (bin_mass[size_t(jb)].empty() || !(row_mass[size_t(jb)] > 0))
                    continue;
                // The units as docs/sampling.md rounds them: a bin of a
                // quarter unit up to one gets exactly one, the others share
                // the rest by their rounded cumulative masses. (One unit of
                // slack: the last bits of the masses may round either way.)
                const std::vector<double> &m = bin_mass[size_t(jb)];
                const double per = unit / row_mass[size_t(jb)];
                auto forced = [&](size_t b) { return m[b] * per >= 0.25 && m[b] * per < 1.0; };
                double rest = 0;
                long nf = 0;
                for (size_t b = 0; b < m.size(); ++b) {
                    nf += forced(b);
                    rest += forced(b) ? 0.0 : m[b];
                }
                const double scale = (unit - double(nf)) / rest;
                const uint16_t *u = grid.phi_cdf(comp, jb);
                double acc = 0;
                long before = 0;
                for (size_t b = 0; b < m.size(); ++b) {
                    const double want =
                        std::min(unit, double(before) + std::floor(acc * scale + 0.5));
                    worst_units =
                        std::max(worst_units, std::lround(std::fabs(double(u[b]) - want)));
                    before += forced(b);
                    acc += forced(b) ? 0.0 : m[b];
                }
                ++rows;
            }
        }
        INFO((aniso ? "anisotropic" : "isotropic") << ": " << rows << " rows, B " << sizes_lo
                                                   << " to " << sizes_hi);
        CHECK(rows > 20);
        CHECK(sizes_lo < sizes_hi);
        // (Where F dips below zero inside a bin, the grid's integral of F
        // counts the dip that eval_table's F+ does not: a few 1e-6 of the
        // marginal, 2 units, on this table.)
        CHECK(worst_marginal < 5e-6);
        CHECK(worst_units <= 3);
    }
}

// Merging (GridOptions::coarsen, memory_ratio) changes only how a row's
// mass is split over phi_d: the marginal is the fine grid's, every row keeps
// at most its fine bins, and on a table whose rows need few bins some are
// merged; the default grid holds fewer bytes than the fine one.
TEST_CASE("grid sampler: merged rows keep their mass and halve their bins", "[grid]") {
    for (const GridCase &c : grid_cases()) {
        const fbsdf::Table table = c.table.table();
        fbsdf::GridOptions fine_options;
        fine_options.coarsen = 0.0;
        fbsdf::GridOptions tight;
        tight.memory_ratio = 0.0;  // merge as far as the variance budget allows
        const fbsdf::SamplingGrid fine(table, fine_options), merged(table, tight);
        REQUIRE(!fine.empty());
        REQUIRE(!merged.empty());
        REQUIRE(merged.outgoing_bins() == fine.outgoing_bins());
        long rows = 0, fewer = 0, more = 0;
        double worst = 0;
        for (int i = 0; i < fine.node_count(); ++i)
            for (int q = 0; q < fine.phi_i_nodes(); ++q) {
                const int comp = fine.component(i, q);
                REQUIRE(fine.node_ok(comp) == merged.node_ok(comp));
                if (!fine.node_ok(comp))
                    continue;
                for (int jb = 0; jb <= fine.outgoing_bins(); ++jb)
                    worst = std::max(worst, std::fabs(double(fine.marginal(comp)[jb]) -
                                                      double(merged.marginal(comp)[jb])));
                for (int jb = 0; jb < fine.outgoing_bins(); ++jb) {
                    const int a = fine.phi_bits(comp, jb), b = merged.phi_bits(comp, jb);
                    REQUIRE((a == 0) == (b == 0));
                    rows += a > 0;
                    fewer += b < a;
                    more += b > a;
                }
            }
        INFO(c.name << ": " << rows << " rows, " << fewer << " merged");
        CHECK(worst == 0.0);
        CHECK(more == 0);
        CHECK(fewer > 0);
        CHECK(merged.memory_bytes() < fine.memory_bytes());
    }
}

// Merging runs over all components at once until the whole grid fits
// memory_ratio times the table's bytes (with a budget that does not end it
// first): for a ratio halfway between the fine grid's bytes and those of
// rows of 2 bins, the grid fits it, and within one merge of it (a merge
// saves at most half the largest fine row, 2 bytes a bin).
TEST_CASE("grid sampler: merged bins fit memory_ratio over the whole grid", "[grid]") {
    for (const GridCase &c : grid_cases()) {
        const fbsdf::Table table = c.table.table();
        const double table_bytes = double(table.memory_bytes() - table.sampling_grid_bytes());
        fbsdf::GridOptions fine_options;
        fine_options.coarsen = 0.0;
        const fbsdf::SamplingGrid fine(table, fine_options);
        double least = double(fine.memory_bytes());  // every row at 2 bins
        int largest = 0;
        for (int comp = 0; comp < fine.components(); ++comp)
            for (int jb = 0; jb < fine.outgoing_bins(); ++jb)
                if (const int lb = fine.phi_bits(comp, jb)) {
                    least -= 2.0 * ((1 << lb) - 2);
                    largest = std::max(largest, 1 << lb);
                }
        fbsdf::GridOptions o;
        o.coarsen = 0.99;
        o.memory_ratio = 0.5 * (least + double(fine.memory_bytes())) / table_bytes;
        const fbsdf::SamplingGrid merged(table, o);
        const double want = o.memory_ratio * table_bytes, got = double(merged.memory_bytes());
        INFO(c.name << ": fine " << fine.memory_bytes() << " B, rows of 2 bins " << least
                    << " B, asked " << want << " B, got " << got << " B");
        CHECK(got <= want);
        CHECK(got > want - double(largest));
    }
}

}  // namespace test_grid_sampling
