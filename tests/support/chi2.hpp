#pragma once

// Chi-square goodness of fit of BSDF::sample against BSDF::pdf over a grid of
// (cos theta_o, phi_o) cells of the whole sphere (API convention). Expected
// counts integrate pdf() over each cell with Gauss-Legendre quadrature; cells
// expecting fewer than 5 samples are pooled into one; a sample in a cell of
// (numerically) zero expectation fails the test outright.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <fourierbsdf/fourierbsdf.hpp>

namespace fbsdf_test {

using fbsdf::kPi;

struct Vec3 {
    double x = 0, y = 0, z = 0;
};
struct Vec3f {
    float x = 0, y = 0, z = 0;
};

// Uniform in [0, 1) for T (never rounds up to 1 in float).
template <typename T>
inline T uniform01(std::mt19937_64 &rng) {
    if constexpr (sizeof(T) == 4)
        return T(rng() >> 40) * T(1.0 / 16777216.0);
    else
        return T(rng() >> 11) * T(1.0 / 9007199254740992.0);
}

// Regularized upper incomplete gamma Q(a, x) (Numerical-Recipes-style series /
// continued fraction); p-value of chi2 with k dof is Q(k/2, chi2/2).
inline double gamma_q(double a, double x) {
    if (x <= 0)
        return 1.0;
    const double gln = std::lgamma(a);
    if (x < a + 1) {
        double ap = a, sum = 1.0 / a, del = sum;
        for (int n = 0; n < 100000; ++n) {
            ap += 1;
            del *= x / ap;
            sum += del;
            if (std::fabs(del) < std::fabs(sum) * 1e-15)
                break;
        }
        return 1.0 - sum * std::exp(-x + a * std::log(x) - gln);
    }
    double b = x + 1 - a, c = 1e300, d = 1 / b, h = d;
    for (int i = 1; i < 100000; ++i) {
        double an = -i * (i - a);
        b += 2;
        d = an * d + b;
        if (std::fabs(d) < 1e-300)
            d = 1e-300;
        c = b + an / c;
        if (std::fabs(c) < 1e-300)
            c = 1e-300;
        d = 1 / d;
        double del = d * c;
        h *= del;
        if (std::fabs(del - 1) < 1e-15)
            break;
    }
    return std::exp(-x + a * std::log(x) - gln) * h;
}

// Per-test significance for an overall level alpha over m tests (Sidak).
inline double sidak(double alpha, int m) { return 1.0 - std::pow(1.0 - alpha, 1.0 / m); }

struct Chi2Result {
    double chi2 = 0, p_value = 0;
    int dof = 0, cells = 0;
    long valid = 0, samples = 0;
    double expected_total = 0;  // integral of pdf over the sphere
    std::string problem;        // non-empty: failed outright (sample in an empty cell...)
    std::string describe() const {
        std::ostringstream o;
        o << "chi2 = " << chi2 << ", dof = " << dof << ", p = " << p_value << ", valid " << valid
          << " / " << samples << ", integral of pdf = " << expected_total;
        if (!problem.empty())
            o << ", " << problem;
        return o.str();
    }
};

// 8-point Gauss-Legendre nodes and weights on [-1, 1].
inline const double *gl8_nodes() {
    static const double x[8] = {-0.9602898564975363, -0.7966664774136267, -0.5255324099163290,
                                -0.1834346424956498, 0.1834346424956498,  0.5255324099163290,
                                0.7966664774136267,  0.9602898564975363};
    return x;
}
inline const double *gl8_weights() {
    static const double w[8] = {0.1012285362903763, 0.2223810344533745, 0.3137066458778873,
                                0.3626837833783620, 0.3626837833783620, 0.3137066458778873,
                                0.2223810344533745, 0.1012285362903763};
    return w;
}

// Integral of value(wo) over each (cos theta_o, phi_o) cell: nt x np cells,
// cell row a spanning [lo, lo + width) of cos theta_o (cell(a, lo, width)),
// each cell split into sub x sub pieces of 8 x 8 Gauss-Legendre points.
template <typename V, typename F, typename Cell>
std::vector<double> integrate_cell_rows(const F &value, int nt, const Cell &cell, int np,
                                        int sub) {
    std::vector<double> e(size_t(nt) * np, 0.0);
    const double *gx = gl8_nodes(), *gw = gl8_weights();
    const double dphi = 2 * kPi / np;
    for (int a = 0; a < nt; ++a) {
        double lo, dmu;
        cell(a, lo, dmu);
        for (int b = 0; b < np; ++b) {
            double sum = 0;
            for (int sa = 0; sa < sub; ++sa)
                for (int sb = 0; sb < sub; ++sb) {
                    double mu0 = lo + sa * dmu / sub, ph0 = b * dphi + sb * dphi / sub;
                    double hm = dmu / sub / 2, hp = dphi / sub / 2;
                    for (int p = 0; p < 8; ++p)
                        for (int q = 0; q < 8; ++q) {
                            double mu = mu0 + hm * (1 + gx[p]), ph = ph0 + hp * (1 + gx[q]);
                            double st = std::sqrt(std::max(0.0, 1 - mu * mu));
                            V wo;
                            wo.x = decltype(wo.x)(st * std::cos(ph));
                            wo.y = decltype(wo.y)(st * std::sin(ph));
                            wo.z = decltype(wo.z)(mu);
                            sum += gw[p] * gw[q] * hm * hp * double(value(wo));
                        }
                }
            e[size_t(a) * np + b] = sum;
        }
    }
    return e;
}

// The same on nt equal rows over [-1, 1].
template <typename V, typename F>
std::vector<double> integrate_cells(const F &value, int nt, int np, int sub) {
    const double dmu = 2.0 / nt;
    return integrate_cell_rows<V>(
        value, nt,
        [&](int a, double &lo, double &width) {
            lo = -1 + a * dmu;
            width = dmu;
        },
        np, sub);
}

// The same of pdf(wi, wo).
template <typename T, typename V>
std::vector<double> integrate_pdf_cells(const fbsdf::BSDF<T> &bsdf, const V &wi, int nt, int np,
                                        int sub = 2) {
    return integrate_cells<V>([&](const V &wo) { return bsdf.pdf(wi, wo); }, nt, np, sub);
}

// Integral of pdf over the whole sphere (32 x 64 cells, 2 x 2 pieces each).
template <typename T, typename V>
double pdf_integral(const fbsdf::BSDF<T> &bsdf, const V &wi) {
    double sum = 0;
    for (double e : integrate_pdf_cells(bsdf, wi, 32, 64, 2))
        sum += e;
    return sum;
}

// The integral of pdf with the cos theta_o rows split at `breaks` (values in
// [-1, 1], any order): where the density jumps along mu_o (the Fourier
// density's zenith floor is constant per node segment), 8-point Gauss on
// pieces that straddle a jump errs by about the jump times the piece, so the
// rows end at the table's nodes. Each row is cut into `sub` pieces, phi into
// 32 cells of `sub` pieces.
template <typename T, typename V>
double pdf_integral_split(const fbsdf::BSDF<T> &bsdf, const V &wi, std::vector<double> breaks,
                          int sub = 4) {
    for (double &x : breaks)
        x = std::min(1.0, std::max(-1.0, x));
    breaks.push_back(-1.0);
    breaks.push_back(1.0);
    std::sort(breaks.begin(), breaks.end());
    breaks.erase(std::unique(breaks.begin(), breaks.end()), breaks.end());
    double sum = 0;
    for (double e : integrate_cell_rows<V>(
             [&](const V &wo) { return bsdf.pdf(wi, wo); }, int(breaks.size()) - 1,
             [&](int a, double &lo, double &width) {
                 lo = breaks[size_t(a)];
                 width = breaks[size_t(a) + 1] - lo;
             },
             32, sub))
        sum += e;
    return sum;
}

// The statistic of r.valid samples (r.samples drawn) binned into `observed`,
// against `expected` (per-cell integrals of the density, scaled here to sum
// to 1 over the cells): cells under 5 expected samples pooled into one;
// r.problem set where the cells expecting (almost) nothing, under 1e-9 of
// the samples each, got more samples than their summed expectation makes
// plausible (Poisson tail below 1e-6: with tens of thousands of cells their
// sum can reach a tenth of a sample), or fewer than 99.9 % of the samples
// were valid.
inline void chi2_from_cells(const std::vector<double> &expected,
                            const std::vector<double> &observed, Chi2Result &r) {
    const long samples = r.samples;
    for (double e : expected)
        r.expected_total += e;
    // Expected counts of valid samples: the sampler's density integrates to 1
    // over its support, so scale by the number of valid samples.
    double pooled_e = 0, pooled_o = 0, empty_e = 0, empty_o = 0;
    size_t empty_first = expected.size();
    for (size_t c = 0; c < expected.size(); ++c) {
        double e = expected[c] / r.expected_total * double(r.valid);
        double o = observed[c];
        if (e < 1e-9 * double(r.valid)) {
            empty_e += e;
            empty_o += o;
            if (o > 0 && empty_first == expected.size())
                empty_first = c;
        }
        if (e < 5) {
            pooled_e += e;
            pooled_o += o;
            continue;
        }
        r.chi2 += (o - e) * (o - e) / e;
        ++r.cells;
    }
    if (pooled_e > 0) {
        r.chi2 += (pooled_o - pooled_e) * (pooled_o - pooled_e) / pooled_e;
        ++r.cells;
    }
    r.dof = r.cells - 1;
    r.p_value = r.dof > 0 ? gamma_q(0.5 * r.dof, 0.5 * r.chi2) : 0.0;
    if (empty_o > 0) {
        // P(X >= empty_o) for X ~ Poisson(empty_e).
        double term = std::exp(-empty_e), below = 0;
        for (int j = 0; j < int(empty_o); ++j) {
            below += term;
            term *= empty_e / (j + 1);
        }
        if (1 - below < 1e-6 && r.problem.empty()) {
            std::ostringstream m;
            m << "cells expecting " << empty_e << " samples in all got " << empty_o
              << " (the first: cell " << empty_first << ")";
            r.problem = m.str();
        }
    }
    if (r.valid < samples * 0.999 && r.problem.empty()) {
        std::ostringstream m;
        m << "only " << r.valid << " of " << samples << " samples valid";
        r.problem = m.str();
    }
}

template <typename T, typename V>
Chi2Result chi2_test(const fbsdf::BSDF<T> &bsdf, const V &wi, long samples, uint64_t seed,
                     int nt = 10, int np = 20, int sub = 2) {
    Chi2Result r;
    r.samples = samples;
    std::vector<double> expected = integrate_pdf_cells(bsdf, wi, nt, np, sub);
    std::vector<double> observed(expected.size(), 0.0);
    std::mt19937_64 rng(seed);
    for (long k = 0; k < samples; ++k) {
        T u1 = uniform01<T>(rng), u2 = uniform01<T>(rng);
        auto s = bsdf.sample(wi, u1, u2);
        if (!s.valid)
            continue;
        ++r.valid;
        double mu = std::min(1.0, std::max(-1.0, double(s.wo.z)));
        double ph = std::atan2(double(s.wo.y), double(s.wo.x));
        if (ph < 0)
            ph += 2 * kPi;
        int a = std::min(nt - 1, int((mu + 1) / 2 * nt));
        int b = std::min(np - 1, int(ph / (2 * kPi) * np));
        observed[size_t(a) * np + b] += 1;
    }
    chi2_from_cells(expected, observed, r);
    return r;
}

// Unit direction from a cosine and an azimuth (API convention).
template <typename V>
inline V direction(double mu, double phi) {
    double st = std::sqrt(std::max(0.0, 1 - mu * mu));
    V v;
    v.x = decltype(v.x)(st * std::cos(phi));
    v.y = decltype(v.y)(st * std::sin(phi));
    v.z = decltype(v.z)(mu);
    return v;
}

}  // namespace fbsdf_test
