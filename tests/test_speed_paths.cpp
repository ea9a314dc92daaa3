// The lookups of the query hot path against their plain definitions:
// TableState::segment (bucket grid, two branch-free steps and a fallback scan)
// must give the segment catmull_rom_weights finds by binary search, also on
// nodes clustered far closer than any bucket, and the weights from the
// table's precomputed derivative scales (TableState::spline_scales) must be
// catmull_rom_weights' bit for bit.

#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include <fourierbsdf/bsdf.hpp>
#include <fourierbsdf/detail/math/spline.hpp>
#include <fourierbsdf/table.hpp>

#include "support/test_tables.hpp"

namespace test_speed_paths {

namespace {

// Ascending nodes on [-1, 1] with a doubled 0, a cluster of 30 nodes a few
// float ulp apart (no bucket grid of at most 2^14 buckets separates them)
// and a cluster of 20 nodes 1e-5 apart.
std::vector<float> clustered_nodes() {
    std::vector<float> nodes = {-1.0f, -0.8f};
    float x = -0.5f;
    for (int k = 0; k < 30; ++k) {
        nodes.push_back(x);
        x = std::nextafter(std::nextafter(x, 1.0f), 1.0f);
    }
    for (float v : {-0.2f, 0.0f, 0.0f, 0.3f})
        nodes.push_back(v);
    for (int k = 0; k < 20; ++k)
        nodes.push_back(0.9f + 1e-5f * float(k));
    nodes.push_back(1.0f);
    return nodes;
}

// A constant table on those nodes (one coefficient shared by every pair).
fbsdf::Table constant_table(const std::vector<float> &nodes) {
    fbsdf::TableData d;
    d.nodes = nodes;
    d.pairs.assign(nodes.size() * nodes.size(), fbsdf::TableData::Pair{0, 1, 1});
    d.coeffs = {0.5f};
    return fbsdf::Table::from_data(d);
}

// The last node <= x, at most n - 2; -1 outside the nodes or for NaN.
template <typename T>
int reference_segment(const std::vector<float> &nodes, T x) {
    const int n = int(nodes.size());
    if (!(x >= T(nodes[0]) && x <= T(nodes[size_t(n - 1)])))
        return -1;
    int k = 0;
    for (int j = 0; j < n; ++j)
        if (T(nodes[size_t(j)]) <= x)
            k = j;
    return std::min(k, n - 2);
}

template <typename T>
void check_segments() {
    const std::vector<float> nodes = clustered_nodes();
    const fbsdf::Table t = constant_table(nodes);
    std::vector<T> xs;
    for (float v : nodes) {
        xs.push_back(T(v));
        xs.push_back(std::nextafter(T(v), T(-2)));
        xs.push_back(std::nextafter(T(v), T(2)));
    }
    std::mt19937 rng(20261214);
    std::uniform_real_distribution<double> u(-1.0, 1.0), near(-2e-6, 2e-6);
    for (int k = 0; k < 20000; ++k) {
        xs.push_back(T(u(rng)));
        xs.push_back(T(-0.5 + near(rng)));  // inside and around the tight cluster
    }
    xs.push_back(std::numeric_limits<T>::quiet_NaN());
    xs.push_back(T(1.5));
    xs.push_back(T(-1.5));
    int mismatches = 0, weight_mismatches = 0;
    for (T x : xs) {
        const int want = reference_segment(nodes, x), got = fbsdf::detail::table_state(t).segment(x);
        if (got != want) {
            ++mismatches;
            INFO("x = " << x << ": segment " << got << ", expected " << want);
            CHECK(got == want);
        }
        int off;
        T w[4];
        if (want >= 0 && fbsdf::catmull_rom_weights(nodes.data(), int(nodes.size()), x, off, w)) {
            CHECK(off + 1 == got);
            if (got < 0)
                continue;
            int off_s;
            T ws[4];
            fbsdf::catmull_rom_segment_weights(nodes.data(), int(nodes.size()), got, x,
                                               fbsdf::detail::table_state(t).spline_scales<T>()[got], off_s, ws);
            if (off_s != off || std::memcmp(w, ws, sizeof w) != 0) {
                ++weight_mismatches;
                INFO("x = " << x << ": weights from the scales differ");
                CHECK(off_s == off);
                CHECK(ws[0] == w[0]);
                CHECK(ws[3] == w[3]);
            }
        }
    }
    CHECK(mismatches == 0);
    CHECK(weight_mismatches == 0);
}

}  // namespace

TEST_CASE("Table::segment is the last node <= x on clustered nodes", "[spline][speed]") {
    SECTION("float") { check_segments<float>(); }
    SECTION("double") { check_segments<double>(); }
}

// The pair walk of the queries has a straight-line path for the cells whose
// sixteen neighbouring pairs are all stored and not empty (TableState::full_cell)
// and the general walk for the others. Both must give the spline blend of
// the values at the nodes, F(mu_i, mu_o) = sum_ab w_a(mu_i) w_b(mu_o)
// F(node a, node b), where an empty pair counts as zero. An isotropic lobe
// table with two inner pairs emptied has both kinds of cells; the node values
// come from eval_table at the nodes themselves (exact: tests/test_eval.cpp).
TEMPLATE_TEST_CASE("full and partial cells blend the node values alike", "[eval][speed]", float,
                   double) {
    using T = TestType;
    const fbsdf_test::LobeTable lt = fbsdf_test::iso_reflection_table(3);
    fbsdf::TableData d = lt.data();
    const int n = int(d.nodes.size());
    // Two pairs of the reflection quadrant (mu_i > 0, mu_o < 0), away from
    // its edges.
    const int empty[2][2] = {{n - 6, 5}, {n - 10, 8}};
    for (const auto &e : empty) {
        REQUIRE(d.pairs[size_t(e[0]) * n + size_t(e[1])].ms != 0);
        d.pairs[size_t(e[0]) * n + size_t(e[1])] = fbsdf::TableData::Pair{};
    }
    const fbsdf::Table table = fbsdf::Table::from_data(d, "<two empty pairs>");
    const fbsdf::BSDF<T> bsdf(table);

    // TableState::full_cell against its definition.
    int full = 0, partial = 0;
    for (int ki = 0; ki + 1 < n; ++ki)
        for (int ko = 0; ko + 1 < n; ++ko) {
            bool want = ki >= 1 && ki + 2 < n && ko >= 1 && ko + 2 < n;
            for (int i = ki - 1; want && i <= ki + 2; ++i)
                for (int o = ko - 1; want && o <= ko + 2; ++o)
                    want = table.pair(i, o).ms != 0 && fbsdf::detail::table_state(table).row_slots(i).lo <= o &&
                           o <= fbsdf::detail::table_state(table).row_slots(i).hi;
            INFO("cell " << ki << ", " << ko);
            CHECK(fbsdf::detail::table_state(table).full_cell(ki, ko) == want);
            full += want;
            partial += !want && ki >= 1 && ki + 2 < n && ko >= 1 && ko + 2 < n;
        }
    REQUIRE(full > 0);
    REQUIRE(partial > 0);

    // Float coefficients and sums: errors scale with the terms' magnitudes,
    // sum_ab |w_a w_b| R_ab sum |amp| (G = 1.4 Y - ... < 2 Y).
    double terms = 0;
    for (const fbsdf_test::Term &t : lt.terms)
        terms += std::fabs(t.amp);
    const double two_pi = 2 * 3.141592653589793;
    const float *x = table.nodes();
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    int checked[2] = {0, 0};  // full, partial
    for (int q = 0; q < 4000; ++q) {
        // Cells around the emptied pairs half of the time, anywhere else
        // in the quadrant otherwise.
        int ki, ko;
        if (q % 2 == 0) {
            const auto &e = empty[(q / 2) % 2];
            ki = e[0] - 2 + int(u(rng) * 4);
            ko = e[1] - 2 + int(u(rng) * 4);
        } else {
            ki = n / 2 + int(u(rng) * (n / 2 - 1));
            ko = int(u(rng) * (n / 2 - 1));
        }
        const double t_i = u(rng), t_o = u(rng);
        const T mu_i = T(x[ki] + t_i * (x[ki + 1] - x[ki]));
        const T mu_o = T(x[ko] + t_o * (x[ko + 1] - x[ko]));
        if (!(mu_i > T(0) && mu_o < T(0)) || fbsdf::detail::table_state(table).segment(mu_i) != ki ||
            fbsdf::detail::table_state(table).segment(mu_o) != ko)
            continue;
        const T phi_i = T(two_pi * u(rng)), phi_o = T(two_pi * u(rng));
        int oi = 0, oo = 0;
        T wi[4] = {}, wo[4] = {};
        REQUIRE(fbsdf::catmull_rom_weights(x, n, mu_i, oi, wi));
        REQUIRE(fbsdf::catmull_rom_weights(x, n, mu_o, oo, wo));
        double want[3] = {0, 0, 0}, scale = 0, size = 0;
        for (int a = 0; a < 4; ++a)
            for (int b = 0; b < 4; ++b) {
                const int i = oi + a, o = oo + b;
                if (i < 0 || i >= n || o < 0 || o >= n)
                    continue;
                const auto v = bsdf.eval_table(T(x[i]), phi_i, T(x[o]), phi_o);
                size += 2 * std::fabs(double(wi[a]) * double(wo[b])) * lt.radial(i, o) * terms;
                for (int c = 0; c < 3; ++c) {
                    want[c] += double(wi[a]) * double(wo[b]) * double(v[c]);
                    scale += std::fabs(double(wi[a]) * double(wo[b]) * double(v[c]));
                }
            }
        // eval clamps negative channels; compare where the blend is clearly
        // positive (the lobe's values are).
        if (!(want[0] > 1e-3 * scale && want[1] > 1e-3 * scale && want[2] > 1e-3 * scale))
            continue;
        const auto got = bsdf.eval_table(mu_i, phi_i, mu_o, phi_o);
        const double tol = (sizeof(T) == 4 ? 1e-5 : 1e-9) * size;
        INFO("cell " << ki << ", " << ko << (fbsdf::detail::table_state(table).full_cell(ki, ko) ? " (full)" : " (partial)"));
        for (int c = 0; c < 3; ++c)
            REQUIRE(double(got[c]) == Approx(want[c]).margin(tol));
        ++checked[fbsdf::detail::table_state(table).full_cell(ki, ko) ? 0 : 1];
    }
    CHECK(checked[0] > 500);
    CHECK(checked[1] > 500);
}

}  // namespace test_speed_paths
