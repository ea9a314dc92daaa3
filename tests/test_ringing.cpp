// Sampling on tables that ring (docs/sampling.md): sample() and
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
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "support/chi2.hpp"
#include "support/test_tables.hpp"

namespace test_ringing {

using namespace fbsdf_test;

namespace {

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
        fbsdf::BSDF<double> bsdf(table, fbsdf::Density::fourier);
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
        for (size_t k = 0; k < fbsdf::detail::table_state(table).ringing().azimuth_ok.size(); ++k)
            proved += fbsdf::detail::table_state(table).ringing().azimuth_ok[k];
        CHECK(proved < fbsdf::detail::table_state(table).ringing().azimuth_ok.size());
        CHECK_FALSE(fbsdf::detail::table_state(table).ringing().all_marginal_ok);
    }
}

TEMPLATE_TEST_CASE("chi-square on ringing tables", "[ringing][chi2]", double, float) {
    const double alpha = sidak(0.01, kChi2Cases);
    uint64_t seed = 7000 + sizeof(TestType) * 100;
    for (const Case &c : cases()) {
        fbsdf::Table table = c.table.table();
        fbsdf::BSDF<TestType> bsdf(table, fbsdf::Density::fourier);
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
        fbsdf::BSDF<double> bsdf(table, fbsdf::Density::fourier);
        // The zenith floor jumps at the nodes (wo.z = -mu_o): pieces end there.
        std::vector<double> breaks;
        for (int k = 0; k < table.node_count(); ++k) {
            breaks.push_back(table.nodes()[k]);
            breaks.push_back(-table.nodes()[k]);
        }
        for (int side : c.sides)
            for (double phi : c.phis)
                for (double mu : {1.0, 0.7, 0.5, 0.1, 0.02}) {
                    Vec3 wi = direction<Vec3>(side * mu, phi);
                    INFO(c.name << " mu_i = " << side * mu << " phi_i = " << phi);
                    CHECK(pdf_integral_split(bsdf, wi, breaks) == Approx(1.0).margin(1e-3));
                }
    }
}

TEMPLATE_TEST_CASE("ringing tables: sample's pdf is pdf(), weight * pdf is eval, pdf > 0 "
                   "wherever eval > 0",
                   "[ringing]", double, float) {
    const double tol = sizeof(TestType) == 4 ? 1e-4 : 1e-5;
    for (const Case &c : cases()) {
        fbsdf::Table table = c.table.table();
        fbsdf::BSDF<TestType> bsdf(table, fbsdf::Density::fourier);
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
            // sample() evaluates at the direction it returns: bit for bit what
            // eval_pdf and pdf give there (detail/query/), so MIS weights agree.
            REQUIRE(ep.pdf == s.pdf);
            REQUIRE(bsdf.pdf(wi, s.wo) == s.pdf);
            for (int ch = 0; ch < 3; ++ch)
                REQUIRE(s.weight[ch] == ep.value[ch] / ep.pdf);
            REQUIRE(double(s.pdf) > 0);
            zero_value += ep.value.is_black();
            for (int ch = 0; ch < 3; ++ch)
                REQUIRE(double(s.weight[ch]) * double(s.pdf) ==
                        Approx(double(ep.value[ch])).epsilon(tol).margin(tol * 1e-2));
        }
        INFO(c.name << ": " << valid << " of " << total << " valid, " << zero_value
                    << " samples where F+ = 0, " << unreachable << " unreachable directions");
        CHECK(valid == total);
        CHECK(unreachable == 0);
        // The floors send some samples where F+ = 0. On these tables, made
        // to ring at every node, the zenith floor (a constant per cell and
        // over phi_i) sends 6-7 % (isotropic) and 18.5 % (anisotropic: its
        // marginal is 1 + 0.9 cos 2 phi_i) in float, where the exact positive
        // part sent 4-8 %; on the shared files 0.1-4.6 %, as before
        // (docs/sampling.md).
        CHECK(zero_value < valid / 4);
    }
}

// ---------------------------------------------------------------------------
// The per-cell certificates (detail/ringing/prover.hpp): a certified cell must really be
// non-negative, and the Bernstein control series must prove what the older
// envelope rule (kept below as the reference) cannot.

