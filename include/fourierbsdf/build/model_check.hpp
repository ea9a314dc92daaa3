#pragma once

// How well a table reproduces an analytic model (docs/make.md, "Accuracy"):
// the error measure that tests/test_make.cpp asserts and `fbsdf make --check`
// prints, so that users can check a table themselves.
//
//   error = max over channels and queries of |table - model| / P(wi),
//
// P(wi) the largest model value among the directions tested for that wi
// (luminance for a one-channel table).
// Directions: `incident` wi with |wi.z| in [0.2, 1] (both sides for a
// transmissive model), each with 60 wo uniform over |wo.z| >= 0.2, 60 near
// the mirror direction and, when transmissive, 60 near the refracted one;
// fixed seed. Excluded: the neighbourhoods where the model is not smooth
// (near_model_feature).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <random>
#include <vector>

#include "analytic.hpp"
#include "../bsdf.hpp"
#include "project.hpp"

namespace fbsdf {

namespace detail {
struct CheckDir {
    double x, y, z;
};
inline CheckDir check_dir(double z, double phi) {
    double s = std::sqrt(std::max(0.0, 1.0 - z * z));
    return {s * std::cos(phi), s * std::sin(phi), z};
}
inline CheckDir check_normalized(CheckDir v) {
    double l = std::sqrt(v.x * v.x + v.y * v.y + v.z * v.z);
    return {v.x / l, v.y / l, v.z / l};
}
}  // namespace detail

// True near the features of an interface of index eta that no table can
// follow: a transmission whose generalized half vector wi + e wo lies within
// |m.z| < 0.2 of the horizon (the model jumps to 0 there), and incidence from
// the denser side with |wi.m| within 0.05 of the critical cosine (total
// internal reflection sets in with an infinite slope). eta = 1: never.
template <class V>
inline bool near_model_feature(const V &wi, const V &wo, double eta) {
    if (eta == 1.0)
        return false;
    const bool reflect = wi.z * wo.z > 0;
    const double e = reflect ? 1.0 : (wi.z > 0 ? eta : 1.0 / eta);
    detail::CheckDir m =
        detail::check_normalized({wi.x + e * wo.x, wi.y + e * wo.y, wi.z + e * wo.z});
    if (!reflect && std::abs(m.z) < 0.2)
        return true;
    const double rel = wi.z < 0 ? eta : 1.0 / eta;  // index on wi's side over the other's
    if (rel > 1.0) {
        double c = std::abs(wi.x * m.x + wi.y * m.y + wi.z * m.z);
        if (std::abs(c - std::sqrt(1.0 - 1.0 / (rel * rel))) < 0.05)
            return true;
    }
    return false;
}

struct ModelCheck {
    double max_error = 0.0;  // max |table - model| / P(wi)
    long queries = 0;        // compared (excluded ones not counted)
};

template <class Model>
ModelCheck check_against_model(const Model &model, const Table &table, int incident = 80,
                               unsigned seed = 5) {
    const double eta = model.table_eta();
    const bool transmissive = eta != 1.0;
    BSDF<double> b(table);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    ModelCheck r;
    std::vector<detail::CheckDir> wos;
    std::vector<analytic::RGB> ref;
    for (int w = 0; w < incident; ++w) {
        double zi = 0.2 + 0.8 * u(rng);
        if (transmissive && w % 2)
            zi = -zi;
        const detail::CheckDir wi = detail::check_dir(zi, 2 * kPi * u(rng));
        wos.clear();
        for (int k = 0; k < 60; ++k) {
            double zo = (u(rng) < 0.5 ? 1 : -1) * (0.2 + 0.8 * u(rng));
            wos.push_back(detail::check_dir(zo, 2 * kPi * u(rng)));
        }
        for (int k = 0; k < 60; ++k) {
            detail::CheckDir wo = detail::check_normalized(
                {-wi.x + 0.3 * (u(rng) - 0.5), -wi.y + 0.3 * (u(rng) - 0.5), wi.z});
            if (std::abs(wo.z) >= 0.2)
                wos.push_back(wo);
        }
        if (transmissive) {
            const double scale = wi.z > 0 ? 1.0 / eta : eta;
            for (int k = 0; k < 60; ++k) {
                double x = -wi.x * scale + 0.3 * (u(rng) - 0.5);
                double y = -wi.y * scale + 0.3 * (u(rng) - 0.5), h = x * x + y * y;
                if (h <= 0.96)
                    wos.push_back({x, y, (wi.z > 0 ? -1.0 : 1.0) * std::sqrt(1.0 - h)});
            }
        }
        ref.clear();
        analytic::RGB peak{0, 0, 0};
        for (const auto &wo : wos) {
            ref.push_back(model.eval(wi, wo));
            if (table.channels() == 1) {  // a Y table answers Y in every channel
                double y = luminance(ref.back()[0], ref.back()[1], ref.back()[2]);
                ref.back() = {y, y, y};
            }
            for (int c = 0; c < 3; ++c)
                peak[size_t(c)] = std::max(peak[size_t(c)], ref.back()[size_t(c)]);
        }
        for (size_t k = 0; k < wos.size(); ++k) {
            if (near_model_feature(wi, wos[k], eta))
                continue;
            Spectrum<double> v = b.eval(wi, wos[k]);
            ++r.queries;
            for (int c = 0; c < 3; ++c)
                if (peak[size_t(c)] > 0)
                    r.max_error = std::max(r.max_error,
                                           std::abs(v[c] - ref[k][size_t(c)]) / peak[size_t(c)]);
        }
    }
    return r;
}

// Per-lobe accuracy (`fbsdf make --check`, docs/make.md "Accuracy"): the four
// lobes of a table, each over `pairs` random pairs (fixed seed) uniform in
// solid angle with both |wi.z|, |wo.z| in [min_cos, 1]:
//   0 reflection top       wi.z > 0, wo.z > 0
//   1 transmission top -> bottom   wi.z > 0, wo.z < 0
//   2 reflection bottom    wi.z < 0, wo.z < 0
//   3 transmission bottom -> top   wi.z < 0, wo.z > 0
// A pair's relative error is max over the channels where the model is > 0 of
//   |table - model| / max(model, floor P_lobe(wi)),
// P_lobe(wi) the largest model value of that lobe from wi (over the mirror or
// refracted direction and a fixed set of 64 directions of the lobe's
// hemisphere); the floor (1e-3) keeps a pair whose model value is far below
// its lobe's peak (a narrow Beckmann lobe's tail at 1e-30) from counting an
// error relative to nothing; pairs where the model is 0 (a dielectric's
// transmission beyond the horizon of its microfacets) have no relative error
// and are counted apart. `l1` is sum |table - model| / sum model over
// the pairs and channels (the lobe's L1 error, a Monte Carlo estimate), and
// a lobe whose model is black (model_sum == 0) reports table_sum instead.
// `plain_median`, `plain_p90`: the same pairs under the plain measure
// |table - model| / model (no floor; channels where the model is > 0), the
// one an outside check of a table most likely takes.
struct LobeError {
    long pairs = 0;            // pairs compared (model > 0 in some channel)
    long zero_pairs = 0;       // pairs where the model is 0 (not in median, p90; in l1)
    double median = 0.0;       // median relative error
    double p90 = 0.0;          // 90th percentile
    double plain_median = 0.0; // median of |table - model| / model
    double plain_p90 = 0.0;    // 90th percentile of |table - model| / model
    double l1 = 0.0;           // sum |table - model| / sum model
    double model_sum = 0.0;    // sum of the model values (0: a black lobe)
    double table_sum = 0.0;    // sum of the table values
};

struct LobeCheck {
    LobeError lobe[4];
};

inline const char *lobe_name(int k) {
    static const char *names[4] = {"reflection top", "transmission top->bottom",
                                   "reflection bottom", "transmission bottom->top"};
    return names[k & 3];
}

template <class Model>
LobeCheck check_lobes(const Model &model, const Table &table, long pairs = 3000,
                      unsigned seed = 11, double min_cos = 0.3, double floor = 1e-3) {
    BSDF<double> b(table);
    const double eta = model.table_eta();
    const int C = table.channels();
    LobeCheck r;
    std::vector<double> rel, plain;
    for (int lobe = 0; lobe < 4; ++lobe) {
        const double si = lobe < 2 ? 1.0 : -1.0;
        const double so = (lobe == 0 || lobe == 3) ? 1.0 : -1.0;
        const bool reflect = si == so;
        std::mt19937 rng(seed + 977u * unsigned(lobe));
        std::uniform_real_distribution<double> u(0.0, 1.0);
        auto value = [&](const analytic::RGB &v, int c) {
            if (C == 1)
                return luminance(v[0], v[1], v[2]);
            return v[size_t(c)];  // R, G, B (a Y table answers Y in every channel)
        };
        LobeError &e = r.lobe[lobe];
        rel.clear();
        plain.clear();
        double diff = 0.0;
        for (long k = 0; k < pairs; ++k) {
            const detail::CheckDir wi =
                detail::check_dir(si * (min_cos + (1.0 - min_cos) * u(rng)), 2 * kPi * u(rng));
            const detail::CheckDir wo =
                detail::check_dir(so * (min_cos + (1.0 - min_cos) * u(rng)), 2 * kPi * u(rng));
            // P_lobe(wi): the specular direction and 64 fixed directions.
            double peak[3] = {0.0, 0.0, 0.0};
            auto probe = [&](const detail::CheckDir &w) {
                const analytic::RGB v = model.eval(wi, w);
                for (int c = 0; c < (C == 1 ? 1 : 3); ++c)
                    peak[c] = std::max(peak[c], value(v, c));
            };
            if (reflect) {
                probe({-wi.x, -wi.y, wi.z});
            } else {
                const double rel_eta = wi.z > 0 ? 1.0 / eta : eta;  // n_i / n_t
                const double x = -wi.x * rel_eta, y = -wi.y * rel_eta, h = x * x + y * y;
                if (h < 1.0)
                    probe({x, y, so * std::sqrt(1.0 - h)});
            }
            for (int q = 0; q < 64; ++q)
                probe(detail::check_dir(so * (1.0 - (double(q / 8) + 0.5) / 8.0),
                                        2 * kPi * (double(q % 8) + 0.5) / 8.0));
            const analytic::RGB m = model.eval(wi, wo);
            const Spectrum<double> t = b.eval(wi, wo);
            double worst = 0.0, worst_plain = 0.0;
            bool black = true;
            for (int c = 0; c < (C == 1 ? 1 : 3); ++c) {
                const double mv = value(m, c), tv = t[c];
                e.model_sum += mv;
                e.table_sum += tv;
                diff += std::abs(tv - mv);
                if (mv > 0.0) {
                    black = false;
                    worst = std::max(worst, std::abs(tv - mv) / std::max(mv, floor * peak[c]));
                    worst_plain = std::max(worst_plain, std::abs(tv - mv) / mv);
                }
            }
            if (black)
                ++e.zero_pairs;  // no relative error; counted in the L1
            else {
                rel.push_back(worst);
                plain.push_back(worst_plain);
            }
        }
        e.pairs = long(rel.size());
        if (!rel.empty()) {
            auto quantile = [](std::vector<double> &v, double q) {
                std::sort(v.begin(), v.end());
                return v[std::min(v.size() - 1, size_t(q * double(v.size())))];
            };
            e.median = quantile(rel, 0.5);
            e.p90 = quantile(rel, 0.9);
            e.plain_median = quantile(plain, 0.5);
            e.plain_p90 = quantile(plain, 0.9);
        }
        e.l1 = e.model_sum > 0.0 ? diff / e.model_sum : 0.0;
    }
    return r;
}

}  // namespace fbsdf
