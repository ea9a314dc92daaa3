// The query paths as a renderer built with -mavx2 -mfma -mf16c gets them:
// simd.hpp then keeps a pack of eight floats in one 32-byte register (four
// doubles per register), the compiler fuses multiply-adds, and binary16
// coefficients are converted by F16C. The default build (the rest of the
// tests) never compiles those branches.

#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include <fourierbsdf/fourierbsdf.hpp>
#include "../support/test_tables.hpp"
#include "plain_bsdf.hpp"

#if !defined(__AVX2__) || !defined(__FMA__) || !defined(__F16C__)
#error "tests/avx is meant to be compiled with -mavx2 -mfma -mf16c"
#endif

namespace {

struct Vec {
    double x, y, z;
};

template <typename T>
void check_packs() {
    namespace s = fbsdf::simd;
    static_assert(s::kVectorBytes == 32, "AVX build: 32-byte vectors");
    alignas(64) float f[8];
    alignas(64) T t[8], out[8];
    for (int j = 0; j < 8; ++j) {
        f[j] = float(j) * 0.75f - 2.5f;
        t[j] = T(j * j) - T(3);
    }
    const s::pack8<T> a = s::load8<T>(f), b = s::load8t<T>(t);
    s::store8<T>(out, a * b + s::splat8<T>(T(2)) - b);
    for (int j = 0; j < 8; ++j) {
        CHECK(s::lane(a, j) == T(f[j]));
        CHECK(s::lane(b, j) == t[j]);
        CHECK(out[j] == Approx(double(T(f[j]) * t[j] + T(2) - t[j])).epsilon(1e-6));
    }
    T sum = 0;
    for (int j = 0; j < 8; ++j)
        sum += t[j];
    CHECK(s::hsum8<T>(b) == Approx(double(sum)));
    alignas(64) double d[8];
    for (int j = 0; j < 8; ++j)
        d[j] = 1.0 / (j + 1);
    s::store8_from<T>(out, s::load8t<double>(d));
    for (int j = 0; j < 8; ++j)
        CHECK(out[j] == T(d[j]));
    // Envelope codes: every int8 value, in each of the eight lanes.
    int8_t codes[8];
    for (int q = -128; q < 128; ++q)
        for (int lane = 0; lane < 8; ++lane) {
            for (int j = 0; j < 8; ++j)
                codes[j] = int8_t(j == lane ? q : j - 4);
            const s::pack8<T> v = s::load8_squares<T>(codes);
            for (int j = 0; j < 8; ++j) {
                const int c = codes[j];
                REQUIRE(s::lane(v, j) == T(c * (c < 0 ? -c : c)));
            }
        }
    // binary16 through F16C: every finite half, against half_to_float.
    std::vector<uint16_t> h;
    for (uint32_t v = 0; v < 65536; ++v)
        if (fbsdf::is_finite_half(v))
            h.push_back(uint16_t(v));
    long bad = 0;
    for (size_t k = 0; k + 8 <= h.size(); k += 8) {
        const s::pack8<T> v = s::load8<T>(h.data() + k);
        for (int j = 0; j < 8; ++j)
            bad += s::lane(v, j) == T(fbsdf::half_to_float(h[k + j])) ? 0 : 1;
    }
    CHECK(bad == 0);
}

Vec hemisphere(std::mt19937_64 &rng, double sign) {
    std::uniform_real_distribution<double> U(0, 1);
    const double z = U(rng), r = std::sqrt(1 - z * z), p = 2 * fbsdf::kPi * U(rng);
    return {r * std::cos(p), r * std::sin(p), sign * z};
}

// eval against the plain reference (per-term cos, double), and the
// sampler's own consistency: pdf(wi, wo) == sample's pdf, weight * pdf == eval.
// `reference`: the table with float coefficients for the plain reference
// (table itself unless it is held as binary16).
template <typename T>
void check_queries(const fbsdf::Table &table, double tol, const fbsdf::Table *reference = nullptr) {
    const fbsdf::BSDF<T> b(table);
    const bench::PlainBSDF<double> plain(reference ? *reference : table);
    std::mt19937_64 rng(20141215);
    std::uniform_real_distribution<double> U(0, 1);
    double peak = 0;
    std::vector<std::pair<Vec, Vec>> q;
    for (int k = 0; k < 3000; ++k) {
        q.push_back({hemisphere(rng, 1), hemisphere(rng, k % 3 == 0 ? -1 : 1)});
        peak = std::max(peak, plain.eval(q.back().first, q.back().second).v[0]);
    }
    int compared = 0, sampled = 0;
    for (const auto &wv : q) {
        const auto e = b.eval(wv.first, wv.second);
        const auto r = plain.eval(wv.first, wv.second);
        for (int c = 0; c < 3; ++c) {
            INFO("channel " << c << " plain " << r.v[c] << " library " << e[c]);
            REQUIRE(std::abs(double(e[c]) - r.v[c]) <= tol * std::max(std::abs(r.v[c]), 1e-3 * peak));
        }
        ++compared;
        const auto s = b.sample(wv.first, T(U(rng)), T(U(rng)));
        if (!s.valid)
            continue;
        ++sampled;
        const T p = b.pdf(wv.first, s.wo);
        REQUIRE(p == s.pdf);
        const auto es = b.eval(wv.first, s.wo);
        for (int c = 0; c < 3; ++c)
            REQUIRE(double(s.weight[c]) * double(s.pdf) ==
                    Approx(double(es[c])).epsilon(sizeof(T) == 4 ? 1e-4 : 1e-9).margin(1e-30));
    }
    CHECK(compared == 3000);
    CHECK(sampled > 2000);
}

}  // namespace

TEST_CASE("AVX build: packs equal their scalar definitions", "[avx]") {
    check_packs<float>();
    check_packs<double>();
}

TEST_CASE("AVX build: eval equals the plain reference, sample is consistent with pdf and eval",
          "[avx]") {
    using namespace fbsdf_test;
    const fbsdf::Table iso = fbsdf_test::ragged(iso_reflection_table(3, 60).data(), 1);
    const fbsdf::Table aniso = fbsdf_test::ragged(aniso_reflection_table(3, 20).data(), 2);
    const fbsdf::Table trans = fbsdf_test::ragged(transmissive_table(1, 30).data(), 3);
    for (const fbsdf::Table *t : {&iso, &aniso, &trans}) {
        check_queries<float>(*t, 2e-4);
        check_queries<double>(*t, 1e-9);
        const auto f16 = fbsdf_test::as_f16(*t);
        REQUIRE(f16.first.f16());
        check_queries<float>(f16.first, 2e-4, &f16.second);
        check_queries<double>(f16.first, 1e-9, &f16.second);
    }
}
