// Hard numerical cases: very specular tables (orders above 1000,
// 400 nodes), tables that ring, empty and all-zero pairs, all-transmission,
// eta 1 and 2.5, the Newton / bisection solvers on non-monotone and flat
// CDFs, and directions at every edge (grazing, poles, exact nodes, the
// doubled zero, phi at 0 / 2 pi / negative, unnormalized, NaN, Inf, zero).
// Everything must come out finite with pdf >= 0; where the interpolated
// table is non-negative the sampler must also pass the chi-square test.

#include <catch2/catch.hpp>

#include <fourierbsdf/fourierbsdf.hpp>

#include "support/chi2.hpp"
#include "support/test_tables.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <string>
#include <utility>
#include <vector>

#if __has_include(<fourierbsdf/build/project.hpp>)
#include <fourierbsdf/build/analytic.hpp>
#include <fourierbsdf/build/project.hpp>
#define FBSDF_HARD_HAVE_PROJECT 1
#endif

namespace test_hard_cases {

namespace {

using fbsdf_test::LobeTable;
using fbsdf_test::Term;
using fbsdf_test::Vec3;
using fbsdf_test::Vec3f;
using fbsdf::kPi;

constexpr double kInf = std::numeric_limits<double>::infinity();
const double kNaN = std::nan("");

// ---------------------------------------------------------------------------
// Tables.

// The refracted cosine (table convention: mu_o has the sign of mu_i in
// transmission) for a relative index eta (interior over exterior).
double refracted(double mu_i, double eta) {
    const double e = mu_i > 0 ? eta : 1.0 / eta;
    const double sin_t2 = (1 - mu_i * mu_i) / (e * e);
    return sin_t2 < 1 ? std::copysign(std::sqrt(1 - sin_t2), mu_i) : 0.0;
}

// A specular table: Gaussian ridges of width `width` (in mu) around the
// mirror cosine and, with `transmit`, the refracted one, times a Fejer kernel
// of order `order` in phi_d (non-negative, width about 2 pi / order). Pairs
// where the ridge is below `cutoff` are left empty, as a projector would.
LobeTable specular_table(int m_per_side, double width, int order, bool reflect, bool transmit,
                         float eta, double cutoff, int channels = 1) {
    LobeTable t;
    t.nodes = fbsdf_test::make_nodes(m_per_side, true);
    t.channels = channels;
    t.eta = eta;
    const std::vector<float> x = t.nodes;
    t.radial = [x, width, reflect, transmit, eta, cutoff](int i, int o) {
        const int si = fbsdf_test::node_side(x, size_t(i)), so = fbsdf_test::node_side(x, size_t(o));
        const double mi = x[size_t(i)], mo = x[size_t(o)];
        double r = 0.0;
        if (si != so && reflect) {
            const double d = mo + mi;
            r = std::exp(-d * d / (2 * width * width));
        } else if (si == so && transmit) {
            const double d = mo - refracted(mi, eta);
            r = 0.5 * std::exp(-d * d / (2 * width * width));
        }
        return r < cutoff ? 0.0 : r / width;
    };
    t.terms = fbsdf_test::fejer_terms(order, 1.0 / order);
    return t;
}

// A table that rings: the Dirichlet kernel (equal coefficients, truncated),
// whose series has negative side lobes, on a ridge sampled too coarsely for
// its width (the Catmull-Rom spline undershoots below zero between nodes).
LobeTable ringing_table(int channels) {
    LobeTable t = specular_table(8, 0.05, 2, true, false, 1.0f, 0.0, channels);
    t.terms.clear();
    for (int d = 0; d < 40; ++d)
        t.terms.push_back({0, d, d == 0 ? 0.05 : 0.1});
    t.terms.push_back({2, 3, 0.02});  // and an anisotropic part
    return t;
}

// Non-empty pairs whose coefficients are all exactly zero, beside empty rows.
fbsdf::TableData zero_pairs_table() {
    fbsdf::TableData d = fbsdf_test::iso_reflection_table(3, 8).data();
    const int n = int(d.nodes.size());
    for (int i = 0; i < n; ++i)
        for (int o = 0; o < n; ++o) {
            auto &p = d.pairs[size_t(i) * n + o];
            if (i % 3 == 0)
                p = {};  // an empty row: no value at this mu_i node
            else if ((i + o) % 2 == 0 && p.ms)
                std::fill(d.coeffs.begin() + p.offset,
                          d.coeffs.begin() + p.offset + size_t(d.channels) * p.ms * p.md, 0.0f);
        }
    return d;
}

fbsdf::TableData all_empty_table() {
    fbsdf::TableData d;
    d.nodes = {-1.0f, -0.5f, 0.0f, 0.0f, 0.5f, 1.0f};
    d.pairs.resize(36);
    return d;
}

// ---------------------------------------------------------------------------
// The sign of the interpolated table. For a LobeTable F = R(i, o) P(phi) with
// P >= 0, so F at (mu_i, mu_o) has the sign of the Catmull-Rom blend of R.
double blended_radial(const LobeTable &t, double mu_i, double mu_o) {
    const int n = int(t.nodes.size());
    int oi, oo;
    double wi[4], wo[4];
    if (!fbsdf::catmull_rom_weights(t.nodes.data(), n, mu_i, oi, wi) ||
        !fbsdf::catmull_rom_weights(t.nodes.data(), n, mu_o, oo, wo))
        return 0.0;
    double r = 0;
    for (int a = 0; a < 4; ++a)
        for (int b = 0; b < 4; ++b)
            if (oi + a >= 0 && oi + a < n && oo + b >= 0 && oo + b < n)
                r += wi[a] * wo[b] * t.radial(oi + a, oo + b);
    return r;
}

// Smallest blended R over mu_o relative to its largest, at a given mu_i.
double min_relative_radial(const LobeTable &t, double mu_i) {
    double lo = 0, hi = 0;
    for (int k = 0; k <= 20000; ++k) {
        const double r = blended_radial(t, mu_i, -1.0 + 2.0 * k / 20000);
        lo = std::min(lo, r);
        hi = std::max(hi, r);
    }
    return hi > 0 ? lo / hi : 0.0;
}

// ---------------------------------------------------------------------------
// Query sweeps.

// Cosines at every edge the code distinguishes: poles, grazing, the doubled
// zero, every node and the floats either side of it, segment midpoints.
std::vector<double> edge_cosines(const fbsdf::Table &t, int max_nodes = 16) {
    std::vector<double> mu = {1.0, -1.0, 0.0, -0.0, 1e-4, -1e-4, 1e-7, -1e-7, 0.999999, -0.999999};
    const int n = t.node_count(), step = std::max(1, n / max_nodes);
    for (int k = 0; k < n; k += step) {
        const float x = t.nodes()[k];
        mu.push_back(x);
        mu.push_back(std::nextafter(x, 2.0f));
        mu.push_back(std::nextafter(x, -2.0f));
        if (k + 1 < n)
            mu.push_back(0.5 * (double(x) + t.nodes()[k + 1]));
    }
    for (double &m : mu)
        m = std::max(-1.0, std::min(1.0, m));
    return mu;
}
const std::vector<double> &edge_azimuths() {
    static const std::vector<double> phi = {0.0,        2 * kPi,     -kPi / 3,    -2 * kPi,
                                            kPi,        1e-9,        2 * kPi - 1e-9, 7 * kPi,
                                            -1e3,       0.5};
    return phi;
}

template <typename V>
V dir(double mu, double phi) {
    return fbsdf_test::direction<V>(mu, phi);
}

template <typename T>
bool finite_nonneg(T v) {
    return std::isfinite(double(v)) && v >= T(0);
}

struct SweepStats {
    long queries = 0, bad = 0, samples = 0, valid = 0;
    std::string first_bad;
    void fail(const std::string &what) {
        if (bad++ == 0)
            first_bad = what;
    }
};

template <typename T, typename V>
void check_query(const fbsdf::BSDF<T> &bsdf, const V &wi, const V &wo, SweepStats &st) {
    ++st.queries;
    const fbsdf::Spectrum<T> v = bsdf.eval(wi, wo);
    const T p = bsdf.pdf(wi, wo);
    const fbsdf::EvalPdf<T> ep = bsdf.eval_pdf(wi, wo);
    bool ok = finite_nonneg(p) && finite_nonneg(ep.pdf);
    for (int c = 0; c < 3; ++c)
        ok = ok && finite_nonneg(v[c]) && finite_nonneg(ep.value[c]);
    // eval_pdf is eval and pdf from one interpolation: the same numbers.
    const double tol = sizeof(T) == 4 ? 1e-5 : 1e-12;
    auto same = [tol](double a, double b) {
        return std::fabs(a - b) <= tol * std::max(std::fabs(a), std::fabs(b)) + 1e-30;
    };
    ok = ok && same(ep.pdf, p) && same(ep.value[0], v[0]) && same(ep.value[2], v[2]);
    if (!ok)
        st.fail("eval/pdf at wi (" + std::to_string(double(wi.x)) + ", " +
                std::to_string(double(wi.y)) + ", " + std::to_string(double(wi.z)) + "), wo (" +
                std::to_string(double(wo.x)) + ", " + std::to_string(double(wo.y)) + ", " +
                std::to_string(double(wo.z)) + "): pdf " + std::to_string(double(p)));
}

template <typename T, typename V>
void check_sample(const fbsdf::BSDF<T> &bsdf, const V &wi, T u1, T u2, SweepStats &st) {
    ++st.samples;
    const fbsdf::BSDFSample<T, V> s = bsdf.sample(wi, u1, u2);
    if (!s.valid)
        return;
    ++st.valid;
    std::string why;
    if (!(std::isfinite(double(s.pdf)) && s.pdf > T(0)))
        why += " pdf not finite and positive;";
    for (int c = 0; c < 3; ++c)
        if (!finite_nonneg(s.weight[c]))
            why += " weight not finite and non-negative;";
    const double len = double(s.wo.x) * s.wo.x + double(s.wo.y) * s.wo.y + double(s.wo.z) * s.wo.z;
    if (!(std::fabs(len - 1.0) < 1e-4))
        why += " |wo| = " + std::to_string(std::sqrt(len)) + ";";
    if (s.wo.z != 0 && s.reflection != (double(s.wo.z) * double(wi.z) > 0))
        why += " reflection flag disagrees with the sides of wi and wo;";
    if (!why.empty()) {
        char buf[256];
        std::snprintf(buf, sizeof buf, "sample at wi (%.9g, %.9g, %.9g), u %.9g %.9g: wo (%.9g, "
                      "%.9g, %.9g) pdf %g weight %g:", double(wi.x), double(wi.y), double(wi.z),
                      double(u1), double(u2), double(s.wo.x), double(s.wo.y), double(s.wo.z),
                      double(s.pdf), double(s.weight[0]));
        st.fail(buf + why);
    }
}

// Every pair of edge directions, the angle-level API at out-of-range
// azimuths, and samples at the edge values of u and at random ones.
template <typename T, typename V>
SweepStats sweep(const fbsdf::Table &table, int random_samples_per_wi = 32) {
    fbsdf::BSDF<T> bsdf(table);
    SweepStats st;
    const std::vector<double> mu = edge_cosines(table);
    const std::vector<double> &phi = edge_azimuths();
    std::vector<V> dirs;
    for (double m : mu)
        for (size_t k = 0; k < phi.size(); k += 3)
            dirs.push_back(dir<V>(m, phi[(k + dirs.size()) % phi.size()]));
    for (size_t a = 0; a < dirs.size(); ++a)
        for (size_t b = a % 3; b < dirs.size(); b += 3)
            check_query<T>(bsdf, dirs[a], dirs[b], st);
    for (double m : {1.0, 0.0, -1e-4, 0.5})
        for (double pi : phi)
            for (double po : phi) {
                const fbsdf::Spectrum<T> v = bsdf.eval_angles(T(m), T(pi), T(-m), T(po));
                const T p = bsdf.pdf_angles(T(m), T(pi), T(-m), T(po));
                ++st.queries;
                if (!(finite_nonneg(v[0]) && finite_nonneg(v[1]) && finite_nonneg(v[2]) &&
                      finite_nonneg(p)))
                    st.fail("angles " + std::to_string(m) + " " + std::to_string(pi) + " " +
                            std::to_string(po));
            }
    const T one_minus = T(1) - std::numeric_limits<T>::epsilon() / 2;
    const T edge_u[] = {T(0), T(1e-30), T(0.5), one_minus, T(1), T(-0.0)};
    std::mt19937_64 rng(12345);
    for (size_t a = 0; a < dirs.size(); a += 2) {
        for (T u1 : edge_u)
            for (T u2 : edge_u)
                check_sample<T>(bsdf, dirs[a], u1, u2, st);
        for (int k = 0; k < random_samples_per_wi; ++k)
            check_sample<T>(bsdf, dirs[a], fbsdf_test::uniform01<T>(rng),
                            fbsdf_test::uniform01<T>(rng), st);
    }
    return st;
}

void check_robust(const fbsdf::Table &table, const std::string &label) {
    const SweepStats sf = sweep<float, Vec3f>(table);
    const SweepStats sd = sweep<double, Vec3>(table);
    std::printf("hard case %-40s %d nodes, K %d, md %4d: %ld + %ld queries, %ld + %ld samples "
                "(%ld + %ld valid), %ld bad\n",
                label.c_str(), table.node_count(), table.max_order_s(), table.max_order_d(),
                sf.queries, sd.queries, sf.samples, sd.samples, sf.valid, sd.valid,
                sf.bad + sd.bad);
    INFO(label << ": float: " << sf.first_bad << " double: " << sd.first_bad);
    CHECK(sf.bad == 0);
    CHECK(sd.bad == 0);
}

// Chi-square of sample() against pdf() at the incident cosines where the
// interpolated table is non-negative (others are reported and skipped).
// Every call is one test of the Sidak family below.
constexpr int kChi2Tests = 10;
const double kChi2Alpha = fbsdf_test::sidak(0.01, kChi2Tests);

// `sub`: quadrature pieces per cell side for the expected counts; lobes of
// a few hundred orders need ~10 to be integrated to 1e-4.
void check_chi2(const LobeTable &lt, const fbsdf::Table &table, const std::string &label,
                double mu_i, double phi_i, long samples, uint64_t seed, int sub = 3) {
    const double neg = min_relative_radial(lt, mu_i);
    // A dip of 1e-5 of the peak moves less than one sample of 200000.
    if (neg < -1e-5) {
        std::printf("chi2 %-40s mu_i %.3g: table rings (min %.2e of max), not tested\n",
                    label.c_str(), mu_i, neg);
        return;
    }
    fbsdf::BSDF<double> bsdf(table, fbsdf::Density::fourier);
    const Vec3 wi = dir<Vec3>(mu_i, phi_i);
    const fbsdf_test::Chi2Result r = fbsdf_test::chi2_test(bsdf, wi, samples, seed, 10, 20, sub);
    std::printf("chi2 %-40s mu_i %.3g: %s\n", label.c_str(), mu_i, r.describe().c_str());
    INFO(label << " at mu_i = " << mu_i << ": " << r.describe());
    // Invalid samples are allowed (a float-stored series of 1000 orders dips
    // below zero by rounding far from its lobe, and sample() reports those
    // as failures), as long as they are rare; a sample where pdf() says no
    // sample can be is not.
    CHECK((r.problem.empty() || r.problem.rfind("only ", 0) == 0));
    CHECK(double(r.valid) >= 0.9 * double(r.samples));
    CHECK(r.p_value > kChi2Alpha);
}


// The tables of the test cases below, each built once per process and only
// when a test case asks for it.
struct Hard {
    LobeTable lobe;
    fbsdf::Table table;
    explicit Hard(LobeTable l) : lobe(std::move(l)), table(lobe.table()) {}
};
// alpha 0.02: ridge 0.02 wide, Fejer order 1100; alpha 0.05: 0.05 and 450.
const Hard &a02() {
    static const Hard h(specular_table(60, 0.02, 1100, true, false, 1.0f, 1e-4));
    return h;
}
const Hard &a05() {
    static const Hard h(specular_table(60, 0.05, 450, true, false, 1.0f, 1e-5, 3));
    return h;
}
const Hard &diel() {
    static const Hard h(specular_table(200, 0.05, 160, true, true, 1.5f, 1e-3));
    return h;
}
const Hard &eta1() {
    static const Hard h(specular_table(24, 0.15, 24, true, true, 1.0f, 0.0));
    return h;
}
const Hard &eta25() {
    static const Hard h(specular_table(24, 0.15, 24, true, true, 2.5f, 0.0, 3));
    return h;
}
const Hard &trans() {
    static const Hard h(specular_table(24, 0.2, 16, false, true, 1.33f, 0.0));
    return h;
}

}  // namespace

TEST_CASE("hard case: very specular conductor-like tables (orders above 1000)", "[hard][big]") {
    REQUIRE(a02().table.max_order_d() > 1000);
    check_robust(a02().table, "specular alpha 0.02 (120 nodes)");
    check_robust(a05().table, "specular alpha 0.05 RGB (120 nodes)");
}

TEST_CASE("hard case: dielectric-like table with 400 nodes", "[hard][big]") {
    REQUIRE(diel().table.node_count() == 400);
    check_robust(diel().table, "dielectric-like alpha 0.05 (400 nodes)");
}

TEST_CASE("hard case: chi-square on the specular tables where they are non-negative",
          "[hard][chi2]") {
    check_chi2(a02().lobe, a02().table, "specular alpha 0.02", 0.9, 0.3, 200000, 101, 10);
    check_chi2(a02().lobe, a02().table, "specular alpha 0.02", 0.3, 1.0, 200000, 102, 10);
    check_chi2(a05().lobe, a05().table, "specular alpha 0.05 RGB", 0.7, 2.0, 200000, 103, 10);
    check_chi2(a05().lobe, a05().table, "specular alpha 0.05 RGB", 0.1, 4.0, 200000, 104, 10);
    check_chi2(diel().lobe, diel().table, "dielectric-like alpha 0.05", 0.8, 0.0, 200000, 201, 10);
    check_chi2(diel().lobe, diel().table, "dielectric-like alpha 0.05", -0.5, 3.0, 200000, 202, 10);
}

TEST_CASE("hard case: chi-square at eta 1, eta 2.5 and on an all-transmission table",
          "[hard][chi2]") {
    check_chi2(eta1().lobe, eta1().table, "eta 1", 0.6, 1.0, 200000, 301);
    check_chi2(eta25().lobe, eta25().table, "eta 2.5 RGB", -0.4, 5.0, 200000, 302);
    check_chi2(trans().lobe, trans().table, "transmission only", 0.5, 0.2, 200000, 303);
    check_chi2(trans().lobe, trans().table, "transmission only", -0.9, 2.2, 200000, 304);
}

TEST_CASE("hard case: eta 1 and eta 2.5, and a table that only transmits", "[hard]") {
    const fbsdf::Table &tt = trans().table;
    check_robust(eta1().table, "eta 1");
    check_robust(eta25().table, "eta 2.5 RGB");
    check_robust(tt, "transmission only, eta 1.33");

    // Nearly all the energy of the transmission-only table leaves on the far
    // side; the spline blurs the step at mu = 0 (the doubled node's
    // neighbours enter the end derivatives), so a sliver reflects near
    // grazing. The sampled fraction must match what pdf() integrates to
    // there (5 sigma of the binomial count).
    fbsdf::BSDF<double> b(tt);
    const Vec3 wi = dir<Vec3>(0.5, 1.0);
    const std::vector<double> cells = fbsdf_test::integrate_pdf_cells(b, wi, 10, 20, 3);
    double total = 0, upper = 0;
    for (size_t c = 0; c < cells.size(); ++c) {
        total += cells[c];
        upper += c >= cells.size() / 2 ? cells[c] : 0.0;  // wo.z > 0: wi's side
    }
    const double p_reflect = upper / total;
    std::mt19937_64 rng(7);
    long valid = 0, reflected = 0;
    for (int k = 0; k < 20000; ++k) {
        const auto s = b.sample(wi, fbsdf_test::uniform01<double>(rng),
                                fbsdf_test::uniform01<double>(rng));
        valid += s.valid;
        reflected += s.valid && s.reflection;
    }
    const double expect = p_reflect * double(valid);
    INFO("pdf puts " << p_reflect << " of its mass on wi's side; " << reflected << " of " << valid
                     << " samples reflected");
    CHECK(p_reflect < 0.05);
    CHECK(valid > 19000);
    CHECK(std::fabs(double(reflected) - expect) <= 5 * std::sqrt(expect + 1) + 1);
}

TEST_CASE("hard case: tables that ring, zero pairs, an empty table", "[hard]") {
    const fbsdf::Table r1 = ringing_table(1).table(), r3 = ringing_table(3).table();
    check_robust(r1, "ringing (Dirichlet kernel, coarse nodes)");
    check_robust(r3, "ringing RGB, anisotropic");
    const fbsdf::Table z = fbsdf::Table::from_data(zero_pairs_table());
    check_robust(z, "zero pairs and empty rows");
    const fbsdf::Table e = fbsdf::Table::from_data(all_empty_table());
    check_robust(e, "every pair empty");

    // An empty table: nothing but zeros and invalid samples.
    fbsdf::BSDF<float> be(e);
    const Vec3f wi = dir<Vec3f>(0.5, 0.0), wo = dir<Vec3f>(0.5, 3.0);
    CHECK(be.eval(wi, wo).is_black());
    CHECK(be.pdf(wi, wo) == 0.0f);
    CHECK_FALSE(be.sample(wi, 0.3f, 0.7f).valid);

    // On a ringing table the sampler still returns only directions where the
    // table is positive, with a pdf equal to pdf() there.
    fbsdf::BSDF<double> br(r1);
    std::mt19937_64 rng(11);
    long valid = 0, mismatched = 0;
    for (int k = 0; k < 20000; ++k) {
        const Vec3 wi2 = dir<Vec3>(-1.0 + 2.0 * fbsdf_test::uniform01<double>(rng), 0.7);
        const auto s = br.sample(wi2, fbsdf_test::uniform01<double>(rng),
                                 fbsdf_test::uniform01<double>(rng));
        if (!s.valid)
            continue;
        ++valid;
        const double p = br.pdf(wi2, s.wo);
        mismatched += !(std::fabs(p - s.pdf) <= 1e-4 * s.pdf);
    }
    CHECK(valid > 1000);
    CHECK(mismatched <= valid / 1000);
}

#ifdef FBSDF_HARD_HAVE_PROJECT
TEST_CASE("hard case: projected GGX conductor at alpha 0.02 and 0.05", "[hard][project][big]") {
    for (double alpha : {0.02, 0.05}) {
        fbsdf::analytic::Conductor gold;
        gold.alpha_u = gold.alpha_v = alpha;
        fbsdf::ProjectOptions opt;
        opt.nodes = alpha < 0.03 ? 200 : 120;
        opt.channels = 1;
        // Orders beyond 1000 (the automatic cap, 32 / alpha, stops alpha 0.05
        // at 640): 128 / alpha, the automatic cap before.
        opt.max_order_d = std::min(fbsdf::kMaxOrderD, int(std::ceil(128.0 / alpha)));
        const fbsdf::Table t = fbsdf::Table::from_data(fbsdf::project(gold, opt));
        CHECK(t.max_order_d() > 1000);
        check_robust(t, "projected GGX conductor alpha " + std::to_string(alpha));
    }
    fbsdf::analytic::Dielectric glass;
    glass.alpha = 0.05;
    glass.eta = 1.5;
    fbsdf::ProjectOptions opt;
    opt.nodes = 80;
    opt.channels = 1;
    check_robust(fbsdf::Table::from_data(fbsdf::project(glass, opt)),
                 "projected GGX dielectric alpha 0.05");
}
#endif

TEST_CASE("hard case: unnormalized, NaN, Inf and zero-length directions", "[hard]") {
    const fbsdf::Table t = fbsdf_test::aniso_reflection_table(3, 12).table();
    // The Fourier density, continuous: a scaled direction that rounds
    // across a grid bin's edge would change the default's pdf (the default,
    // bg, gets a density and samples for the scaled directions below).
    fbsdf::BSDF<double> b(t, fbsdf::Density::fourier);
    fbsdf::BSDF<float> bf(t, fbsdf::Density::fourier), bg(t);
    fbsdf::TableData with_eta = t.copy_data();
    with_eta.eta = 1.5f;
    const fbsdf::Table t_eta = fbsdf::Table::from_data(with_eta);
    fbsdf::BSDF<float> bf_eta(t_eta);
    const Vec3 wi = dir<Vec3>(0.6, 0.4), wo = dir<Vec3>(0.5, 2.0);
    const fbsdf::Spectrum<double> ref = b.eval(wi, wo);
    const double ref_pdf = b.pdf(wi, wo);
    REQUIRE(ref_pdf > 0);
    // Scaled directions give the same answer (up to the rounding of the scale).
    for (double s : {1e-150, 1e-20, 0.5, 3.0, 1e20, 1e150}) {
        const Vec3 a{wi.x * s, wi.y * s, wi.z * s}, c{wo.x / s, wo.y / s, wo.z / s};
        CHECK(b.pdf(a, c) == Approx(ref_pdf).epsilon(1e-9));
        CHECK(b.eval(a, c)[1] == Approx(ref[1]).epsilon(1e-9));
    }
    // Float directions whose squared length underflows or overflows float
    // (1e-30, 1e25) still normalize, not only those whose squared length is a
    // normal float.
    for (float s : {1e-30f, 1e-22f, 1e-15f, 1e-3f, 7.0f, 1e18f, 1e25f}) {
        const Vec3f a{float(wi.x) * s, float(wi.y) * s, float(wi.z) * s};
        const Vec3f c{float(wo.x), float(wo.y), float(wo.z)};
        INFO("scale " << s);
        CHECK(bf.pdf(a, c) == Approx(ref_pdf).epsilon(1e-3));
        CHECK(bf.eval(c, a)[1] == Approx(b.eval(wo, wi)[1]).epsilon(1e-3));
        const auto smp = bf.sample(a, 0.25f, 0.75f);
        CHECK(smp.valid);
        CHECK(bg.pdf(a, c) > 0.0f);
        CHECK(std::isfinite(bg.pdf(a, c)));
        const auto smg = bg.sample(a, 0.25f, 0.75f);
        CHECK(smg.valid);
        CHECK(smg.pdf == bg.pdf(a, smg.wo));
        // Tiny components must not change the side (the product of the two
        // z underflows in float): wi outside, wo inside gives 1 / eta^2.
        CHECK(bf_eta.radiance_scale(a, Vec3f{c.x, c.y, -c.z * 1e-30f}) ==
              Approx(1.0 / (1.5 * 1.5)).epsilon(1e-6));
    }
    // Invalid directions: zeros and invalid samples, never NaN.
    const std::vector<Vec3> bad = {{0, 0, 0},           {kNaN, 0, 1},       {0, kNaN, 0.5},
                                   {0.1, 0.2, kNaN},    {kInf, 0, 1},       {0, 0, -kInf},
                                   {kInf, kInf, kInf},  {-0.0, -0.0, -0.0}, {1e-320, 0, 1e-320},
                                   {1e300, 1e300, 1e300}};
    for (const Vec3 &v : bad) {
        INFO("direction (" << v.x << ", " << v.y << ", " << v.z << ")");
        for (const Vec3 &w : {wo, v}) {
            const fbsdf::Spectrum<double> e = b.eval(v, w), e2 = b.eval(w, v);
            for (int c = 0; c < 3; ++c) {
                CHECK(finite_nonneg(e[c]));
                CHECK(finite_nonneg(e2[c]));
            }
            CHECK(finite_nonneg(b.pdf(v, w)));
            CHECK(finite_nonneg(b.pdf(w, v)));
        }
        const auto s = b.sample(v, 0.5, 0.5);
        if (s.valid) {
            // Only a direction that normalizes (1e300 components, denormals)
            // may sample; then everything must be finite.
            CHECK(std::isfinite(v.x * 0 + v.y * 0 + v.z * 0));
            CHECK(std::isfinite(s.pdf));
            CHECK(finite_nonneg(s.weight[0]));
        }
    }
    // Invalid random numbers: clamped or rejected, never NaN.
    for (double u : {kNaN, -1.0, -kInf, 1.0, 2.0, kInf}) {
        const auto s1 = b.sample(wi, u, 0.5), s2 = b.sample(wi, 0.5, u);
        for (const auto &s : {s1, s2})
            if (s.valid) {
                CHECK(std::isfinite(s.pdf));
                CHECK(finite_nonneg(s.weight[1]));
            }
    }
}

TEST_CASE("solvers: Newton-bisection on non-monotone and flat spline integrals", "[hard][solver]") {
    // Cubic Hermite segments (f0, f1, d0, d1) whose value dips below zero
    // (non-monotone integral), flat ones, and a zero segment. For every
    // target y between the integral's values at 0 and 1 the solver must
    // return t in [0, 1] with the integral within the tolerance of y (a root
    // exists there by continuity, and the bracket keeps it).
    struct Seg {
        double f0, f1, d0, d1;
    };
    const Seg segs[] = {{1.0, 1.0, 0.0, 0.0},     {0.0, 0.0, 0.0, 0.0},  {0.0, 1.0, 0.0, 0.0},
                        {1.0, 0.0, -3.0, 3.0},    {1.0, 1.0, -8.0, -8.0}, {0.2, 2.0, -6.0, 9.0},
                        {1e-12, 1e-12, 0.0, 0.0}, {5.0, 0.0, 20.0, -20.0}, {0.0, 0.0, 4.0, 4.0}};
    for (const Seg &s : segs) {
        double v1, total;
        fbsdf::hermite_eval_integral(s.f0, s.f1, s.d0, s.d1, 1.0, v1, total);
        for (int k = 0; k <= 64; ++k) {
            const double y = total * k / 64.0;
            // The sampler only asks for 0 <= y <= total (its segment search
            // guarantees it); outside that only termination is checked.
            const bool in_contract = total >= 0;
            for (int iters : {1, 2, 8, 64}) {
                double dens;
                const double t = fbsdf::invert_hermite_integral(s.f0, s.f1, s.d0, s.d1, y, dens,
                                                                 iters);
                INFO("segment " << s.f0 << " " << s.f1 << " " << s.d0 << " " << s.d1 << ", y "
                                << y << ", " << iters << " iterations");
                REQUIRE(t >= 0.0);
                REQUIRE(t <= 1.0);
                REQUIRE(std::isfinite(dens));
                if (iters == 64 && in_contract) {
                    double v, integral;
                    fbsdf::hermite_eval_integral(s.f0, s.f1, s.d0, s.d1, t, v, integral);
                    // Where the integral dips below y the root may sit in a
                    // dip: any root will do, but it must be one.
                    CHECK(std::fabs(integral - y) <= 1e-9 * std::max(1.0, std::fabs(total)));
                }
            }
        }
    }
    // Garbage in (NaN, Inf): still terminates with t in [0, 1].
    for (double bad : {kNaN, kInf, -kInf}) {
        double dens;
        const double t = fbsdf::invert_hermite_integral(1.0, bad, 0.0, 0.0, 0.5, dens);
        CHECK((t >= 0.0 && t <= 1.0));
        const double t2 = fbsdf::invert_hermite_integral(1.0, 1.0, 0.0, 0.0, bad, dens);
        CHECK((t2 >= 0.0 && t2 <= 1.0));
    }
}

TEST_CASE("solvers: azimuthal inversion of series that ring or are flat", "[hard][solver]") {
    // h(phi) = sum_q (re_q cos q phi - im_q sin q phi): a constant, a Dirichlet
    // kernel (negative lobes, non-monotone H), a series that is nearly zero on
    // half the circle, and one of 1000 orders with complex coefficients.
    const int n = 1024;
    std::vector<double> recip(n, 0.0);
    for (int q = 1; q < n; ++q)
        recip[size_t(q)] = 1.0 / q;
    std::vector<std::vector<double>> res, ims;
    auto add = [&](std::vector<double> re, std::vector<double> im) {
        re.resize(n, 0.0);
        im.resize(n, 0.0);
        res.push_back(re);
        ims.push_back(im);
    };
    add({1.0}, {});
    std::vector<double> dirichlet(60, 1.0);
    dirichlet[0] = 0.2;
    add(dirichlet, {});
    add({0.5, 0.5 * 2 * 0.999}, {});  // (1 + 0.999 cos): near zero at pi
    std::vector<double> re1000(1000), im1000(1000);
    for (int q = 0; q < 1000; ++q) {
        re1000[size_t(q)] = q == 0 ? 1.0 : 1.5 * std::cos(0.01 * q * q) / (1 + 0.01 * q);
        im1000[size_t(q)] = q == 0 ? 0.0 : 1.5 * std::sin(0.02 * q) / (1 + 0.01 * q);
    }
    add(re1000, im1000);
    for (size_t k = 0; k < res.size(); ++k) {
        const double total = 2 * kPi * res[k][0];
        for (int j = 0; j <= 100; ++j) {
            const double u = std::min(j / 100.0, 1.0 - 1e-16);
            double h, H;
            const double phi = fbsdf::sample_complex_series(res[k].data(), ims[k].data(),
                                                            recip.data(), n, u, h);
            INFO("series " << k << ", u " << u);
            REQUIRE(phi >= 0.0);
            REQUIRE(phi <= 2 * kPi);
            REQUIRE(std::isfinite(h));
            fbsdf::complex_series_eval(res[k].data(), ims[k].data(), recip.data(), n, phi, h, H);
            CHECK(std::fabs(H - u * total) <= 1e-9 * total);
        }
    }
    // Bounded iterations: with a cap of 1, 2 or 3 steps the result is still
    // inside [0, 2 pi].
    for (int cap : {1, 2, 3}) {
        double h;
        const double phi = fbsdf::sample_complex_series(res[1].data(), ims[1].data(),
                                                        recip.data(), n, 0.37, h, cap);
        CHECK((phi >= 0.0 && phi <= 2 * kPi));
    }
}

}  // namespace test_hard_cases
