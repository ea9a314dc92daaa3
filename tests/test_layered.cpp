// Layered materials (docs/layered.md): the adding-doubling calculus on the
// per-order scattering matrices (identity, associativity, doubling), a
// one-layer stack against fbsdf make's projection, the white furnace,
// reciprocity and energy of made tables, and the command's errors.

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#if !defined(_WIN32)
#include <sys/wait.h>
#endif

#include <fourierbsdf/build/layered.hpp>
#include <fourierbsdf/fourierbsdf.hpp>

#include "support/chi2.hpp"
#include "support/grid_chi2.hpp"
#include "support/sample_checks.hpp"
#include "support/temp_dir.hpp"

namespace test_layered {

using namespace fbsdf_test;

namespace {

struct Vec {
    double x, y, z;
};

const double kPi = 3.14159265358979323846;

// The quadrature of n nodes with float nodes, as make_layered uses it.
fbsdf::Quadrature quadrature(int n) {
    fbsdf::Quadrature q = fbsdf::hemisphere_quadrature(n);
    for (double &x : q.nodes)
        x = double(float(x));
    return q;
}

// A one-channel model projected on the stack's nodes, orders <= 64.
template <class Model>
fbsdf::TableData on_stack_nodes(const Model &m, const fbsdf::Quadrature &q, double tolerance) {
    fbsdf::ProjectOptions o;
    o.node_list = fbsdf::stack_nodes(q);
    o.channels = 1;
    o.tolerance = tolerance;
    o.max_order_d = 64;
    o.taper = false;  // as the layering's own projection (layer_projection.hpp)
    return fbsdf::project(m, o);
}

fbsdf::TableData dielectric_table(const fbsdf::Quadrature &q, double eta, double alpha) {
    fbsdf::analytic::Dielectric d;
    d.eta = eta;
    d.alpha = alpha;
    return on_stack_nodes(d, q, 1e-5);
}

fbsdf::TableData phase_table(const fbsdf::Quadrature &q, double g) {
    fbsdf::HenyeyGreensteinPhase p;
    p.g = g;
    return on_stack_nodes(p, q, 1e-6);
}

// Largest |a - b| over the four blocks, relative to the largest |b|.
double matrices_distance(const fbsdf::ScatteringMatrices &a, const fbsdf::ScatteringMatrices &b) {
    REQUIRE(a.opaque == b.opaque);
    double d = 0.0, m = 0.0;
    const std::vector<double> *pa[4] = {&a.Rt, &a.Tt, &a.Rb, &a.Tb};
    const std::vector<double> *pb[4] = {&b.Rt, &b.Tt, &b.Rb, &b.Tb};
    for (int k = 0; k < 4; ++k) {
        REQUIRE(pa[k]->size() == pb[k]->size());
        for (size_t j = 0; j < pa[k]->size(); ++j) {
            d = std::max(d, std::fabs((*pa[k])[j] - (*pb[k])[j]));
            m = std::max(m, std::fabs((*pb[k])[j]));
        }
    }
    return m > 0.0 ? d / m : d;
}

fbsdf::Stack stack_of(const std::vector<std::string> &specs) {
    fbsdf::Stack s;
    for (const std::string &t : specs)
        s.layers.push_back(fbsdf::parse_layer_spec(t, s.layers.size()));
    return s;
}

// sum over a grid of wo (upper or lower hemisphere, solid angle weights) of
// |a - b| and |b| for channel c at incidence wi.
void lobe_l1(const fbsdf::BSDF<double> &a, const fbsdf::BSDF<double> &b, const Vec &wi,
             bool upper, double scale_a, double &diff, double &norm) {
    const int nt = 90, np = 180;
    const double dt = 0.5 * kPi / nt, dp = 2.0 * kPi / np;
    for (int t = 0; t < nt; ++t) {
        const double th = (t + 0.5) * dt, dw = std::sin(th) * dt * dp;
        for (int p = 0; p < np; ++p) {
            const double ph = (p + 0.5) * dp;
            const double z = upper ? std::cos(th) : -std::cos(th);
            const Vec wo{std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), z};
            const double va = scale_a * a.eval(wi, wo)[0], vb = b.eval(wi, wo)[0];
            diff += std::fabs(va - vb) * dw;
            norm += std::fabs(vb) * dw;
        }
    }
}

// The albedo of a made table at incidence mu_i (mu_i < 0: from below) by
// eval: a midpoint rule over mu_o (nm points) and the azimuth (np points on
// [0, pi], the tables are isotropic: exact for series of fewer than np
// orders), reflected plus (`both`) transmitted light.
double eval_albedo(const fbsdf::BSDF<double> &b, double mu_i, bool both, int nm = 400,
                   int np = 180) {
    const Vec wi{std::sqrt(1 - mu_i * mu_i), 0, mu_i};
    double sum = 0;
    for (int side = 0; side < (both ? 2 : 1); ++side)
        for (int t = 0; t < nm; ++t) {
            const double mu = (t + 0.5) / nm, st = std::sqrt(1 - mu * mu);
            const double z = (side == 0) == (mu_i > 0) ? mu : -mu;
            for (int p = 0; p < np; ++p) {
                const double ph = (p + 0.5) / np * kPi;
                sum += b.eval(wi, Vec{st * std::cos(ph), st * std::sin(ph), z})[0];
            }
        }
    return sum / nm * (kPi / np) * 2.0;
}

// Largest |a - b| of two arrays relative to the largest |b|, at least
// `floor` (0 for two empty ones; an empty `a` reads as zeros).
double relative_distance(const std::vector<double> &a, const std::vector<double> &b,
                         double floor = 0.0) {
    REQUIRE((a.empty() || a.size() == b.size()));
    double d = 0.0, m = floor;
    for (size_t j = 0; j < b.size(); ++j) {
        d = std::max(d, std::fabs((a.empty() ? 0.0 : a[j]) - b[j]));
        m = std::max(m, std::fabs(b[j]));
    }
    return m > 0.0 ? d / m : d;
}

#ifdef FBSDF_TOOL_PATH
int run_tool(const std::string &args, std::string &err) {
    const std::string e = case_temp_path("stderr.txt");
    const std::string cmd = std::string("\"") + FBSDF_TOOL_PATH + "\" " + args + " > \"" +
                            case_temp_path("stdout.txt") + "\" 2> \"" + e + "\"";
    const int status = std::system(cmd.c_str());
    std::ifstream in(e);
    std::stringstream ss;
    ss << in.rdbuf();
    err = ss.str();
#if defined(_WIN32)
    return status;
#else
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
#endif
}

bool file_exists(const std::string &path) { return bool(std::ifstream(path)); }
#endif

}  // namespace

