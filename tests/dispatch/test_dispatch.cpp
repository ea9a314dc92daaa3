// The AVX2 copy of the queries (bsdf.hpp, FBSDF_DISPATCH_AVX2) against the
// default copy, in a build with the default flags: both must give the same
// results bit for bit, on every query of the public API, so that a renderer
// gets the same image on any CPU. Its own executable: on a build without
// the copy (not GCC on x86-64, or compiled for AVX2 already) or a CPU
// without AVX2, main exits with 77 and ctest reports the test as skipped.

#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <fourierbsdf/fourierbsdf.hpp>
#include "../support/cleared_flag.hpp"
#include "../support/test_tables.hpp"

namespace {

struct Dir {
    double x = 0, y = 0, z = 0;
};

template <typename T>
bool same(const T &a, const T &b) {
    return std::memcmp(&a, &b, sizeof(T)) == 0;
}

template <typename T>
std::vector<Dir> directions(std::mt19937_64 &rng, int count) {
    std::uniform_real_distribution<double> U(0, 1);
    std::vector<Dir> d;
    for (int k = 0; k < count; ++k) {
        const double z = 2 * U(rng) - 1, r = std::sqrt(std::max(0.0, 1 - z * z)),
                     p = 2 * fbsdf::kPi * U(rng);
        d.push_back({r * std::cos(p), r * std::sin(p), z});
    }
    // Poles, the horizon, a zero-length and a NaN direction.
    const double nan = std::numeric_limits<double>::quiet_NaN();
    for (Dir e : {Dir{0, 0, 1}, Dir{0, 0, -1}, Dir{1, 0, 0}, Dir{0, -1, 0}, Dir{0, 0, 0},
                  Dir{nan, 0, 1}, Dir{1e-200, 0, 1e-200}})
        d.push_back(e);
    return d;
}

// Every query of b (AVX2 copy) and a (default copy) on the same inputs;
// returns how many had a positive pdf.
// With `grid`, both use that sampling grid (the grid sampler).
template <typename T>
int compare(const fbsdf::Table &table, unsigned seed, const fbsdf::SamplingGrid *grid = nullptr) {
    bool &avx2 = fbsdf::simd::avx2_available();
    avx2 = true;
    const fbsdf::BSDF<T> b(table, grid);
    avx2 = false;
    const fbsdf::BSDF<T> a(table, grid);
    avx2 = true;
    REQUIRE(std::string(b.isa()) == "avx2");
    REQUIRE(std::string(a.isa()) == "default");
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> U(0, 1);
    const std::vector<Dir> wi = directions<T>(rng, 1500), wo = directions<T>(rng, 1500);
    int positive = 0;
    for (size_t k = 0; k < wi.size(); ++k) {
        INFO("query " << k);
        const Dir &i = wi[k], &o = wo[k];
        const auto ea = a.eval(i, o), eb = b.eval(i, o);
        REQUIRE(same(ea, eb));
        const T pa = a.pdf(i, o), pb = b.pdf(i, o);
        REQUIRE(same(pa, pb));
        positive += pa > T(0) ? 1 : 0;
        const auto qa = a.eval_pdf(i, o), qb = b.eval_pdf(i, o);
        REQUIRE(same(qa.value, qb.value));
        REQUIRE(same(qa.pdf, qb.pdf));
        const T u1 = T(U(rng)), u2 = T(U(rng));
        const auto sa = a.sample(i, u1, u2), sb = b.sample(i, u1, u2);
        REQUIRE(sa.valid == sb.valid);
        REQUIRE(sa.reflection == sb.reflection);
        REQUIRE(same(sa.wo.x, sb.wo.x));
        REQUIRE(same(sa.wo.y, sb.wo.y));
        REQUIRE(same(sa.wo.z, sb.wo.z));
        REQUIRE(same(sa.pdf, sb.pdf));
        REQUIRE(same(sa.weight, sb.weight));
        const T mi = T(2 * U(rng) - 1), pi = T(2 * fbsdf::kPi * U(rng)), mo = T(2 * U(rng) - 1),
                po = T(2 * fbsdf::kPi * U(rng));
        REQUIRE(same(a.eval_table(mi, pi, mo, po), b.eval_table(mi, pi, mo, po)));
        REQUIRE(same(a.pdf_table(mi, pi, mo, po), b.pdf_table(mi, pi, mo, po)));
        const auto ta = a.eval_pdf_table(mi, pi, mo, po), tb = b.eval_pdf_table(mi, pi, mo, po);
        REQUIRE(same(ta.value, tb.value));
        REQUIRE(same(ta.pdf, tb.pdf));
        REQUIRE(same(a.eval_angles(mi, pi, mo, po), b.eval_angles(mi, pi, mo, po)));
        REQUIRE(same(a.pdf_angles(mi, pi, mo, po), b.pdf_angles(mi, pi, mo, po)));
    }
    // Every cell at its corners and centre, so that each stored pair (the
    // first ones of the coefficient array too) is met.
    const float *nodes = table.nodes();
    const int n = table.node_count();
    for (int i = 0; i + 1 < n; ++i)
        for (int o = 0; o + 1 < n; ++o)
            for (int c = 0; c < 2; ++c) {
                const T mi = c ? T(0.5) * (T(nodes[i]) + T(nodes[i + 1])) : T(nodes[i]),
                        mo = c ? T(0.5) * (T(nodes[o]) + T(nodes[o + 1])) : T(nodes[o]),
                        pi = T(2 * fbsdf::kPi * U(rng)), po = T(2 * fbsdf::kPi * U(rng));
                INFO("cell " << i << ", " << o);
                REQUIRE(same(a.eval_table(mi, pi, mo, po), b.eval_table(mi, pi, mo, po)));
                const auto ta = a.eval_pdf_table(mi, pi, mo, po),
                           tb = b.eval_pdf_table(mi, pi, mo, po);
                REQUIRE(same(ta.value, tb.value));
                REQUIRE(same(ta.pdf, tb.pdf));
            }
    return positive;
}

// A ragged table whose first stored pair (offset 0) has 3 to 7 columns: a
// short row with no eight values below it, which the row sums must lay into
// their lanes as they do every other short row (both copies, both storage
// types).
fbsdf::Table short_first_pair(const fbsdf::TableData &d) {
    for (unsigned seed = 1; seed < 1000; ++seed) {
        fbsdf::Table t = fbsdf_test::ragged(d, seed);
        for (size_t k = 0; k < fbsdf::detail::table_state(t).slot_count(); ++k) {
            const fbsdf::TableData::Pair &p = fbsdf::detail::table_state(t).pair_slot_data()[k];
            if (p.ms != 0 && p.offset == 0 && p.md >= 3 && p.md < 8)
                return t;
        }
    }
    FAIL("no seed gives a short first pair");
    return fbsdf::Table();
}

}  // namespace