namespace {

// Luminance coefficients of the blend at (mu_i, mu_o), weights and sums in T.
template <typename T>
struct Blend {
    int K = 0, md = 0;
    std::vector<T> a;  // (2K + 1) x md
    T scale = 0;       // sum |w A|: the rounding scale of the blend in T
};

template <typename T>
Blend<T> blend_at(const fbsdf::Table &t, double mu_i, double mu_o) {
    Blend<T> r;
    int oi, oo;
    T wi[4], wo[4];
    const int n = t.node_count();
    if (!fbsdf::catmull_rom_weights(t.nodes(), n, T(mu_i), oi, wi) ||
        !fbsdf::catmull_rom_weights(t.nodes(), n, T(mu_o), oo, wo))
        return r;
    r.K = t.max_order_s();
    r.md = t.max_order_d();
    r.a.assign(size_t(2 * r.K + 1) * r.md, T(0));
    for (int a = 0; a < 4; ++a)
        for (int b = 0; b < 4; ++b) {
            const int i = oi + a, o = oo + b;
            if (i < 0 || i >= n || o < 0 || o >= n)
                continue;
            const auto &p = t.pair(i, o);
            const int K = int(p.ms / 2), md = int(p.md);
            for (int s = -K; s <= K; ++s)
                for (int d = 0; d < md; ++d) {
                    const T v = wi[a] * wo[b] * T(t.coeffs(p)[(s + K) * md + d]);
                    r.a[size_t(s + r.K) * r.md + d] += v;
                    r.scale += std::abs(v);
                }
        }
    return r;
}

// sum_s sum_d a cos(s phi_s + d phi_d), phi_s = phi_d + 2 phi_i, in T.
template <typename T>
T blend_series(const Blend<T> &b, double phi_i, double phi_d) {
    T v = 0;
    for (int s = -b.K; s <= b.K; ++s) {
        const double x0 = s * (phi_d + 2 * phi_i);
        const double c1 = std::cos(phi_d), s1 = std::sin(phi_d);
        double c = std::cos(x0), sn = std::sin(x0);
        for (int d = 0; d < b.md; ++d) {
            v += b.a[size_t(s + b.K) * b.md + d] * T(c);
            const double cn = c * c1 - sn * s1;
            sn = sn * c1 + c * s1;
            c = cn;
        }
    }
    return v;
}

// The marginal g / 2 pi = sum_j M_j cos(2 j phi_i) blended at (mu_i, mu_o), in T.
template <typename T>
T blend_marginal(const fbsdf::Table &t, double mu_i, double mu_o, double phi_i, T &scale) {
    int oi, oo;
    T wi[4], wo[4];
    const int n = t.node_count();
    scale = 0;
    if (!fbsdf::catmull_rom_weights(t.nodes(), n, T(mu_i), oi, wi) ||
        !fbsdf::catmull_rom_weights(t.nodes(), n, T(mu_o), oo, wo))
        return 0;
    T v = 0;
    for (int a = 0; a < 4; ++a)
        for (int b = 0; b < 4; ++b) {
            const int i = oi + a, o = oo + b;
            if (i < 0 || i >= n || o < 0 || o >= n)
                continue;
            const float *m = fbsdf::detail::table_state(t).marginal(i, o);
            for (int j = 0; j < fbsdf::detail::table_state(t).marginal_orders(); ++j) {
                const T x = wi[a] * wo[b] * T(m[j]) * T(std::cos(2 * j * phi_i));
                v += x;
                scale += std::abs(x);
            }
        }
    return v;
}

// The envelope rule alone (the only certificate before the control series):
// per bin, sum_{w>0} w min + sum_{w<0} w max in Bernstein form; marginal with
// M_0 -+ sum |M_j|.
bool envelope_rule(const fbsdf::Table &t, int ki, int ko, bool marginal) {
    const int n = t.node_count();
    // Every pair's envelope (the table keeps only those a query reads).
    const fbsdf::RingingData rd = fbsdf::detail::ringing_envelopes(fbsdf::detail::table_state(t), t.max_order_s());
    double bi[4][4], bo[4][4], lo[4][4], hi[4][4];
    fbsdf::detail::weight_bernstein(t.nodes(), n, ki, bi);
    fbsdf::detail::weight_bernstein(t.nodes(), n, ko, bo);
    for (int bin = 0; bin < (marginal ? 1 : rd.bins); ++bin) {
        fbsdf::detail::neighbour_bounds(ki, ko, n, lo, hi, [&](int i, int o, double &l, double &h) {
            if (marginal)
                fbsdf::detail::marginal_bounds(fbsdf::detail::table_state(t).marginal(i, o), fbsdf::detail::table_state(t).marginal_orders(), l, h);
            else
                rd.envelope_bounds(fbsdf::detail::table_state(t).slot(i, o), bin, l, h);
        });
        if (fbsdf::detail::cell_lower_bound(bi, bo, lo, hi) < 0)
            return false;
    }
    return true;
}

// A sharp positive lobe in phi_d (a Fejer kernel of order `order` over a 5 %
// floor, narrower than an envelope bin) on a linear radial factor, which the
// Catmull-Rom blend reproduces exactly: the blend is >= 5 % of its peak in
// every cell, but the per-bin envelopes (a bin's minimum next to its maximum)
// cannot show it. `aniso`: times 1 + 0.9 cos 2 phi_i (marginal M_1 = 0.9 M_0).
LobeTable positive_lobe_table(bool aniso, int order) {
    LobeTable t;
    t.nodes = make_nodes(10, false);
    std::vector<float> x = t.nodes;
    t.radial = [x](int i, int o) { return 1.0 + 0.3 * x[i] - 0.2 * x[o]; };
    t.terms = fejer_terms(order, 1.0 / order);
    t.terms[0].amp += 0.05;
    if (aniso) {
        std::vector<Term> in{{0, 0, 1.0}, {1, -1, 0.9}};
        t.terms = multiply(in, t.terms);
    }
    return t;
}

// Rings near a narrow radial ridge (Catmull-Rom overshoot) and is a positive
// lobe elsewhere: certified and uncertified cells side by side.
LobeTable mixed_table(bool aniso, bool both, int channels) {
    LobeTable t = ringing_table(aniso, both, channels);
    t.terms = fejer_terms(40, 1.0 / 40);
    t.terms[0].amp += 0.02;
    if (aniso) {
        std::vector<Term> in{{0, 0, 1.0}, {1, -1, 0.6}};
        t.terms = multiply(in, t.terms);
    }
    return t;
}

std::vector<std::pair<std::string, LobeTable>> certificate_tables() {
    return {{"mixed isotropic", mixed_table(false, false, 1)},
            {"mixed anisotropic", mixed_table(true, false, 3)},
            {"mixed transmissive", mixed_table(false, true, 1)},
            {"positive lobe isotropic", positive_lobe_table(false, 120)},
            {"positive lobe anisotropic", positive_lobe_table(true, 60)},
            {"isotropic ringing", ringing_table(false, false, 1)},
            {"core anisotropic", aniso_reflection_table()},
            {"core transmissive", transmissive_table()}};
}

}  // namespace