TEST_CASE("adding a clear layer on either side is the identity", "[layered]") {
    const fbsdf::Quadrature q = quadrature(24);
    const fbsdf::TableData t = dielectric_table(q, 1.5, 0.3);
    for (int m : {0, 1, 5}) {
        fbsdf::ScatteringMatrices x;
        fbsdf::interface_matrices(t, q, m, 0, false, x);
        const fbsdf::ScatteringMatrices clear = fbsdf::clear_layer(x.n);
        CHECK(matrices_distance(fbsdf::add_layers(clear, x), x) < 1e-14);
        CHECK(matrices_distance(fbsdf::add_layers(x, clear), x) < 1e-14);
    }
}

TEST_CASE("adding is associative: (A + B) + C equals A + (B + C) to round-off", "[layered]") {
    const fbsdf::Quadrature q = quadrature(24);
    const fbsdf::TableData d1 = dielectric_table(q, 1.5, 0.3), d2 = dielectric_table(q, 1.2, 0.5),
                           ph = phase_table(q, 0.6);
    for (int m : {0, 2}) {
        fbsdf::ScatteringMatrices A, B, C;
        fbsdf::interface_matrices(d1, q, m, 0, false, A);
        fbsdf::AddScratch s;
        fbsdf::medium_matrices(&ph, q, m, 0.8, 0.7, 1.0 / 64, B, s);
        fbsdf::interface_matrices(d2, q, m, 0, false, C);
        const fbsdf::ScatteringMatrices left = fbsdf::add_layers(fbsdf::add_layers(A, B), C);
        const fbsdf::ScatteringMatrices right = fbsdf::add_layers(A, fbsdf::add_layers(B, C));
        CHECK(matrices_distance(left, right) < 1e-12);
        // And with an opaque bottom (only the top reflection is kept).
        fbsdf::ScatteringMatrices L;
        fbsdf::lambert_matrices(0.7, q, m, L);
        const fbsdf::ScatteringMatrices lo = fbsdf::add_layers(fbsdf::add_layers(A, B), L);
        const fbsdf::ScatteringMatrices ro = fbsdf::add_layers(A, fbsdf::add_layers(B, L));
        CHECK(lo.opaque);
        CHECK(matrices_distance(lo, ro) < 1e-12);
    }
}

TEST_CASE("doubling k times equals adding 2^k thin layers", "[layered]") {
    const fbsdf::Quadrature q = quadrature(20);
    const fbsdf::TableData ph = phase_table(q, 0.5);
    for (int m : {0, 1, 3}) {
        fbsdf::ScatteringMatrices thin, doubled, sum;
        fbsdf::medium_thin_matrices(&ph, q, m, 0.9, 1.0 / 32, thin);
        doubled = thin;
        fbsdf::AddScratch s;
        fbsdf::double_layer(doubled, 4, s);
        sum = thin;
        for (int k = 1; k < 16; ++k)
            sum = fbsdf::add_layers(sum, thin);
        CHECK(matrices_distance(doubled, sum) < 1e-12);
        // medium_matrices doubles from tau / 2^k <= the largest thin depth.
        fbsdf::ScatteringMatrices med;
        CHECK(fbsdf::medium_matrices(&ph, q, m, 0.9, 0.5, 1.0 / 32, med, s) == 4);
        CHECK(matrices_distance(med, doubled) < 1e-14);
    }
}

