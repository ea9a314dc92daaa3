// The load-time sampling of detail/ringing/series_minimum.hpp, whose
// scratch is O(md) however many the points: SeriesMinimum takes
// M points one residue class at a time (P-point transforms of twisted
// coefficients), so its samples must be those of the series itself, and the
// bounds built on them (the certificates' minimum, the envelopes) must still
// bound the series everywhere. Random series with fixed seeds; the reference
// is the series summed directly in double.

#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <random>
#include <vector>

#include <fourierbsdf/fourierbsdf.hpp>

namespace test_series_minimum {

namespace {

constexpr double kTwoPi = 6.283185307179586;

// A[(K + s) md + d], the stored layout: a decaying random series around a
// constant `mean`.
std::vector<double> random_series(int K, int md, double mean, std::mt19937 &rng) {
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::vector<double> a(size_t(2 * K + 1) * md);
    for (int s = -K; s <= K; ++s)
        for (int d = 0; d < md; ++d)
            a[size_t(K + s) * md + d] = u(rng) / (1.0 + 0.1 * d) / (1.0 + std::abs(s));
    a[size_t(K) * md] += mean;
    return a;
}

// F(phi_s, phi_d) = sum A[s,d] cos(s phi_s + d phi_d).
double series(const std::vector<double> &a, int K, int md, double ps, double pd) {
    double v = 0;
    for (int s = -K; s <= K; ++s)
        for (int d = 0; d < md; ++d)
            v += a[size_t(K + s) * md + d] * std::cos(s * ps + d * pd);
    return v;
}

double abs_sum(const std::vector<double> &a) {
    double n = 0;
    for (double x : a)
        n += std::fabs(x);
    return n;
}

}  // namespace

TEST_CASE("SeriesMinimum: each residue class holds the series' own samples", "[ringing][minimum]") {
    std::mt19937 rng(11);
    for (int md : {5, 40, 173}) {
        const int K = 2;
        const std::vector<double> a = random_series(K, md, 0.0, rng);
        const double *c0 = a.data() + size_t(K) * md;
        const double tol = 1e-13 * abs_sum(a);
        for (size_t M : {fbsdf::next_pow2(size_t(2 * md)), fbsdf::next_pow2(size_t(32 * md))}) {
            fbsdf::detail::SeriesMinimum minimum;
            const size_t P = minimum.points(M, md), Q = M / P;
            REQUIRE(P * Q == M);
            double worst = 0;
            for (size_t r = 0; r < Q; ++r) {
                minimum.residue(r);
                // Grid point e = Q p + r is x = -2 pi e / M.
                minimum.even_transform(c0, 0, 0);
                std::vector<std::complex<double>> g0(minimum.samples(), minimum.samples() + P);
                minimum.even_pair(c0);
                std::vector<std::complex<double>> pair(minimum.samples(), minimum.samples() + P);
                minimum.odd_transform(a.data() + size_t(K + 1) * md, a.data() + size_t(K - 1) * md,
                                   0);
                for (size_t p = 0; p < P; ++p) {
                    const double x = -kTwoPi * double(Q * p + r) / double(M),
                                 x1 = -kTwoPi * double(Q * p + r + 1) / double(M);
                    double ref0 = 0, ref1 = 0;
                    std::complex<double> ref_s(0.0, 0.0);
                    for (int d = 0; d < md; ++d) {
                        ref0 += c0[d] * std::cos(d * x);
                        ref1 += c0[d] * std::cos(d * x1);
                        // G_1 = sum_d A[1,d] e^{i d x} + A[-1,d] e^{-i d x}
                        ref_s += a[size_t(K + 1) * md + d] * std::polar(1.0, d * x) +
                                 a[size_t(K - 1) * md + d] * std::polar(1.0, -d * x);
                    }
                    worst = std::max(worst, std::fabs(g0[p].real() - ref0));
                    worst = std::max(worst, std::fabs(pair[p].real() - ref0));
                    worst = std::max(worst, std::fabs(pair[p].imag() - ref1));
                    worst = std::max(worst, std::abs(minimum.samples()[p] - ref_s));
                }
            }
            INFO("md " << md << ", M " << M << " (" << Q << " classes of " << P << ")");
            CHECK(worst <= tol);
        }
    }
}

TEST_CASE("SeriesMinimum: the certificates' minimum and the envelopes bound the series",
          "[ringing][minimum]") {
    std::mt19937 rng(12);
    int proved = 0, refuted = 0;
    for (int trial = 0; trial < 12; ++trial) {
        const int K = trial % 3 == 0 ? 0 : 1 + trial % 2, md = 33 + 6 * trial;
        std::vector<double> a = random_series(K, md, 0.0, rng);
        const bool symmetric = K == 0;
        const int bins = symmetric ? 16 : 32;
        const double span = symmetric ? kTwoPi / 2 : kTwoPi;
        // Dense samples: 16 per order in phi_d, 8 (2K + 1) in phi_s.
        const int nd = 16 * md, ns = K ? 8 * (2 * K + 1) : 1;
        double dense = INFINITY;
        std::vector<double> lo_dense(size_t(bins), INFINITY), hi_dense(size_t(bins), -INFINITY);
        for (int j = 0; j < nd; ++j) {
            const double pd = span * (j + 0.5) / nd;
            const int b = std::min(bins - 1, int(pd / span * bins));
            for (int k = 0; k < ns; ++k) {
                const double v = series(a, K, md, kTwoPi * k / ns, pd);
                dense = std::min(dense, v);
                lo_dense[size_t(b)] = std::min(lo_dense[size_t(b)], v);
                hi_dense[size_t(b)] = std::max(hi_dense[size_t(b)], v);
            }
        }
        REQUIRE(dense < 0);
        // A constant c added to A[0,0] shifts F by c: a series that dips to
        // 10 % of its depth below zero, and one that stays 50 % above.
        for (double factor : {0.9, 1.5}) {
            const double c = -dense * factor;
            std::vector<double> b = a;
            b[size_t(K) * md] += c;
            fbsdf::detail::SeriesMinimum minimum;
            const double bound = minimum(b.data(), K, md);
            INFO("trial " << trial << ": K " << K << ", md " << md << ", dense minimum "
                          << dense + c << ", bound " << bound);
            // A proof is sound and below the true minimum (a refutation
            // returns some negative value).
            if (bound >= 0)
                CHECK(bound <= dense + c);
            if (factor < 1)
                CHECK(bound < 0);
            else
                CHECK(bound >= 0);  // not vacuous: a clear margin is proved
            (bound >= 0 ? proved : refuted) += 1;
            // The envelope (FFT points, one class at a time) bounds every dense
            // sample (float coefficients: slack for their rounding).
            std::vector<float> bf(b.begin(), b.end()), lo(static_cast<size_t>(bins)),
                hi(static_cast<size_t>(bins));
            fbsdf::detail::pair_envelope_fft(bf.data(), K, md, bins, symmetric, lo.data(),
                                             hi.data(), minimum);
            const double slack = 1e-6 * abs_sum(b);
            for (int k = 0; k < bins; ++k) {
                CHECK(double(lo[size_t(k)]) <= lo_dense[size_t(k)] + c + slack);
                CHECK(double(hi[size_t(k)]) >= hi_dense[size_t(k)] + c - slack);
            }
        }
    }
    CHECK(proved == 12);
    CHECK(refuted == 12);
}

}  // namespace test_series_minimum