TEMPLATE_TEST_CASE("certified cells are non-negative: dense (mu_i, mu_o, phi_i, phi_d) sampling",
                   "[ringing][certificates]", double, float) {
    // Rounding of the blend in TestType is all a certified cell may show.
    const double tol = sizeof(TestType) == 4 ? 1e-5 : 1e-12;
    long certified_total = 0, refuted_total = 0, negative_marginal = 0;
    for (const auto &named : certificate_tables()) {
        const fbsdf::Table t = named.second.table();
        const fbsdf::RingingData &rd = fbsdf::detail::table_state(t).ringing();
        const int n = t.node_count(), ns = n - 1;
        const float *x = t.nodes();
        const int order = t.max_order_s() + t.max_order_d();
        const int nphi = 8 * order + 16;
        const std::vector<double> phis_i =
            t.anisotropic() ? std::vector<double>{0, 0.4, 1.3, 2.2, 2.9} : std::vector<double>{0};
        long certified = 0, negative_uncertified = 0, marginal_certified = 0;
        double worst = 0, worst_marginal = 0, worst_floored = 0;
        for (int ki = 0; ki < ns; ++ki)
            for (int ko = 0; ko < ns; ++ko) {
                if (!(x[ki + 1] > x[ki]) || !(x[ko + 1] > x[ko]))
                    continue;
                const bool az = rd.azimuth_ok[size_t(ki) * ns + ko] != 0;
                const bool mg = rd.marginal_ok[size_t(ki) * ns + ko] != 0;
                certified += az;
                marginal_certified += mg;
                bool negative = false;
                for (int a = 0; a <= 5; ++a)
                    for (int b = 0; b <= 5; ++b) {
                        // Ends included; t = 1 is the next segment's t = 0 in
                        // catmull_rom_weights, so stop just short of it.
                        const double ta = a < 5 ? a / 5.0 : 1.0 - 1e-4,
                                     tb = b < 5 ? b / 5.0 : 1.0 - 1e-4;
                        const double mu_i = x[ki] + ta * (double(x[ki + 1]) - x[ki]);
                        const double mu_o = x[ko] + tb * (double(x[ko + 1]) - x[ko]);
                        const Blend<TestType> bl = blend_at<TestType>(t, mu_i, mu_o);
                        for (double phi_i : phis_i) {
                            TestType mscale;
                            const TestType g =
                                blend_marginal<TestType>(t, mu_i, mu_o, phi_i, mscale);
                            if (mg && g < -tol * mscale)
                                worst_marginal = std::min(worst_marginal, double(g));
                            // Elsewhere the zenith floor covers the dips.
                            if (!mg && g < -tol * mscale)
                                ++negative_marginal;
                            if (!mg && g + TestType(rd.zenith_floor(ki, ko)) < -tol * mscale)
                                worst_floored = std::min(worst_floored,
                                                         double(g) + rd.zenith_floor(ki, ko));
                            for (int k = 0; k < nphi && (az || !negative); ++k) {
                                const TestType v = blend_series(bl, phi_i, 2 * kPi * k / nphi);
                                if (v < -tol * bl.scale) {
                                    negative = true;
                                    if (az)
                                        worst = std::min(worst, double(v) / double(bl.scale));
                                }
                            }
                        }
                    }
                negative_uncertified += negative && !az;
            }
        INFO(named.first << ": " << certified << " cells certified (azimuth), "
                         << marginal_certified << " (marginal), " << negative_uncertified
                         << " uncertified cells found negative; worst certified value "
                         << worst << " (relative), worst certified marginal " << worst_marginal
                         << ", worst marginal plus its zenith floor " << worst_floored);
        CHECK(worst == 0);
        CHECK(worst_marginal == 0);
        CHECK(worst_floored == 0);
        certified_total += certified;
        refuted_total += negative_uncertified;
    }
    // Not vacuous: there are certified cells to check, and the tables do ring
    // where the certificate says no.
    CHECK(certified_total > 100);
    CHECK(refuted_total > 10);
    CHECK(negative_marginal > 10);  // points where the floor is needed
}