// The extra directions (layer.hpp, ExtraBlock; docs/layered.md section 7):
// the extended adding against plain adding on a quadrature that has them as
// nodes of a tiny weight eps. There, light along an extra direction counts
// eps times its value between events (its S entries are sqrt(eps) times the
// extended rows, eps times `both`), except the unscattered light, which
// the identity carries whatever the weight: so the two agree to O(eps),
// deltas included, for stacks where a medium passes light along them.
TEST_CASE("adding along extra directions equals adding with them as nodes of weight 0",
          "[layered]") {
    fbsdf::Quadrature q = quadrature(16);
    q.extra = {double(0.01f), double(0.03f)};
    const double eps = 1e-10;
    fbsdf::Quadrature big;
    big.nodes = fbsdf::hemisphere_directions(q);
    big.weights = q.weights;
    big.weights.insert(big.weights.begin(), q.extra.size(), eps);
    const size_t n = q.nodes.size(), e = q.extra.size(), N = n + e;
    // The tables on stack_nodes(q) == stack_nodes(big).
    const fbsdf::TableData d1 = dielectric_table(q, 1.5, 0.3), d2 = dielectric_table(q, 1.3, 0.5),
                           ph = phase_table(q, 0.5);
    REQUIRE(fbsdf::stack_nodes(q) == fbsdf::stack_nodes(big));
    fbsdf::AddScratch s;
    // 'd' dielectric 1, 'e' dielectric 2, 'm' medium, 'l' Lambert; top first.
    for (const std::string stack : {"mdl", "dme", "md", "mmd"})
        for (int m : {0, 3}) {
            auto layer = [&](char c, const fbsdf::Quadrature &qq) {
                fbsdf::ScatteringMatrices x;
                if (c == 'd')
                    fbsdf::interface_matrices(d1, qq, m, 0, false, x);
                else if (c == 'e')
                    fbsdf::interface_matrices(d2, qq, m, 0, false, x);
                else if (c == 'm')
                    fbsdf::medium_matrices(&ph, qq, m, 0.8, 0.3, 1.0 / 16, x, s);
                else
                    fbsdf::lambert_matrices(0.7, qq, m, x);
                return x;
            };
            fbsdf::ScatteringMatrices ext = layer(stack.back(), q);
            fbsdf::ScatteringMatrices plain = layer(stack.back(), big);
            for (size_t l = stack.size() - 1; l-- > 0;) {
                ext = fbsdf::add_layers(layer(stack[l], q), ext);
                plain = fbsdf::add_layers(layer(stack[l], big), plain);
            }
            const std::vector<double> *pb[4] = {&plain.Rt, &plain.Tt, &plain.Rb, &plain.Tb};
            const std::vector<double> *pq[4] = {&ext.Rt, &ext.Tt, &ext.Rb, &ext.Tb};
            const fbsdf::ExtraBlock *px[4] = {&ext.Rt_e, &ext.Tt_e, &ext.Rb_e, &ext.Tb_e};
            for (int bl = 0; bl < (ext.opaque ? 1 : 4); ++bl) {
                const std::vector<double> &P = *pb[bl];
                const fbsdf::ExtraBlock &x = *px[bl];
                std::vector<double> qq(n * n), from(e * n), to(n * e), both(e * e), delta(e, 0.0);
                for (size_t a = 0; a < n; ++a)
                    for (size_t b = 0; b < n; ++b)
                        qq[a * n + b] = P[(e + a) * N + e + b];
                for (size_t k = 0; k < e; ++k) {
                    for (size_t b = 0; b < n; ++b) {
                        from[k * n + b] = P[k * N + e + b] / std::sqrt(eps);
                        to[b * e + k] = P[(e + b) * N + k] / std::sqrt(eps);
                    }
                    if (!x.delta.empty())
                        delta[k] = x.delta[k];
                    for (size_t l = 0; l < e; ++l)
                        both[k * e + l] = (P[k * N + l] - (k == l ? delta[k] : 0.0)) / eps;
                }
                // Parts that vanish (light from below at a grazing angle
                // that a dielectric sends nowhere) are O(eps) in the plain
                // system: against a floor of the block's size.
                double floor = 0.0;
                for (double v : qq)
                    floor = std::max(floor, 1e-6 * std::fabs(v));
                INFO("stack " << stack << ", order " << m << ", block " << bl);
                CHECK(relative_distance(*pq[bl], qq) < 1e-8);
                CHECK(relative_distance(x.from, from, floor) < 1e-5);
                CHECK(relative_distance(x.to, to, floor) < 1e-5);
                CHECK(relative_distance(x.both, both, floor) < 1e-4);
                if (bl == 1 || bl == 3) {
                    std::vector<double> d = x.delta;
                    d.resize(e, 0.0);
                    std::vector<double> diag(e);
                    for (size_t k = 0; k < e; ++k)
                        diag[k] = P[k * N + k] - eps * both[k * e + k];
                    CHECK(relative_distance(d, diag, 1e-6) < 1e-8);
                }
            }
        }
}

// What make_layered gives each layer along the extra directions (the sides
// layer_extra_sides picks) leaves the output's parts as with all of them.
TEST_CASE("the layers' extra sides make_layered picks give the output's parts", "[layered]") {
    fbsdf::Quadrature q = quadrature(16);
    q.extra = {double(0.01f), double(0.03f)};
    const fbsdf::TableData d1 = dielectric_table(q, 1.5, 0.3), d2 = dielectric_table(q, 1.3, 0.5),
                           ph = phase_table(q, 0.5);
    fbsdf::AddScratch s;
    const std::vector<std::vector<std::string>> stacks = {
        {"dielectric eta=1.5 alpha=0.3", "lambert albedo=0.7"},
        {"dielectric eta=1.5 alpha=0.3", "medium tau=0.3 albedo=0.8", "lambert albedo=0.7"},
        {"medium tau=0.3 albedo=0.8", "dielectric eta=1.5 alpha=0.3", "lambert albedo=0.7"},
        {"dielectric eta=1.5 alpha=0.3", "medium tau=0.3 albedo=0.8",
         "dielectric eta=1.3 alpha=0.5"},
        {"medium tau=0.3 albedo=0.8", "dielectric eta=1.3 alpha=0.5"},
    };
    for (const auto &specs : stacks) {
        const fbsdf::Stack st = stack_of(specs);
        const bool opaque = specs.back().find("lambert") == 0;
        for (int m : {0, 2}) {
            auto layer = [&](size_t l, unsigned sides) {
                fbsdf::ScatteringMatrices x;
                const std::string &k = specs[l];
                if (k.find("dielectric") == 0)
                    fbsdf::interface_matrices(l == 0 ? d1 : d2, q, m, 0, false, x, sides);
                else if (k.find("medium") == 0)
                    fbsdf::medium_matrices(&ph, q, m, 0.8, 0.3, 1.0 / 16, x, s, sides != 0);
                else
                    fbsdf::lambert_matrices(0.7, q, m, x, sides != 0);
                return x;
            };
            const size_t last = specs.size() - 1;
            auto sides = [&](size_t l) { return fbsdf::layer_extra_sides(st, l, opaque); };
            fbsdf::ScatteringMatrices all = layer(last, fbsdf::kExtraSides),
                                      picked = layer(last, sides(last));
            for (size_t l = last; l-- > 0;) {
                all = fbsdf::add_layers(layer(l, fbsdf::kExtraSides), all);
                picked = fbsdf::add_layers(layer(l, sides(l)), picked);
            }
            INFO(specs[0] << " / " << specs[1] << ", order " << m);
            const fbsdf::ExtraBlock *pa[4] = {&all.Rt_e, &all.Tt_e, &all.Rb_e, &all.Tb_e};
            const fbsdf::ExtraBlock *pp[4] = {&picked.Rt_e, &picked.Tt_e, &picked.Rb_e,
                                             &picked.Tb_e};
            for (int bl = 0; bl < (opaque ? 1 : 4); ++bl) {
                CHECK(relative_distance(pp[bl]->from, pa[bl]->from) < 1e-12);
                CHECK(relative_distance(pp[bl]->to, pa[bl]->to) < 1e-12);
                CHECK(relative_distance(pp[bl]->both, pa[bl]->both) < 1e-12);
            }
        }
    }
}

