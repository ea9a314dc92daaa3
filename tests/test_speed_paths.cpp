// The lookups of the query hot path against their plain definitions:
// Table::segment (bucket grid, two branch-free steps and a fallback scan)
// must give the segment catmull_rom_weights finds by binary search, also on
// nodes clustered far closer than any bucket, and the weights from the
// table's precomputed derivative scales (Table::spline_scales) must be
// catmull_rom_weights' bit for bit.

#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include <fourierbsdf/spline.hpp>
#include <fourierbsdf/table.hpp>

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
        const int want = reference_segment(nodes, x), got = t.segment(x);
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
                                               t.spline_scales<T>()[got], off_s, ws);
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
