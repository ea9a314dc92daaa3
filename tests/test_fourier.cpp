// Fourier series kernels (detail/math/fourier.hpp) against direct sums with std::cos.

#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <vector>

#include <fourierbsdf/detail/math/fourier.hpp>

namespace test_fourier {

namespace {
constexpr double kPi = 3.14159265358979323846;

double rel_err(double a, double b, double scale) { return std::fabs(a - b) / scale; }
}  // namespace

TEST_CASE("trig_table equals cos/sin of multiples", "[fourier]") {
    const int n = 1000;
    std::vector<double> c(n + 8), s(n + 8);
    for (double x : {0.0, 0.3, 1.0, kPi, 5.9, 2 * kPi}) {
        fbsdf::trig_table(x, 3, n, c.data(), s.data());
        for (int k = 0; k < n; ++k) {
            REQUIRE(c[k] == Approx(std::cos((k + 3) * x)).margin(1e-11));
            REQUIRE(s[k] == Approx(std::sin((k + 3) * x)).margin(1e-11));
        }
    }
}

TEST_CASE("cosine series equals the direct sum to 1e-6 relative", "[fourier]") {
    std::mt19937_64 rng(4);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int n : {1, 2, 3, 7, 16, 40}) {
        std::vector<double> a(n);
        double scale = 0;
        for (double &v : a) {
            v = u(rng);
            scale += std::fabs(v);
        }
        for (int trial = 0; trial < 50; ++trial) {
            double x = (u(rng) + 1) * kPi;
            double direct = 0;
            for (int k = 0; k < n; ++k)
                direct += a[k] * std::cos(k * x);
            double v = fbsdf::cosine_series(a.data(), n, x);
            REQUIRE(rel_err(v, direct, scale) < 1e-6);
        }
    }
}

TEST_CASE("complex series value and integral equal the direct sums", "[fourier]") {
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int n : {1, 5, 8, 9, 100, 517}) {
        int n8 = (n + 7) / 8 * 8;
        std::vector<double> re(n8 + 8, 0.0), im(n8 + 8, 0.0), recip(n8 + 8, 0.0);
        double scale = 0;
        for (int q = 0; q < n; ++q) {
            re[q] = u(rng) / (1 + q);
            im[q] = q == 0 ? 0.0 : u(rng) / (1 + q);
            scale += std::fabs(re[q]) + std::fabs(im[q]);
        }
        for (int q = 1; q < n8 + 8; ++q)
            recip[q] = 1.0 / q;
        for (double phi : {0.0, 0.7, 2.0, kPi, 4.4, 2 * kPi - 1e-9}) {
            double h, H;
            fbsdf::complex_series_eval(re.data(), im.data(), recip.data(), n8, phi, h, H);
            double dh = 0, dH = re[0] * phi;
            for (int q = 0; q < n; ++q)
                dh += re[q] * std::cos(q * phi) - im[q] * std::sin(q * phi);
            for (int q = 1; q < n; ++q)
                dH += (re[q] * std::sin(q * phi) + im[q] * (std::cos(q * phi) - 1)) / q;
            REQUIRE(rel_err(h, dh, scale) < 1e-6);
            REQUIRE(rel_err(H, dH, scale * 2 * kPi) < 1e-6);
        }
    }
}