// The projection onto the quadrature (layer_projection.hpp): its pair
// evaluators give the analytic models' values, and its tables the matrices
// of project's on the same nodes (both cut at 1e-5, orders <= 64).
TEST_CASE("the quadrature projection matches the models and project", "[layered]") {
    fbsdf::analytic::Dielectric d;
    d.distribution = fbsdf::analytic::Distribution::Beckmann;
    d.alpha = 0.2;
    d.eta = 1.4;
    fbsdf::analytic::Conductor c;
    c.alpha_u = c.alpha_v = 0.15;
    REQUIRE(fbsdf::analytic::find_metal("Au", c.eta, c.k));
    const fbsdf::detail::DielectricPair de(d);
    const fbsdf::detail::ConductorPair ce(c);
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    double worst_d = 0.0, worst_c = 0.0;
    for (int k = 0; k < 2000; ++k) {
        double mi = u(rng), mo = u(rng), phi = kPi * u(rng);
        if (std::fabs(mi) < 1e-3 || std::fabs(mo) < 1e-3)
            continue;
        const double si = std::sqrt(1 - mi * mi), so = std::sqrt(1 - mo * mo);
        const Vec wi{si, 0.0, mi}, wo{-so * std::cos(phi), -so * std::sin(phi), -mo};
        double v[3];
        fbsdf::detail::DielectricPair dp = de;
        dp.begin(mi, mo);
        dp.eval(std::cos(phi), std::sin(phi), v);
        const double ref_d = d.eval(wi, wo)[0];
        worst_d = std::max(worst_d, std::fabs(v[0] - ref_d) / std::max(1e-3, std::fabs(ref_d)));
        fbsdf::detail::ConductorPair cp = ce;
        cp.begin(mi, mo);
        cp.eval(std::cos(phi), std::sin(phi), v);
        const fbsdf::analytic::RGB ref_c = c.eval(wi, wo);
        for (int ch = 0; ch < 3; ++ch)
            worst_c = std::max(worst_c, std::fabs(v[ch] - ref_c[size_t(ch)]) /
                                            std::max(1e-3, std::fabs(ref_c[size_t(ch)])));
    }
    CHECK(worst_d < 1e-10);
    CHECK(worst_c < 1e-6);  // the Fresnel table's interpolation

    const fbsdf::Quadrature q = quadrature(24);
    fbsdf::QuadratureProjection o;
    o.tolerance = 1e-5;
    o.max_orders = 64;
    o.reciprocal = true;
    const fbsdf::TableData ours = fbsdf::project_on_quadrature(d, q, o, 2);
    const fbsdf::TableData theirs = on_stack_nodes(d, q, 1e-5);
    o.channels = 3;
    o.blocks = 1;
    const fbsdf::TableData ours_c = fbsdf::project_on_quadrature(c, q, o, 2);
    fbsdf::ProjectOptions po;
    po.node_list = fbsdf::stack_nodes(q);
    po.tolerance = 1e-5;
    po.max_order_d = 64;
    po.taper = false;
    const fbsdf::TableData theirs_c = fbsdf::project(c, po);
    for (int m : {0, 1, 4, 20}) {
        fbsdf::ScatteringMatrices a, b;
        fbsdf::interface_matrices(ours, q, m, 0, false, a);
        fbsdf::interface_matrices(theirs, q, m, 0, false, b);
        INFO("dielectric, order " << m);
        CHECK(matrices_distance(a, b) < 2e-4);
        for (int rgb = 0; rgb < 3; ++rgb) {
            fbsdf::interface_matrices(ours_c, q, m, rgb, true, a);
            fbsdf::interface_matrices(theirs_c, q, m, rgb, true, b);
            INFO("conductor, order " << m << ", channel " << rgb);
            CHECK(matrices_distance(a, b) < 2e-4);
        }
    }
}

TEST_CASE("a one-layer stack equals fbsdf make of the same interface", "[layered]") {
    fbsdf::LayeredOptions lo;
    lo.nodes = 80;
    lo.threads = 2;
    fbsdf::ProjectOptions po;
    SECTION("rough gold, reflection") {
        fbsdf::analytic::Conductor m;
        fbsdf::analytic::find_metal("Au", m.eta, m.k);
        m.alpha_u = m.alpha_v = 0.3;
        const fbsdf::Table made = fbsdf::Table::from_data(fbsdf::project(m, po));
        const fbsdf::Table layered = fbsdf::Table::from_data(
            fbsdf::make_layered(stack_of({"conductor material=Au alpha=0.3"}), lo));
        const fbsdf::BSDF<double> a(layered), b(made);
        for (double mu : {0.3, 0.6, 0.9}) {
            double diff = 0, norm = 0;
            lobe_l1(a, b, Vec{std::sqrt(1 - mu * mu), 0, mu}, true, 1.0, diff, norm);
            INFO("mu_i " << mu << ": lobe L1 " << diff / norm);
            CHECK(diff / norm < 0.01);
        }
    }
    SECTION("rough glass, reflection and transmission from both sides") {
        fbsdf::analytic::Dielectric m;
        m.eta = 1.5;
        m.alpha = 0.3;
        po.channels = 1;
        // A tolerance far below the lobes' differences, so that the
        // comparison measures the calculus, not the truncation.
        po.tolerance = lo.tolerance = 1e-5;
        lo.nodes = 120;  // the internal reflection at mu_i = -0.9 is 1.7 % off at 80
        lo.channels = 1;
        const fbsdf::Table layered = fbsdf::Table::from_data(
            fbsdf::make_layered(stack_of({"dielectric eta=1.5 alpha=0.3"}), lo));
        // The projection on the layered table's own nodes: the two then differ
        // by the calculus alone, not by the node sets (the projector's
        // automatic nodes for a dielectric are fewer).
        po.node_list.assign(layered.nodes(), layered.nodes() + layered.node_count());
        const fbsdf::Table made = fbsdf::Table::from_data(fbsdf::project(m, po));
        CHECK(layered.eta() == Approx(1.5));
        const fbsdf::BSDF<double> a(layered), b(made);
        for (double mu : {0.4, 0.8, -0.5, -0.9})
            for (bool upper : {true, false}) {
                double diff = 0, norm = 0;
                lobe_l1(a, b, Vec{std::sqrt(1 - mu * mu), 0, mu}, upper, 1.0, diff, norm);
                INFO("mu_i " << mu << (upper ? " upper" : " lower") << ": lobe L1 " << diff / norm);
                CHECK(diff / norm < 0.01);
            }
    }
}

