// Tables held as binary16 (TableData::coeffs_f16, LoadOptions::keep_f16):
// the vector decode of simd.hpp against half_to_float on every finite half
// (also with flush-to-zero / denormals-are-zero set, as renderers do), and
// the queries of a kept f16 table against those of the same file widened to
// float at load: the decoded values are exact, so every answer must be the
// same bits.

#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>
#include <vector>

#include <fourierbsdf/fourierbsdf.hpp>
#include "support/cleared_flag.hpp"

#if defined(__SSE2__)
#include <xmmintrin.h>
#endif

namespace test_f16_storage {

namespace {

template <typename T>
bool same_bits(T a, T b) {
    return std::memcmp(&a, &b, sizeof(T)) == 0;
}

// Every half whose exponent is not 31 (the tables reject Inf and NaN), in
// every lane position and at every alignment: returns the number of lanes
// that differ from half_to_float.
template <typename T>
long decode_mismatches() {
    std::vector<uint16_t> h;
    for (uint32_t v = 0; v < 65536; ++v)
        if (fbsdf::is_finite_half(v))
            h.push_back(uint16_t(v));
    long bad = 0;
    for (size_t start = 0; start < 8; ++start)  // each value in each lane of a pack
        for (size_t k = start; k + 8 <= h.size(); k += 8) {
            const fbsdf::simd::pack8<T> p = fbsdf::simd::load8<T>(h.data() + k);
            for (int j = 0; j < 8; ++j) {
                const T want = T(fbsdf::half_to_float(h[k + j]));
                bad += same_bits(fbsdf::simd::lane(p, j), want) ? 0 : 1;
            }
        }
    return bad;
}

// Random series whose signs ring: a positive constant term and decaying
// terms of either sign, orders md_lo .. md_hi per pair (some pairs empty).
fbsdf::TableData ringing_table(int channels, int K, int md_lo, int md_hi, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    fbsdf::TableData d;
    const int n = 10;
    for (int k = 0; k < n; ++k)
        d.nodes.push_back(float(-1.0 + 2.0 * k / (n - 1)));
    d.nodes[4] = -0.1f;
    d.nodes[5] = 0.0f;
    d.nodes.insert(d.nodes.begin() + 5, 0.0f);  // the doubled mu = 0 node
    const int nn = int(d.nodes.size());
    d.channels = channels;
    d.eta = 1.5f;
    d.pairs.resize(size_t(nn) * nn);
    for (int i = 0; i < nn; ++i)
        for (int o = 0; o < nn; ++o) {
            if (u(rng) < 0.1)
                continue;
            auto &p = d.pairs[size_t(i) * nn + o];
            const int md = md_lo + int(u(rng) * (md_hi - md_lo + 1)) % (md_hi - md_lo + 1);
            p.offset = uint32_t(d.coeffs.size());
            p.ms = uint16_t(2 * K + 1);
            p.md = uint16_t(md);
            const double scale = 0.2 + 3.0 * u(rng);
            for (int c = 0; c < channels; ++c)
                for (int s = -K; s <= K; ++s)
                    for (int j = 0; j < md; ++j) {
                        double v = scale * (1.0 + 0.1 * c) * (u(rng) - 0.45) /
                                   (1.0 + 0.3 * j + 0.5 * std::abs(s));
                        if (s == 0 && j == 0)
                            v = scale * (1.0 + 0.1 * c);
                        if (u(rng) < 0.02)
                            v = (u(rng) - 0.5) * 1e-6;  // subnormal as a half
                        d.coeffs.push_back(float(v));
                    }
        }
    d.metadata = "{}";
    return d;
}

struct Dir {
    double x, y, z;
};

Dir sphere(std::mt19937 &rng) {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const double z = 2.0 * u(rng) - 1.0, r = std::sqrt(std::max(0.0, 1.0 - z * z)),
                 p = 6.283185307179586 * u(rng);
    return {r * std::cos(p), r * std::sin(p), z};
}

// Every query of `a` (binary16) and `b` (float) agrees bit for bit; returns
// the number of queries with a non-zero pdf, so that callers see coverage.
template <typename T>
int compare_queries(const fbsdf::Table &a, const fbsdf::Table &b, unsigned seed, int queries) {
    const fbsdf::BSDF<T> fa(a), fb(b);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    int positive = 0;
    for (int q = 0; q < queries; ++q) {
        const Dir wi = sphere(rng), wo = sphere(rng);
        const T u1 = T(u(rng)), u2 = T(u(rng));
        const auto ea = fa.eval(wi, wo), eb = fb.eval(wi, wo);
        for (int c = 0; c < 3; ++c)
            REQUIRE(same_bits(ea[c], eb[c]));
        const T pa = fa.pdf(wi, wo), pb = fb.pdf(wi, wo);
        REQUIRE(same_bits(pa, pb));
        positive += pa > T(0) ? 1 : 0;
        const auto qa = fa.eval_pdf(wi, wo), qb = fb.eval_pdf(wi, wo);
        REQUIRE(same_bits(qa.pdf, qb.pdf));
        REQUIRE(same_bits(qa.value[0], qb.value[0]));
        const auto sa = fa.sample(wi, u1, u2), sb = fb.sample(wi, u1, u2);
        REQUIRE(sa.valid == sb.valid);
        REQUIRE(same_bits(sa.wo.x, sb.wo.x));
        REQUIRE(same_bits(sa.wo.z, sb.wo.z));
        REQUIRE(same_bits(sa.pdf, sb.pdf));
        for (int c = 0; c < 3; ++c)
            REQUIRE(same_bits(sa.weight[c], sb.weight[c]));
    }
    return positive;
}

}  // namespace

TEST_CASE("binary16 decode in packs equals half_to_float on every finite half", "[f16]") {
    CHECK(decode_mismatches<float>() == 0);
    CHECK(decode_mismatches<double>() == 0);
#if defined(__SSE2__)
    // Flush-to-zero and denormals-are-zero: subnormal halves must survive
    // (the decode never puts a subnormal through float arithmetic).
    const unsigned csr = _mm_getcsr();
    _mm_setcsr(csr | 0x8040u);  // FTZ (bit 15) | DAZ (bit 6)
    const long f = decode_mismatches<float>(), d = decode_mismatches<double>();
    _mm_setcsr(csr);
    CHECK(f == 0);
    CHECK(d == 0);
#endif
}

TEST_CASE("tables kept as binary16 answer exactly as the same file widened to float", "[f16]") {
    struct Case {
        const char *label;
        int channels, K, md_lo, md_hi;
    };
    // Short rows (below one pack), rows of a few packs, rows past kChunk
    // (the blocked series), anisotropic tables (the s rows), and pair
    // blocks too large to be widened at once (converted row by row).
    const Case cases[] = {
        {"iso Y, 2 .. 12 orders", 1, 0, 2, 12},
        {"iso RGB, 20 .. 40 orders", 3, 0, 20, 40},
        {"iso Y, 250 .. 300 orders", 1, 0, 250, 300},
        {"aniso RGB, K 2, 5 .. 30 orders", 3, 2, 5, 30},
        {"aniso RGB, K 2, 230 .. 300 orders", 3, 2, 230, 300},
    };
    unsigned seed = 11;
    for (const Case &c : cases) {
        INFO(c.label);
        const fbsdf::Table t =
            fbsdf::Table::from_data(ringing_table(c.channels, c.K, c.md_lo, c.md_hi, seed++));
        fbsdf::FbsdfOptions o;
        o.precision = fbsdf::Precision::f16;
        const std::vector<unsigned char> bytes = fbsdf::encode_fbsdf(t, o);
        fbsdf::LoadOptions widen;
        widen.keep_f16 = false;
        const fbsdf::Table h = fbsdf::decode_fbsdf(bytes.data(), bytes.size(), "f16");
        const fbsdf::Table w = fbsdf::decode_fbsdf(bytes.data(), bytes.size(), "widened", widen);
        REQUIRE(h.f16());
        REQUIRE(!w.f16());
        REQUIRE(h.coeffs(h.pair(0, 0)) == nullptr);
        REQUIRE(h.coeff_count() == w.coeff_count());
        REQUIRE(h.float_data().coeffs == w.data().coeffs);
        // Half the coefficient bytes.
        CHECK(double(h.memory_bytes()) <=
              double(w.memory_bytes()) - 1.9 * double(h.coeff_count()));
        // Written back, the kept table gives the file it came from.
        REQUIRE(fbsdf::encode_fbsdf(h, o) == bytes);
        // Same certificates; the envelopes' bin count follows the bytes of
        // the coefficients (detail/ringing/build.hpp), so the comparison of pdf and
        // sample needs equal counts: these tables' envelopes fit either way.
        REQUIRE(fbsdf::detail::table_state(h).ringing().bins == fbsdf::detail::table_state(w).ringing().bins);
        REQUIRE(fbsdf::detail::table_state(h).ringing().azimuth_ok == fbsdf::detail::table_state(w).ringing().azimuth_ok);
        REQUIRE(fbsdf::detail::table_state(h).ringing().marginal_ok == fbsdf::detail::table_state(w).ringing().marginal_ok);
        const int queries = c.md_hi > 200 ? 800 : 3000;
        CHECK(compare_queries<float>(h, w, 5, queries) > queries / 10);
        CHECK(compare_queries<double>(h, w, 6, queries) > queries / 10);
#if FBSDF_F16C_AT_RUN_TIME
        // The same without the run-time F16C conversion (the portable decode
        // of every value as it is read), where the CPU has F16C.
        const fbsdf_test::ClearedFlag portable(fbsdf::simd::f16c_available());
        CHECK(compare_queries<float>(h, w, 7, queries / 2) > queries / 20);
        CHECK(compare_queries<double>(h, w, 8, queries / 2) > queries / 20);
#endif
    }
}

}  // namespace test_f16_storage