TEST_CASE("the control-series certificates prove more cells than the envelope rule",
          "[ringing][certificates]") {
    for (bool aniso : {false, true}) {
        const fbsdf::Table t = positive_lobe_table(aniso, aniso ? 60 : 120).table();
        const fbsdf::RingingData &rd = fbsdf::detail::table_state(t).ringing();
        const int ns = t.node_count() - 1;
        long az_new = 0, az_old = 0, mg_new = 0, mg_old = 0, cells = 0, lost = 0;
        for (int ki = 0; ki < ns; ++ki)
            for (int ko = 0; ko < ns; ++ko) {
                ++cells;
                const bool an = rd.azimuth_ok[size_t(ki) * ns + ko] != 0,
                           ao = envelope_rule(t, ki, ko, false);
                const bool mn = rd.marginal_ok[size_t(ki) * ns + ko] != 0,
                           mo = envelope_rule(t, ki, ko, true);
                az_new += an;
                az_old += ao;
                mg_new += mn;
                mg_old += mo;
                lost += (ao && !an) + (mo && !mn);
            }
        INFO((aniso ? "anisotropic" : "isotropic")
             << " positive lobe, " << cells << " cells: azimuth " << az_old << " -> " << az_new
             << ", marginal " << mg_old << " -> " << mg_new);
        CHECK(lost == 0);
        // The blend is >= 5 % of the lobe everywhere: every cell is provable.
        CHECK(az_new == cells);
        CHECK(az_old < cells / 2);
        CHECK(mg_new == cells);
        if (aniso)
            CHECK(mg_old < mg_new);
        CHECK(rd.all_marginal_ok);
    }
}