// Energy bookkeeping of a non-absorbing rough dielectric over a white Lambert
// base, in the discrete system (docs/layered.md section 5): with s = sqrt(q)
// the energy weights, the loss of the stack is exactly
//   s - R s = l + U R2 l'
// with l, l' the interface's losses from above and below (microfacet
// single scattering), U = T1 (I - R2 R1')^-1 and R2 the base; so the stack's
// albedo is 1 minus what the interface loses, and at most 1.
TEST_CASE("white furnace: a clear coat over a white base loses only what the interface loses",
          "[layered]") {
    const fbsdf::Quadrature q = quadrature(40);
    const double eta = 1.5;
    const fbsdf::TableData t = dielectric_table(q, eta, 0.2);
    fbsdf::ScatteringMatrices I, L, S;
    fbsdf::interface_matrices(t, q, 0, 0, false, I);
    // make_layered's quadrature guard: no row returns more than arrives.
    fbsdf::scale_rows(I, fbsdf::row_guard(t, q, 0, false, 0), fbsdf::row_guard(t, q, 0, false, 1));
    fbsdf::lambert_matrices(1.0, q, 0, L);
    S = fbsdf::add_layers(I, L);
    const size_t n = q.nodes.size();
    std::vector<double> s(n), l(n), lb(n), R2lb(n);
    for (size_t a = 0; a < n; ++a)
        s[a] = std::sqrt(q.weights[a]);
    for (size_t a = 0; a < n; ++a) {
        double rt = 0, tt = 0, rb = 0, tb = 0;
        for (size_t b = 0; b < n; ++b) {
            rt += I.Rt[a * n + b] * s[b];
            tt += I.Tt[a * n + b] * s[b];
            rb += I.Rb[a * n + b] * s[b];
            tb += I.Tb[a * n + b] * s[b];
        }
        l[a] = s[a] - rt - tt;
        lb[a] = s[a] - rb - tb;
        CHECK(l[a] >= -1e-12);
        CHECK(lb[a] >= -1e-12);
    }
    // U = T1 (I - R2 R1')^-1 by the library's own solver.
    std::vector<double> A(n * n), U = I.Tt;
    fbsdf::detail::mat_mul(L.Rt.data(), I.Rb.data(), A.data(), n, false);
    for (size_t k = 0; k < n * n; ++k)
        A[k] = (k % (n + 1) == 0 ? 1.0 : 0.0) - A[k];
    std::vector<size_t> piv;
    fbsdf::detail::solve_right(A.data(), U.data(), n, n, piv);
    for (size_t a = 0; a < n; ++a) {
        R2lb[a] = 0;
        for (size_t b = 0; b < n; ++b)
            R2lb[a] += L.Rt[a * n + b] * lb[b];
    }
    double worst = 0, lowest = 1;
    for (size_t a = 0; a < n; ++a) {
        double rs = 0, internal = 0;
        for (size_t b = 0; b < n; ++b) {
            rs += S.Rt[a * n + b] * s[b];
            internal += U[a * n + b] * R2lb[b];
        }
        const double loss = s[a] - rs, predicted = l[a] + internal;
        worst = std::max(worst, std::fabs(loss - predicted) / s[a]);
        lowest = std::min(lowest, rs / s[a]);
        CHECK(rs / s[a] <= 1.0 + 1e-12);
    }
    INFO("largest |loss - predicted| " << worst << ", lowest albedo " << lowest);
    CHECK(worst < 1e-12);
    // The made table: its albedo (the report's, from the matrices) at most 1.
    fbsdf::LayeredOptions lo;
    lo.nodes = 40;
    fbsdf::LayeredReport rep;
    fbsdf::make_layered(stack_of({"dielectric eta=1.5 alpha=0.2", "lambert albedo=1"}), lo, &rep);
    CHECK(rep.max_albedo_nodes <= 1.0 + 1e-12);
    CHECK(rep.max_albedo > 0.8);
}

TEST_CASE("layered reflection is reciprocal: f(wi, wo) = f(wo, wi)", "[layered]") {
    fbsdf::LayeredOptions lo;
    lo.nodes = 48;
    lo.tolerance = 1e-4;
    const fbsdf::Table t = fbsdf::Table::from_data(fbsdf::make_layered(
        stack_of({"dielectric eta=1.5 alpha=0.3", "medium tau=0.4 albedo=0.9,0.7,0.5 g=0.4",
                  "conductor material=Cu alpha=0.4"}),
        lo));
    const fbsdf::BSDF<double> b(t);
    // At node cosines (the spline gives the nodes' own values), the grazing
    // ones included (docs/layered.md section 7), and random azimuths.
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(0.0, 2.0 * kPi);
    std::vector<double> mus;
    for (int k = 0; k < t.node_count(); ++k)
        if (t.nodes()[k] > 0.0f)
            mus.push_back(double(t.nodes()[k]));
    REQUIRE(mus.front() < 2e-4f);
    double worst = 0, peak = 0;
    for (int trial = 0; trial < 400; ++trial) {
        const double mi = mus[size_t(rng()) % mus.size()], mo = mus[size_t(rng()) % mus.size()];
        const double pi_ = u(rng), po_ = u(rng);
        const double si = std::sqrt(1 - mi * mi), so = std::sqrt(1 - mo * mo);
        const Vec wi{si * std::cos(pi_), si * std::sin(pi_), mi};
        const Vec wo{so * std::cos(po_), so * std::sin(po_), mo};
        for (int c = 0; c < 3; ++c) {
            const double f1 = b.eval(wi, wo)[c] / mo, f2 = b.eval(wo, wi)[c] / mi;
            worst = std::max(worst, std::fabs(f1 - f2));
            peak = std::max(peak, std::max(f1, f2));
        }
    }
    INFO("largest |f(wi, wo) - f(wo, wi)| " << worst << " of the peak " << peak);
    CHECK(worst < 2e-3 * peak);
}

