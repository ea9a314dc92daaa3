// No NaN or Inf out of any query, over a sweep of the awkward inputs: mu = 0
// and +-1, exact node values (including the doubled zero), phi at 0 and
// 2 pi, and NaN / Inf / zero-length directions.

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <random>
#include <type_traits>
#include <utility>
#include <vector>

#include "support/chi2.hpp"
#include "support/test_tables.hpp"

namespace test_nan_sweep {

using namespace fbsdf_test;

namespace {

template <typename T>
bool finite_spectrum(const fbsdf::Spectrum<T> &s) {
    return std::isfinite(s[0]) && std::isfinite(s[1]) && std::isfinite(s[2]) && s[0] >= 0 &&
           s[1] >= 0 && s[2] >= 0;
}

template <typename T>
void sweep(const fbsdf::Table &table) {
    fbsdf::BSDF<T> b(table);
    using V = std::conditional_t<sizeof(T) == 4, Vec3f, Vec3>;
    std::vector<double> mus = {-1.0, -0.999999, -0.5, -1e-7, -0.0, 0.0, 1e-7, 0.02, 0.5, 0.999999, 1.0};
    for (int k = 0; k < table.node_count(); ++k) {
        mus.push_back(table.nodes()[k]);
        mus.push_back(-table.nodes()[k]);
    }
    const double phis[] = {0.0, 1e-12, 0.5, kPi, 2 * kPi - 1e-12, 2 * kPi, -0.3, 7.0};
    std::vector<V> dirs;
    for (double mu : mus)
        for (double phi : phis) {
            double st = std::sqrt(std::max(0.0, 1 - mu * mu));
            dirs.push_back(V{T(st * std::cos(phi)), T(st * std::sin(phi)), T(mu)});
        }
    const T nan = std::numeric_limits<T>::quiet_NaN(), inf = std::numeric_limits<T>::infinity();
    const V bad[] = {{0, 0, 0}, {nan, 0, 1}, {0, nan, 0}, {0, 0, nan}, {inf, 0, 0}, {0, -inf, 1},
                     {inf, inf, inf}, {T(1e-30), 0, 0}, {T(1e30), T(1e30), T(1e30)}, {0, 0, -0.0f}};
    for (const V &v : bad)
        dirs.push_back(v);
    const T us[] = {T(0), T(0.5), T(1) - std::numeric_limits<T>::epsilon(), T(1), nan, -inf};
    long queries = 0;
    for (const V &wi : dirs) {
        for (size_t j = 0; j < dirs.size(); j += 7) {
            const V &wo = dirs[j];
            auto e = b.eval(wi, wo);
            T p = b.pdf(wi, wo);
            auto ep = b.eval_pdf(wi, wo);
            REQUIRE(finite_spectrum(e));
            REQUIRE(finite_spectrum(ep.value));
            REQUIRE(std::isfinite(p));
            REQUIRE(p >= 0);
            REQUIRE(std::isfinite(ep.pdf));
            REQUIRE(std::isfinite(b.radiance_scale(wi, wo)));
            ++queries;
        }
        for (T u1 : us)
            for (T u2 : us) {
                auto s = b.sample(wi, u1, u2);
                if (!s.valid)
                    continue;
                REQUIRE(std::isfinite(s.wo.x));
                REQUIRE(std::isfinite(s.wo.y));
                REQUIRE(std::isfinite(s.wo.z));
                REQUIRE(std::isfinite(s.pdf));
                REQUIRE(s.pdf > 0);
                REQUIRE(finite_spectrum(s.weight));
            }
    }
    // Angle-level queries with awkward angles.
    for (double mi : mus)
        for (double mo : mus)
            for (double phi : phis) {
                REQUIRE(finite_spectrum(b.eval_angles(T(mi), T(phi), T(mo), T(-phi))));
                T p = b.pdf_angles(T(mi), T(phi), T(mo), T(2 * phi));
                REQUIRE((std::isfinite(p) && p >= 0));
            }
    REQUIRE(b.pdf_angles(nan, T(0), T(0.5), T(0)) == T(0));
    CHECK(queries > 1000);
}

}  // namespace

TEMPLATE_TEST_CASE("no NaN or Inf out of any query on awkward inputs", "[robust]", float, double) {
    for (const LobeTable &lt :
         {iso_reflection_table(1), aniso_reflection_table(3), transmissive_table(3), bilinear_table(1)})
        sweep<TestType>(lt.table());
}

// Every order in phi_s a file may have (kMaxOrderS): until 2026-12-22 the
// per-s trig block of eval / pdf held 2048 entries, 2K + 1 rows of eight
// needed 4088 at K = 255, and the queries wrote past it (ASan's run of
// [robust] in scripts/run-sanitizers.sh reports that).
TEMPLATE_TEST_CASE("queries on a table of the largest order in phi_s stay in bounds", "[robust]",
                   float, double) {
    const fbsdf::Table t = max_order_s_table().table();
    REQUIRE(t.max_order_s() == fbsdf::kMaxOrderS);
    sweep<TestType>(t);
}

// The grid sampler (sampling_grid.hpp) on the same kind of inputs, and with
// GridOptions outside their ranges.
TEST_CASE("grid sampler: no NaN or Inf on edge directions and bad input", "[robust][grid]") {
    const bool aniso = GENERATE(false, true);
    const fbsdf::Table table =
        aniso ? aniso_reflection_table(3).table() : transmissive_table(3).table();
    INFO((aniso ? "anisotropic" : "isotropic, transmissive") << " table");
    const float nan = std::numeric_limits<float>::quiet_NaN(),
                inf = std::numeric_limits<float>::infinity();
    // Options outside their ranges are clamped, not trusted.
    fbsdf::GridOptions odd;
    odd.mu_bins = -3;
    odd.min_phi_bins = 0;
    odd.max_phi_bins = 1 << 30;
    odd.bins_per_order = std::numeric_limits<double>::quiet_NaN();
    odd.defensive = 2.0;
    odd.phi_i_nodes = aniso ? 1 << 30 : -5;
    for (const fbsdf::SamplingGrid &grid :
         {fbsdf::SamplingGrid(table), fbsdf::SamplingGrid(table, odd)}) {
        REQUIRE(!grid.empty());
        const fbsdf::BSDF<float> b(table, grid);
        std::vector<float> mus = {-1.f, -0.5f, -0.f, 0.f, 1e-30f, 0.5f, 1.f};
        for (float x : table.data().nodes)
            mus.push_back(x);
        const std::vector<float> phis = {0.f, 1.f, 3.14159265f, 6.2831853f};
        std::vector<Vec3> dirs = {{nan, 0, 1}, {0, 0, inf}, {0, 0, 0}, {1e-30f, 0, 0}};
        for (float m : mus)
            for (float p : phis) {
                const float st = std::sqrt(std::max(0.f, 1 - m * m));
                dirs.push_back({st * std::cos(p), st * std::sin(p), m});
            }
        for (const Vec3 &wi : dirs) {
            for (const Vec3 &wo : dirs) {
                const float p = b.pdf(wi, wo);
                REQUIRE(std::isfinite(p));
                REQUIRE(p >= 0);
                const auto ep = b.eval_pdf(wi, wo);
                REQUIRE(ep.pdf == p);
            }
            for (float u : {0.f, 0.3f, 0.5f, 0.99999994f, 1.f, nan}) {
                const auto s = b.sample(wi, u, 1.f - u);
                if (!s.valid)
                    continue;
                REQUIRE(std::isfinite(s.pdf));
                REQUIRE(s.pdf > 0);
                for (int ch = 0; ch < 3; ++ch)
                    REQUIRE(std::isfinite(s.weight[ch]));
                REQUIRE(std::isfinite(s.wo.x + s.wo.y + s.wo.z));
            }
        }
    }
}

// What a renderer may hand the library by mistake: a Table never loaded, a
// grid built from another table, a NaN azimuth for rho. No value, and no
// read outside the objects (this file also runs under ASan + UBSan).
TEST_CASE("an empty table, a grid of another table, rho of a NaN azimuth", "[robust][grid]") {
    // A BSDF keeps pointers: it is not made from temporaries.
    static_assert(!std::is_constructible<fbsdf::BSDF<float>, fbsdf::Table &&>::value, "");
    static_assert(!std::is_constructible<fbsdf::BSDF<float>, const fbsdf::Table &,
                                         fbsdf::SamplingGrid &&>::value, "");
    static_assert(std::is_constructible<fbsdf::BSDF<float>, const fbsdf::Table &,
                                        const fbsdf::SamplingGrid &>::value, "");
    // A default BSDF views an empty table.
    std::vector<fbsdf::BSDF<double>> materials(2);
    CHECK(materials[0].pdf(direction<Vec3>(0.7, 0.3), direction<Vec3>(0.4, 2.0)) == 0.0);
    CHECK(!materials[1].sample(direction<Vec3>(0.7, 0.3), 0.3, 0.6).valid);

    const fbsdf::Table empty;
    const fbsdf::BSDF<double> e(empty);
    const Vec3 wi = direction<Vec3>(0.7, 0.3), wo = direction<Vec3>(0.4, 2.0);
    CHECK(e.eval(wi, wo).is_black());
    CHECK(e.pdf(wi, wo) == 0.0);
    CHECK(!e.sample(wi, 0.3, 0.6).valid);
    CHECK(e.rho(0.5, 0.0) == 0.0);

    LobeTable coarse = iso_reflection_table(1);
    coarse.nodes = make_nodes(9, true);
    const fbsdf::Table small = iso_reflection_table(1).table(),
                       aniso = aniso_reflection_table(1).table(), other = coarse.table();
    REQUIRE(other.node_count() != small.node_count());
    const fbsdf::SamplingGrid of_aniso(aniso), of_small(small), of_other(other);
    // Another table's grid (another node count, or the other kind) is not
    // used: the Fourier density, bit for bit.
    const std::pair<const fbsdf::Table *, const fbsdf::SamplingGrid *> pairs[] = {
        {&small, &of_aniso}, {&small, &of_other}, {&aniso, &of_small}, {&aniso, &of_other}};
    for (const auto &tg : pairs) {
        const fbsdf::BSDF<double> g(*tg.first, *tg.second), f(*tg.first);
        std::mt19937_64 rng(11);
        for (int k = 0; k < 2000; ++k) {
            const Vec3 a = direction<Vec3>(uniform01<double>(rng), 6.0 * uniform01<double>(rng));
            const Vec3 b = direction<Vec3>(uniform01<double>(rng), 6.0 * uniform01<double>(rng));
            REQUIRE(g.pdf(a, b) == f.pdf(a, b));
        }
    }
    for (double phi : {std::nan(""), std::numeric_limits<double>::infinity(),
                       -std::numeric_limits<double>::infinity()}) {
        CHECK(fbsdf::BSDF<double>(aniso).rho(0.5, phi) == 0.0);
        CHECK(fbsdf::BSDF<float>(aniso).rho(0.5f, float(phi)) == 0.0f);
    }
    CHECK(fbsdf::BSDF<double>(aniso).rho(0.5, 1.0) > 0.0);
    // The node count of a lobe too narrow for an int of 11 / width.
    CHECK(fbsdf::automatic_nodes_per_hemisphere(1e-300) == 200);
}

}  // namespace test_nan_sweep
