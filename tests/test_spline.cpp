// Catmull-Rom splines on non-uniform nodes (detail/math/spline.hpp): weights, integral,
// inversion of the integral.

#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <vector>

#include <fourierbsdf/detail/math/spline.hpp>

namespace test_spline {

namespace {

// Non-uniform nodes on [-1, 1] with a doubled 0, as in SCATFUN files.
std::vector<float> irregular_nodes() {
    return {-1.0f, -0.93f, -0.7f, -0.41f, -0.2f, -0.05f, 0.0f, 0.0f,
            0.02f, 0.15f,  0.33f, 0.6f,   0.81f, 0.97f,  1.0f};
}

template <typename T>
T blend(const std::vector<float> &nodes, const std::vector<double> &f, T x, bool &ok) {
    int off = 0;
    T w[4] = {};
    ok = fbsdf::catmull_rom_weights(nodes.data(), int(nodes.size()), x, off, w);
    T v = 0;
    for (int k = 0; k < 4; ++k)
        if (off + k >= 0 && off + k < int(nodes.size()))
            v += w[k] * T(f[off + k]);
        else
            REQUIRE(w[k] == T(0));
    return v;
}

}  // namespace

TEST_CASE("spline weights reproduce linear functions exactly", "[spline]") {
    const std::vector<float> nodes = irregular_nodes();
    std::vector<double> f(nodes.size());
    for (size_t k = 0; k < nodes.size(); ++k)
        f[k] = 0.7 - 1.9 * double(nodes[k]);
    std::mt19937_64 rng(1);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int trial = 0; trial < 2000; ++trial) {
        double x = trial == 0 ? -1.0 : trial == 1 ? 1.0 : trial == 2 ? 0.0 : u(rng);
        bool ok;
        double v = blend(nodes, f, x, ok);
        REQUIRE(ok);
        CHECK(v == Approx(0.7 - 1.9 * x).margin(1e-12));
        float vf = blend(nodes, f, float(x), ok);
        CHECK(vf == Approx(0.7 - 1.9 * x).margin(1e-5));
    }
}

TEST_CASE("spline weights interpolate node values", "[spline]") {
    const std::vector<float> nodes = irregular_nodes();
    std::mt19937_64 rng(2);
    std::uniform_real_distribution<double> u(-3.0, 3.0);
    std::vector<double> f(nodes.size());
    for (double &v : f)
        v = u(rng);
    for (size_t k = 0; k < nodes.size(); ++k) {
        bool ok;
        double v = blend(nodes, f, double(nodes[k]), ok);
        REQUIRE(ok);
        // At the doubled zero the spline takes the second copy's value.
        size_t expect = (nodes[k] == 0.0f && k + 1 < nodes.size() && nodes[k + 1] == 0.0f) ? k + 1 : k;
        CHECK(v == Approx(f[expect]).margin(1e-12));
    }
}

TEST_CASE("spline weights reject inputs outside the nodes and NaN", "[spline]") {
    const std::vector<float> nodes = irregular_nodes();
    int off;
    double w[4];
    CHECK_FALSE(fbsdf::catmull_rom_weights(nodes.data(), int(nodes.size()), 1.0000001, off, w));
    CHECK_FALSE(fbsdf::catmull_rom_weights(nodes.data(), int(nodes.size()), -1.5, off, w));
    CHECK_FALSE(fbsdf::catmull_rom_weights(nodes.data(), int(nodes.size()), std::nan(""), off, w));
    CHECK_FALSE(fbsdf::catmull_rom_weights(nodes.data(), 1, 0.0, off, w));
}

TEST_CASE("integral of the spline is exact for linear functions", "[spline]") {
    const std::vector<float> nodes = irregular_nodes();
    const int n = int(nodes.size());
    std::vector<double> f(n), cdf(n);
    for (int k = 0; k < n; ++k)
        f[k] = 2.0 + 0.5 * double(nodes[k]);
    fbsdf::integrate_catmull_rom(nodes.data(), n, f.data(), cdf.data());
    for (int k = 0; k < n; ++k) {
        double x = nodes[k];
        double exact = 2.0 * (x + 1.0) + 0.25 * (x * x - 1.0);
        CHECK(cdf[k] == Approx(exact).margin(1e-12));
    }
}

TEST_CASE("integral of a segment and its inversion are inverse to 1e-6", "[spline]") {
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    int tested = 0;
    for (int trial = 0; trial < 5000; ++trial) {
        double f0 = 2 * u(rng), f1 = 2 * u(rng), d0 = u(rng) - 0.5, d1 = u(rng) - 0.5;
        if (trial % 10 == 0)
            f0 = 0;  // a segment starting at zero density
        // Only segments whose cubic stays positive have a monotone integral.
        bool positive = true;
        for (int k = 0; k <= 100 && positive; ++k) {
            double v, i;
            fbsdf::hermite_eval_integral(f0, f1, d0, d1, k / 100.0, v, i);
            positive = v > 1e-3 || (k == 0 && v >= 0);
        }
        if (!positive)
            continue;
        ++tested;
        double t = u(rng), value, integral, density;
        fbsdf::hermite_eval_integral(f0, f1, d0, d1, t, value, integral);
        double back = fbsdf::invert_hermite_integral(f0, f1, d0, d1, integral, density);
        REQUIRE(back == Approx(t).margin(1e-6));
        CHECK(density == Approx(value).margin(1e-6));
        float tf = float(t), vf, intf, df;
        fbsdf::hermite_eval_integral(float(f0), float(f1), float(d0), float(d1), tf, vf, intf);
        float backf =
            fbsdf::invert_hermite_integral(float(f0), float(f1), float(d0), float(d1), intf, df);
        CHECK(backf == Approx(tf).margin(1e-3));
    }
    CHECK(tested > 1000);
}

TEST_CASE("segment integral matches the closed form of the Hermite cubic", "[spline]") {
    double f0 = 0.3, f1 = 1.7, d0 = 0.4, d1 = -0.2, v, integral;
    fbsdf::hermite_eval_integral(f0, f1, d0, d1, 1.0, v, integral);
    CHECK(v == Approx(f1));
    CHECK(integral == Approx(fbsdf::hermite_segment_integral(f0, f1, d0, d1, 1.0)));
    // Simpson's rule is exact for cubics.
    double vm, im;
    fbsdf::hermite_eval_integral(f0, f1, d0, d1, 0.5, vm, im);
    CHECK(integral == Approx((f0 + 4 * vm + f1) / 6.0).epsilon(1e-12));
}

TEST_CASE("inversion of the integral terminates on non-monotone and flat segments",
          "[spline]") {
    // A cubic that dips below zero and one that is flat zero: Newton alone
    // would wander; the bracket and the iteration cap stop it.
    const double cases[][4] = {{1.0, 1.0, -6.0, -6.0}, {0.0, 0.0, 0.0, 0.0}, {0.0, 1e-30, 0.0, 0.0},
                               {1.0, 0.0, -5.0, 5.0}};
    for (const auto &c : cases) {
        double total, v;
        fbsdf::hermite_eval_integral(c[0], c[1], c[2], c[3], 1.0, v, total);
        for (double frac : {0.0, 0.1, 0.5, 0.9, 1.0}) {
            double density;
            double t = fbsdf::invert_hermite_integral(c[0], c[1], c[2], c[3], frac * total, density);
            CHECK(t >= 0.0);
            CHECK(t <= 1.0);
            CHECK(std::isfinite(density));
        }
    }
}

}  // namespace test_spline