TEST_CASE("no layered table has an albedo above 1.005", "[layered]") {
    fbsdf::LayeredOptions lo;
    lo.nodes = 60;
    lo.threads = 2;
    const std::vector<std::vector<std::string>> stacks = {
        {"dielectric eta=1.5 alpha=0.1", "lambert albedo=1"},
        {"dielectric eta=1.5 alpha=0.2 distribution=beckmann", "conductor material=Au alpha=0.2"},
        {"dielectric eta=1.33 alpha=0.3", "medium tau=2 albedo=1 g=0.7", "lambert albedo=1"},
        {"dielectric eta=1.5 alpha=0.3", "medium tau=1 albedo=1", "dielectric eta=1.2 alpha=0.5"},
    };
    for (const auto &specs : stacks)
        for (bool compensated : {false, true}) {
            lo.energy_compensation = compensated;
            fbsdf::LayeredReport rep;
            const fbsdf::Table t =
                fbsdf::Table::from_data(fbsdf::make_layered(stack_of(specs), lo, &rep));
            INFO(specs[0] << " / " << specs[1] << (compensated ? ", compensated" : "")
                          << ": matrices' albedo " << rep.max_albedo);
            CHECK(rep.max_albedo <= 1.005);
            // Between nodes and at grazing incidence, by eval (readers clamp
            // a negative series to zero, which a ringing one turns into
            // light): 360 azimuths, exact for the 270 orders of alpha 0.1.
            const fbsdf::BSDF<double> b(t);
            for (double mu : {0.005, 0.03, -0.02}) {
                if (mu < 0 && t.eta() == 1.0f)
                    continue;
                const double e = eval_albedo(b, mu, t.eta() != 1.0f, 100, 360);
                INFO("mu_i " << mu << ": albedo by eval " << e);
                CHECK(e <= 1.005);
            }
            if (t.eta() == 1.0f) {
                // Opaque: the table's own albedo, 2 pi times the spline integral of a row.
                double best = 0;
                for (int i = 0; i < t.node_count(); ++i)
                    best = std::max(best, 2 * kPi * fbsdf::detail::table_state(t).cdf(
                                                        i, t.node_count() - 1)[0]);
                INFO("table albedo " << best);
                CHECK(best <= 1.005);
            }
        }
}

// Grazing rows of a stack the quadrature does not resolve (docs/layered.md
// section 5): a near mirror whose nodes' rows the quadrature guard holds to
// 1 (no loss left to compensate) while its grazing rows lose light. The
// compensation's lobe, normalized on the nodes, once put those losses over
// a nil moment into the grazing columns (an albedo of 5e10).
TEST_CASE("an under-resolved mirror keeps its grazing rows within the light that arrives",
          "[layered]") {
    fbsdf::LayeredOptions lo;
    lo.nodes = 16;
    lo.max_orders = 64;
    lo.threads = 2;
    lo.channels = 1;
    lo.energy_compensation = true;
    fbsdf::LayeredReport rep;
    CHECK_NOTHROW(fbsdf::make_layered(stack_of({"conductor material=Au alpha=0.02"}), lo, &rep));
    INFO("albedo " << rep.max_albedo);
    CHECK(rep.max_albedo <= 1.005);
}

// The energy compensation (docs/layered.md section 5) on non-absorbing
// stacks: a rough clear coat over a white base, the bare coat (reflected plus
// transmitted light, from either side) and a rough near-perfect conductor
// return all the light; without it they lose what the single-scattering
// interface loses. The table's own albedo by a midpoint rule over wo
// (200 x 360, far finer than these broad lobes), at incidences from grazing
// (0.02, below the quadrature's smallest node 0.033) to the pole.
TEST_CASE("energy compensation: non-absorbing stacks return all the light", "[layered]") {
    fbsdf::LayeredOptions lo;
    lo.threads = 2;
    lo.channels = 1;
    struct Case {
        std::vector<std::string> specs;
        bool transmits;
        int nodes, azimuths;
    };
    const std::vector<Case> cases = {
        {{"dielectric eta=1.5 alpha=0.5", "lambert albedo=1"}, false, 48, 180},
        {{"dielectric eta=1.33 alpha=0.3 distribution=beckmann", "lambert albedo=1"}, false, 48,
         180},
        {{"dielectric eta=1.5 alpha=0.6"}, true, 48, 180},
        {{"conductor eta=0.2,0.2,0.2 k=30,30,30 alpha=0.8"}, false, 48, 180},
        // The automatic nodes of alpha 0.1 (270 orders: 360 azimuths).
        {{"dielectric eta=1.5 alpha=0.1", "lambert albedo=1"}, false, 120, 360},
    };
    for (const Case &c : cases)
        for (bool on : {false, true}) {
            lo.energy_compensation = on;
            lo.nodes = c.nodes;
            fbsdf::LayeredReport rep;
            const fbsdf::Table t =
                fbsdf::Table::from_data(fbsdf::make_layered(stack_of(c.specs), lo, &rep));
            const fbsdf::BSDF<double> b(t);
            CHECK(rep.max_albedo_nodes <= 1.0 + 1e-9);
            for (double mu : {0.02, 0.05, 0.1, 0.2, 0.5, 0.9, -0.02, -0.1, -0.3, -0.8}) {
                if (mu < 0 && !c.transmits)
                    continue;
                const double e = eval_albedo(b, mu, c.transmits, 200, c.azimuths);
                INFO(c.specs[0] << (on ? ", compensated" : "") << ": mu_i " << mu << ": albedo "
                                << e);
                // Within 0.5 % from mu = 0.1 up, 5 % below (the goals).
                if (on)
                    CHECK(std::fabs(e - 1.0) < (std::fabs(mu) >= 0.1 ? 0.005 : 0.05));
                else
                    CHECK(e < 0.97);
            }
        }
}