TEST_CASE("the AVX2 copy of the queries gives the default copy's results bit for bit",
          "[dispatch]") {
    using namespace fbsdf_test;
    // compare() switches the flag; it ends as the CPU has it.
    const ClearedFlag restore(fbsdf::simd::avx2_available());
    // Rows of every length mod 8 and under 8 (ragged), a cosine table
    // (isotropic), an anisotropic one, and one that transmits; each also
    // held as binary16. The ringing tables (negative lobes) bring the floors
    // and the defensive lobe.
    std::vector<fbsdf::Table> tables;
    tables.push_back(ragged(iso_reflection_table(3, 60).data(), 1));
    tables.push_back(ragged(aniso_reflection_table(3, 20).data(), 2));
    tables.push_back(ragged(transmissive_table(1, 30).data(), 3));
    tables.push_back(iso_reflection_table(1, 24).table());
    tables.push_back(short_first_pair(iso_reflection_table(3, 30).data()));
    const size_t plain = tables.size();
    for (size_t k = 0; k < plain; ++k)
        tables.push_back(as_f16(tables[k]).first);
    tables.push_back(ringing_table(false, true, 1).table());
    tables.push_back(ringing_table(true, false, 3).table());
    for (size_t k = 0; k < tables.size(); ++k) {
        INFO("table " << k);
        CHECK(compare<float>(tables[k], 10 + unsigned(k)) > 100);
        CHECK(compare<double>(tables[k], 30 + unsigned(k)) > 100);
        const fbsdf::SamplingGrid grid(tables[k]);
        if (!grid.empty()) {
            INFO("with a sampling grid");
            CHECK(compare<float>(tables[k], 50 + unsigned(k), &grid) > 100);
            CHECK(compare<double>(tables[k], 70 + unsigned(k), &grid) > 100);
        }
    }
}

// (main: tests/catch_main.cpp)
int fbsdf_test_skip() {
#if FBSDF_DISPATCH_AVX2
    if (!fbsdf::simd::avx2_available()) {
        std::printf("SKIPPED: this CPU does not run the AVX2 copy\n");
        return 77;
    }
    return 0;
#else
    std::printf("SKIPPED: this build has no AVX2 copy of the queries (FBSDF_DISPATCH_AVX2)\n");
    return 77;
#endif
}
