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

}  // namespace fbsdf