// The output's grazing nodes (docs/layered.md section 7): the table at
// grazing incidence against the adding evaluated there, along extra
// directions mu_i = 0.01 and 0.03 (layer.hpp), order by order: the table's
// coefficient of order m at (mu_i, x_b), the mean of eval times cos(m phi)
// over the azimuth, against the adding's A_m(mu_i, x_b), for the nodes x_b
// of the upper hemisphere. Before them the table fell to 0 below the
// smallest node (0.05 here): 80 % low at 0.01.
TEST_CASE("a layered table keeps its value at grazing incidence", "[layered]") {
    const std::vector<std::string> specs = {"dielectric eta=1.5 alpha=0.3", "lambert albedo=0.5"};
    fbsdf::LayeredOptions lo;
    lo.nodes = 32;
    lo.threads = 2;
    lo.channels = 1;
    lo.tolerance = 1e-4;
    fbsdf::LayeredReport rep;
    const fbsdf::Table t = fbsdf::Table::from_data(fbsdf::make_layered(stack_of(specs), lo, &rep));
    const fbsdf::BSDF<double> bsdf(t);
    // The adding along the extra directions, on make_layered's quadrature.
    fbsdf::Quadrature q = quadrature(32);
    q.extra = {0.01, 0.03};
    fbsdf::analytic::Dielectric d;
    d.eta = 1.5;
    d.alpha = 0.3;
    fbsdf::QuadratureProjection po;
    po.tolerance = 1e-5;
    po.max_orders = rep.orders;
    po.reciprocal = true;
    const fbsdf::TableData coat = fbsdf::project_on_quadrature(d, q, po, 2);
    const size_t n = q.nodes.size(), e = q.extra.size();
    const int np = 2 * rep.orders + 2;
    for (size_t k = 0; k < e; ++k) {
        const double mu_i = q.extra[k];
        const Vec wi{std::sqrt(1 - mu_i * mu_i), 0, mu_i};
        double worst = 0.0, peak = 0.0;
        for (int m : {0, 1, 2, 4, 8}) {
            fbsdf::ScatteringMatrices c, base, stack;
            fbsdf::interface_matrices(coat, q, m, 0, false, c);
            fbsdf::lambert_matrices(0.5, q, m, base);
            stack = fbsdf::add_layers(c, base);
            for (size_t b = 0; b < n; ++b) {
                const double ref = stack.Rt_e.from[k * n + b] /
                                   (fbsdf::order_weight(m) * std::sqrt(q.weights[b]));
                // The table's A_m(mu_i, x_b): eval = sum_m A_m cos(m phi_d).
                const double mo = q.nodes[b], so = std::sqrt(1 - mo * mo);
                double am = 0.0;
                for (int p = 0; p < np; ++p) {
                    const double ph = (p + 0.5) * 2 * kPi / np;
                    am += bsdf.eval(wi, Vec{so * std::cos(ph), so * std::sin(ph), mo})[0] *
                          std::cos(m * ph);
                }
                am *= (m == 0 ? 1.0 : 2.0) / np;
                // (phi_d = pi between wi's azimuth and the opposite of wo's: the sign
                // of the odd orders.)
                const double tab = m % 2 ? -am : am;
                worst = std::max(worst, std::fabs(tab - ref));
                peak = std::max(peak, std::fabs(ref));
            }
        }
        INFO("mu_i " << mu_i << ": largest |table - adding| " << worst << " of " << peak);
        CHECK(worst < 0.02 * peak);
    }
}

// Made layered tables ring like any other (docs/sampling.md): sample()
// follows pdf() with the default density (the table's grid, on the grid's own
// cells, support/grid_chi2.hpp) and with the Fourier density (20 x 40 cells
// of (cos theta_o, phi_o), 6 x 6 x 64 quadrature points each), and every
// sample is consistent with pdf() and eval(). An opaque coated gold and a
// transmitting coat-medium-coat stack, incidence near the pole, oblique,
// grazing and (transmitting) from below. Chi-square: fixed seeds, overall
// significance 0.01 over the 14 cases with the Sidak correction.
TEST_CASE("chi-square and sample consistency on made layered tables", "[layered][chi2]") {
    struct Case {
        std::vector<std::string> specs;
        std::vector<double> cosines;
        std::vector<int> sides;
    };
    const std::vector<Case> cases = {
        {{"dielectric eta=1.5 alpha=0.2", "conductor material=Au alpha=0.3"}, {0.9, 0.4, 0.05}, {1}},
        {{"dielectric eta=1.5 alpha=0.3", "medium tau=0.5 albedo=0.9 g=0.5",
          "dielectric eta=1 alpha=0.4"},
         {0.9, 0.4, 0.05, -0.6},
         {1, -1}},
    };
    const double alpha = sidak(0.01, 14);
    fbsdf::LayeredOptions lo;
    lo.nodes = 40;
    lo.threads = 2;
    uint64_t seed = 4242;
    for (const Case &c : cases) {
        const fbsdf::Table t = fbsdf::Table::from_data(fbsdf::make_layered(stack_of(c.specs), lo));
        const fbsdf::SamplingGrid grid(t);
        const fbsdf::BSDF<double> by_grid(t), by_fourier(t, fbsdf::Density::fourier);
        const fbsdf::BSDF<float> by_grid_f(t), by_fourier_f(t, fbsdf::Density::fourier);
        for (double mu : c.cosines) {
            const Vec3 wi = direction<Vec3>(mu, 0.7);
            const Chi2Result rg = grid_chi2_test(by_grid, t, grid, wi, 1000000, ++seed);
            const Chi2Result rf = chi2_test(by_fourier, wi, 200000, ++seed, 20, 40, 6);
            INFO(c.specs[0] << " ... " << c.specs.back() << ", mu_i " << mu << ": grid "
                            << rg.describe() << "; Fourier " << rf.describe() << " (alpha "
                            << alpha << ")");
            CHECK(rg.problem.empty());
            CHECK(rg.p_value > alpha);
            CHECK(rf.problem.empty());
            CHECK(rf.p_value > alpha);
        }
        const double cosines[4] = {0.9, 0.4, 0.05, 0.01};
        for (const auto *b : {&by_grid, &by_fourier})
            sample_sweep(*b, c.sides, cosines, ++seed, 5000, [&](const Vec3 &wi, const auto &s) {
                INFO(c.specs[0] << " wi " << wi.x << " " << wi.y << " " << wi.z);
                require_consistent_sample(*b, wi, s, 1e-5);
            });
        for (const auto *b : {&by_grid_f, &by_fourier_f})
            sample_sweep(*b, c.sides, cosines, ++seed, 5000, [&](const Vec3 &wi, const auto &s) {
                INFO(c.specs[0] << " wi " << wi.x << " " << wi.y << " " << wi.z << " (float)");
                require_consistent_sample(*b, wi, s, 1e-4);
            });
    }
}