TEST_CASE("series_eval_cs value, integral and derivative equal the direct sums", "[fourier]") {
    // The sampler's Halley iteration (detail/query/sample.inl) reads all three;
    // a cosine series (im null) and a complex one.
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int n : {1, 5, 8, 9, 100, 517}) {
        const int n8 = (n + 7) / 8 * 8;
        std::vector<double> re(n8, 0.0), im(n8, 0.0), recip(n8, 0.0);
        double scale = 0, dscale = 0;
        for (int q = 0; q < n; ++q) {
            re[q] = u(rng) / (1 + q);
            im[q] = q == 0 ? 0.0 : u(rng) / (1 + q);
            scale += std::fabs(re[q]) + std::fabs(im[q]);
            dscale += q * (std::fabs(re[q]) + std::fabs(im[q]));
        }
        for (int q = 1; q < n8; ++q)
            recip[q] = 1.0 / q;
        for (bool complex : {false, true})
            for (double phi : {0.0, 0.7, 2.0, kPi, 4.4, 2 * kPi - 1e-9}) {
                double h, H, dh;
                fbsdf::series_eval_cs(re.data(), complex ? im.data() : nullptr, recip.data(), n8,
                                      phi, std::cos(phi), std::sin(phi), h, H, dh);
                double xh = 0, xH = re[0] * phi, xd = 0;
                for (int q = 0; q < n; ++q) {
                    const double c = std::cos(q * phi), s = std::sin(q * phi);
                    const double i = complex ? im[q] : 0.0;
                    xh += re[q] * c - i * s;
                    xd -= q * (re[q] * s + i * c);
                    if (q > 0)
                        xH += (re[q] * s + i * (c - 1)) / q;
                }
                INFO("n " << n << " complex " << complex << " phi " << phi);
                REQUIRE(rel_err(h, xh, scale) < 1e-9);
                REQUIRE(rel_err(H, xH, scale * 2 * kPi) < 1e-9);
                REQUIRE(rel_err(dh, xd, dscale + 1e-300) < 1e-9);
            }
    }
}

TEST_CASE("series_integral_points equals the direct integral at its 17 points", "[fourier]") {
    // The sampler's bracket (fourier_series.inl): H at g * step * pi / 16,
    // from per-residue sums; lengths below, at and past the 32 residues, a
    // cosine series (im null) and a complex one, both steps.
    std::mt19937_64 rng(6);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    constexpr int G = fbsdf::SeriesCdfPoints<double>::kPoints;
    for (int n : {1, 8, 24, 32, 33, 64, 100, 517}) {
        const int n8 = (n + 7) / 8 * 8;
        std::vector<double> re(n8, 0.0), im(n8, 0.0), recip(n8, 0.0);
        double scale = 0;
        for (int q = 0; q < n; ++q) {
            re[q] = u(rng) / (1 + q);
            im[q] = q == 0 ? 0.0 : u(rng) / (1 + q);
            scale += std::fabs(re[q]) + std::fabs(im[q]);
        }
        for (int q = 1; q < n8; ++q)
            recip[q] = 1.0 / q;
        for (int step : {1, 2})
            for (bool complex : {false, true}) {
                double H[fbsdf::SeriesCdfPoints<double>::kLanes];
                fbsdf::series_integral_points(re.data(), complex ? im.data() : nullptr,
                                            recip.data(), n8, step, H);
                for (int g = 0; g <= G; ++g) {
                    const double phi = g * step * kPi / G;
                    double dH = re[0] * phi;
                    for (int q = 1; q < n; ++q)
                        dH += (re[q] * std::sin(q * phi) +
                               (complex ? im[q] * (std::cos(q * phi) - 1) : 0.0)) /
                              q;
                    INFO("n " << n << " step " << step << " complex " << complex << " g " << g);
                    REQUIRE(rel_err(H[g], dH, scale * 2 * kPi) < 1e-12);
                }
            }
    }
}

TEST_CASE("sampling a positive complex series inverts its integral", "[fourier]") {
    // h(phi) = 1 + 0.5 cos(phi - 0.3) + 0.2 cos(3 phi) > 0.
    std::vector<double> re(16, 0.0), im(16, 0.0), recip(16, 0.0);
    re[0] = 1;
    re[1] = 0.5 * std::cos(0.3);
    im[1] = -0.5 * std::sin(0.3);
    re[3] = 0.2;
    for (int q = 1; q < 16; ++q)
        recip[q] = 1.0 / q;
    for (double u : {0.0, 1e-9, 0.1, 0.25, 0.5, 0.77, 0.999999}) {
        double h;
        double phi = fbsdf::sample_complex_series(re.data(), im.data(), recip.data(), 8, u, h);
        REQUIRE(phi >= 0.0);
        REQUIRE(phi < 2 * kPi);
        double hv, H;
        fbsdf::complex_series_eval(re.data(), im.data(), recip.data(), 8, phi, hv, H);
        CHECK(H / (2 * kPi * re[0]) == Approx(u).margin(1e-9));
        CHECK(h == Approx(hv).margin(1e-12));
    }
}

}  // namespace test_fourier