TEST_CASE("envelope codes bound their values and decode alike in every path", "[ringing][robust]") {
    // quantize_envelope: code c stands for c |c| scale; decoded minima must
    // not exceed the minima, decoded maxima not fall below the maxima, and
    // each within one code step of the value (the step at code c is
    // (2 |c| + 1) scale).
    std::mt19937 rng(1234);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const double mags[] = {1.0, 3e-5, 1e-30, 1e15, 0.0};
    for (double mag : mags)
        for (int bins : {1, 2, 8, 16}) {
            std::vector<float> lo(bins), hi(bins);
            for (int b = 0; b < bins; ++b) {
                // Values of very different sizes in one pair: the companding
                // must keep the small ones.
                const double x = mag * u(rng) * std::pow(10.0, -6.0 * std::fabs(u(rng)));
                const double y = x + mag * std::fabs(u(rng)) * 1e-3;
                lo[b] = float(x);
                hi[b] = float(std::max(x, y));
            }
            std::vector<int8_t> block(fbsdf::RingingData::kHeader + 2 * bins);
            fbsdf::detail::quantize_envelope(lo.data(), hi.data(), bins, 0, block.data());
            float scale;
            std::memcpy(&scale, block.data(), sizeof scale);
            for (int b = 0; b < bins; ++b) {
                const int cl = block[fbsdf::RingingData::kHeader + b];
                const int ch = block[fbsdf::RingingData::kHeader + bins + b];
                const double dl = fbsdf::RingingData::decode(cl) * scale;
                const double dh = fbsdf::RingingData::decode(ch) * scale;
                INFO("mag " << mag << " bin " << b << " lo " << lo[b] << " -> " << dl << ", hi "
                            << hi[b] << " -> " << dh);
                CHECK(dl <= double(lo[b]));
                CHECK(dh >= double(hi[b]));
                CHECK(double(lo[b]) - dl <= (2.0 * std::abs(cl) + 2.0) * scale);
                CHECK(dh - double(hi[b]) <= (2.0 * std::abs(ch) + 2.0) * scale);
            }
        }
    // simd::load8_squares (the floor's decoder) against the scalar decode,
    // for every code.
    std::vector<int8_t> codes(256);
    for (int c = 0; c < 256; ++c)
        codes[size_t(c)] = int8_t(c - 128);
    for (int k = 0; k < 256; k += 8) {
        const auto f = fbsdf::simd::load8_squares<float>(codes.data() + k);
        const auto d = fbsdf::simd::load8_squares<double>(codes.data() + k);
        for (int j = 0; j < 8; ++j) {
            CHECK(fbsdf::simd::lane(f, j) == float(fbsdf::RingingData::decode(codes[size_t(k + j)])));
            CHECK(fbsdf::simd::lane(d, j) == fbsdf::RingingData::decode(codes[size_t(k + j)]));
        }
    }
}

TEST_CASE("both envelope passes of the load give the same ringing data", "[ringing][memory]") {
    // build_ringing_data either proves the cells from a window of four pair
    // rows and then makes the envelopes a query reads again, or makes every
    // pair's once, proves from those and drops the unread: the stored data
    // must be the same, byte for byte.
    using fbsdf::detail::EnvelopePass;
    int with_envelopes = 0, with_dropped = 0;
    for (const auto &named : certificate_tables()) {
        const fbsdf::Table t = named.second.table();
        const int k = t.max_order_s();
        const fbsdf::RingingData w = fbsdf::detail::build_ringing_data(fbsdf::detail::table_state(t), k, EnvelopePass::window);
        const fbsdf::RingingData s = fbsdf::detail::build_ringing_data(fbsdf::detail::table_state(t), k, EnvelopePass::stored);
        INFO(named.first);
        CHECK(w.bins == s.bins);
        CHECK(w.symmetric == s.symmetric);
        CHECK(w.env == s.env);
        CHECK(w.env_at == s.env_at);
        CHECK(w.env_base == s.env_base);
        CHECK(w.azimuth_ok == s.azimuth_ok);
        CHECK(w.marginal_ok == s.marginal_ok);
        CHECK(w.marginal_row_ok == s.marginal_row_ok);
        CHECK(w.all_marginal_ok == s.all_marginal_ok);
        CHECK(w.unproved_at == s.unproved_at);
        CHECK(w.unproved_ko == s.unproved_ko);
        CHECK(w.unproved_floor == s.unproved_floor);
        CHECK(w.unproved_cum == s.unproved_cum);
        // The table keeps what one of the two gives.
        CHECK(fbsdf::detail::table_state(t).ringing().env == w.env);
        const fbsdf::RingingData all = fbsdf::detail::ringing_envelopes(fbsdf::detail::table_state(t), k);
        with_envelopes += !w.env.empty();
        with_dropped += w.env.size() < all.env.size();
    }
    // The cases include tables that keep envelopes and tables that drop some.
    CHECK(with_envelopes > 0);
    CHECK(with_dropped > 0);
}

}  // namespace test_ringing