TEST_CASE("layer specs: values, defaults and errors naming the layer and key", "[layered]") {
    const fbsdf::LayerSpec c = fbsdf::parse_layer_spec("conductor material=Au alpha=0.2", 1);
    CHECK(c.kind == fbsdf::LayerKind::conductor);
    CHECK(c.eta_rgb[0] == Approx(0.18299));
    const fbsdf::LayerSpec m = fbsdf::parse_layer_spec("medium tau=0.5 albedo=0.9,0.8,0.7", 1);
    CHECK(m.g == 0.0);
    CHECK(m.albedo[2] == Approx(0.7));
    auto message = [](const std::vector<std::string> &specs) -> std::string {
        try {
            fbsdf::validate_stack(stack_of(specs));
        } catch (const fbsdf::Error &e) {
            return e.what();
        }
        return "";
    };
    CHECK(message({"plastic eta=1.5"}).find("layer 1: unknown kind 'plastic'") == 0);
    CHECK(message({"dielectric eta=1.5 alpha=0.1 colour=red"}).find("unknown key 'colour'") !=
          std::string::npos);
    CHECK(message({"dielectric eta= alpha=0.1"}).find("eta: missing value") != std::string::npos);
    CHECK(message({"dielectric eta=-1 alpha=0.1", "lambert albedo=1"}).find("layer 1 (dielectric): eta") == 0);
    CHECK(message({"dielectric eta=1.5 alpha=3", "lambert albedo=1"}).find("alpha") != std::string::npos);
    CHECK(message({"lambert albedo=1", "dielectric eta=1.5 alpha=0.1"})
              .find("layer 2 (dielectric): lies below an opaque layer") == 0);
    CHECK(message({"dielectric eta=1.5 alpha=0.1", "medium tau=-1 albedo=1", "lambert albedo=1"})
              .find("layer 2 (medium): tau") == 0);
    CHECK(message({"lambert albedo=1.2"}).find("layer 1 (lambert): albedo") == 0);
    CHECK(message({"conductor material=Au alpha-u=0.1"}).find("anisotropic") != std::string::npos);
    CHECK(message({"dielectric eta=1.5 alpha=0.1", "medium tau=1 albedo=1"}).find("last") !=
          std::string::npos);
    CHECK(message({"dielectric eta=1.5 alpha=0.1", "lambert albedo=0.5"}).empty());
}

#ifdef FBSDF_TOOL_PATH
TEST_CASE("fbsdf make layered: a bad stack exits 2 and writes no file", "[layered][tool]") {
    const std::string out = case_temp_path("bad.fbsdf");
    struct Bad {
        std::string args, expect;
    };
    const std::vector<Bad> bad = {
        {"--layer \"plastic eta=1.5\"", "unknown kind"},
        {"--layer \"dielectric eta=1.5 alpha=0.1 foo=1\"", "unknown key 'foo'"},
        {"--layer \"dielectric eta alpha=0.1\"", "eta: missing value"},
        {"--layer \"dielectric eta=0 alpha=0.1\" --layer \"lambert albedo=1\"", "layer 1 (dielectric): eta"},
        {"--layer \"dielectric eta=1.5 alpha=2\" --layer \"lambert albedo=1\"", "alpha"},
        {"--layer \"lambert albedo=1\" --layer \"lambert albedo=1\"", "below an opaque layer"},
        {"--layer \"dielectric eta=1.5 alpha=0.1\" --layer \"medium tau=-1 albedo=1\" --layer "
         "\"lambert albedo=1\"",
         "layer 2 (medium): tau"},
        {"--layer \"lambert albedo=1.5\"", "layer 1 (lambert): albedo"},
        {"--layer \"conductor material=Au alpha=0.1 alpha-u=0.2\"", "anisotropic"},
        {"--layer \"lambert albedo=1\" --energy-compensation maybe", "expected on or off"},
        {"--layer \"lambert albedo=1\" --max-orders 2,64", "isotropic"},
        {"--layer \"lambert albedo=1\" --nodes 7", "--nodes"},
    };
    for (const Bad &b : bad) {
        std::remove(out.c_str());
        std::string err;
        const int status = run_tool("make layered " + b.args + " -o \"" + out + "\"", err);
        INFO(b.args << "\n" << err);
        CHECK(status == 2);
        CHECK(err.find(b.expect) != std::string::npos);
        CHECK(!file_exists(out));
    }
    // A good one writes its table.
    std::string err;
    const std::string good = case_temp_path("good.bsdf");
    CHECK(run_tool("make layered --layer \"dielectric eta=1.5 alpha=0.3\" --layer \"lambert "
                   "albedo=0.5\" --nodes 32 --channels 1 --quiet -o \"" + good + "\"",
                   err) == 0);
    const fbsdf::Table t = fbsdf::Table::load(good);
    CHECK(t.node_count() == 44);  // 32 + 2, and 5 grazing nodes a side
    CHECK(t.channels() == 1);
}
#endif

}  // namespace test_layered
