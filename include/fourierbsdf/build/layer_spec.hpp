#pragma once

// A layered material's description: the layers top (where light comes from)
// to bottom, their text form of `fbsdf make layered --layer SPEC`
// (docs/layered.md section 6) and the checks of a stack.
//
//   dielectric eta=1.5 alpha=0.1 [distribution=ggx|beckmann]
//   conductor  eta=R,G,B k=R,G,B alpha=0.1 [distribution=..] | material=Au|Ag|Al|Cu|Cr ...
//   lambert    albedo=R,G,B | albedo=A
//   medium     tau=0.5 albedo=R,G,B [g=0.5]

#include <array>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "../error.hpp"
#include "analytic.hpp"

namespace fbsdf {

enum class LayerKind { dielectric, conductor, lambert, medium };

inline const char *layer_kind_name(LayerKind k) {
    switch (k) {
    case LayerKind::dielectric: return "dielectric";
    case LayerKind::conductor: return "conductor";
    case LayerKind::lambert: return "lambert";
    default: return "medium";
    }
}

// One layer. Indices are absolute: a dielectric's `eta` is the index below
// it (above it is the previous dielectric's, 1 at the top); a conductor's
// eta + i k is divided by the index above it; a medium lies inside the
// dielectric above it.
struct LayerSpec {
    LayerKind kind = LayerKind::dielectric;
    analytic::Distribution distribution = analytic::Distribution::GGX;
    double alpha = 0.1;                          // dielectric, conductor
    double eta = 1.5;                            // dielectric
    std::array<double, 3> eta_rgb{0.0, 0.0, 0.0};  // conductor
    std::array<double, 3> k_rgb{0.0, 0.0, 0.0};    // conductor
    std::array<double, 3> albedo{0.5, 0.5, 0.5};   // lambert; medium (single scattering)
    double tau = 0.0, g = 0.0;                   // medium: optical depth, HG asymmetry

    bool opaque() const { return kind == LayerKind::conductor || kind == LayerKind::lambert; }
    bool grey() const {
        if (kind == LayerKind::dielectric)
            return true;
        if (kind == LayerKind::conductor)
            return eta_rgb[0] == eta_rgb[1] && eta_rgb[1] == eta_rgb[2] && k_rgb[0] == k_rgb[1] &&
                   k_rgb[1] == k_rgb[2];
        return albedo[0] == albedo[1] && albedo[1] == albedo[2];
    }
};

struct Stack {
    std::vector<LayerSpec> layers;  // top to bottom
};

namespace detail {

inline std::string layer_label(size_t index, const std::string &kind) {
    return "layer " + std::to_string(index + 1) + (kind.empty() ? "" : " (" + kind + ")");
}

inline bool parse_double(const std::string &text, double &v) {
    errno = 0;
    char *end = nullptr;
    v = std::strtod(text.c_str(), &end);
    return !text.empty() && *end == '\0' && errno != ERANGE && std::isfinite(v);
}

// "a,b,c" or one value for all three.
inline bool parse_rgb(const std::string &text, std::array<double, 3> &v) {
    std::vector<double> list;
    size_t start = 0;
    for (;;) {
        const size_t comma = text.find(',', start);
        double x;
        if (!parse_double(text.substr(start, comma - start), x))
            return false;
        list.push_back(x);
        if (comma == std::string::npos)
            break;
        start = comma + 1;
    }
    if (list.size() == 1)
        list.assign(3, list[0]);
    if (list.size() != 3)
        return false;
    v = {list[0], list[1], list[2]};
    return true;
}

}  // namespace detail

// Parses one SPEC (a kind and key=value words); `index` counts from 0 and
// names the layer in the messages. Throws Error naming the layer and the key.
inline LayerSpec parse_layer_spec(const std::string &text, size_t index) {
    std::istringstream in(text);
    std::string kind;
    in >> kind;
    const std::string where = detail::layer_label(index, kind);
    LayerSpec s;
    if (kind == "dielectric")
        s.kind = LayerKind::dielectric;
    else if (kind == "conductor")
        s.kind = LayerKind::conductor;
    else if (kind == "lambert")
        s.kind = LayerKind::lambert;
    else if (kind == "medium")
        s.kind = LayerKind::medium;
    else
        FBSDF_THROW Error(detail::layer_label(index, "") + ": unknown kind '" + kind +
                          "' (expected dielectric, conductor, lambert or medium)");
    bool have_eta = false, have_k = false, have_alpha = false, have_albedo = false,
         have_tau = false, have_material = false;
    std::string word;
    while (in >> word) {
        const size_t eq = word.find('=');
        const std::string key = word.substr(0, eq);
        if (eq == std::string::npos || eq + 1 == word.size())
            FBSDF_THROW Error(where + ": " + key + ": missing value (expected " + key + "=VALUE)");
        const std::string value = word.substr(eq + 1);
        auto number = [&](double &v) {
            if (!detail::parse_double(value, v))
                FBSDF_THROW Error(where + ": " + key + ": expected a number, got '" + value + "'");
        };
        auto rgb = [&](std::array<double, 3> &v) {
            if (!detail::parse_rgb(value, v))
                FBSDF_THROW Error(where + ": " + key + ": expected 1 or 3 comma-separated numbers, got '" +
                                  value + "'");
        };
        const bool rough = s.kind == LayerKind::dielectric || s.kind == LayerKind::conductor;
        if (rough && (key == "alpha-u" || key == "alpha-v" || key == "alpha_u" || key == "alpha_v"))
            FBSDF_THROW Error(where + ": " + key +
                              ": anisotropic roughness is not supported yet (isotropic only: "
                              "give alpha)");
        if (rough && key == "alpha")
            number(s.alpha), have_alpha = true;
        else if (rough && key == "distribution") {
            if (value == "ggx")
                s.distribution = analytic::Distribution::GGX;
            else if (value == "beckmann")
                s.distribution = analytic::Distribution::Beckmann;
            else
                FBSDF_THROW Error(where + ": distribution: expected ggx or beckmann, got '" + value +
                                  "'");
        } else if (s.kind == LayerKind::dielectric && key == "eta")
            number(s.eta), have_eta = true;
        else if (s.kind == LayerKind::conductor && key == "eta")
            rgb(s.eta_rgb), have_eta = true;
        else if (s.kind == LayerKind::conductor && key == "k")
            rgb(s.k_rgb), have_k = true;
        else if (s.kind == LayerKind::conductor && key == "material") {
            if (!analytic::find_metal(value, s.eta_rgb, s.k_rgb) || value == "mirror")
                FBSDF_THROW Error(where + ": material: unknown '" + value +
                                  "' (expected Au, Ag, Al, Cu or Cr)");
            have_material = true;
        } else if ((s.kind == LayerKind::lambert || s.kind == LayerKind::medium) &&
                   key == "albedo")
            rgb(s.albedo), have_albedo = true;
        else if (s.kind == LayerKind::medium && key == "tau")
            number(s.tau), have_tau = true;
        else if (s.kind == LayerKind::medium && key == "g")
            number(s.g);
        else
            FBSDF_THROW Error(where + ": unknown key '" + key + "'");
    }
    auto missing = [&](const char *key) {
        FBSDF_THROW Error(where + ": " + key + ": missing (expected " + key + "=VALUE)");
    };
    if (s.kind == LayerKind::dielectric && !have_eta)
        missing("eta");
    if ((s.kind == LayerKind::dielectric || s.kind == LayerKind::conductor) && !have_alpha)
        missing("alpha");
    if (s.kind == LayerKind::conductor) {
        if (have_material && (have_eta || have_k))
            FBSDF_THROW Error(where + ": material: give either material or eta and k");
        if (!have_material && !have_eta)
            missing("eta");
        if (!have_material && !have_k)
            missing("k");
    }
    if ((s.kind == LayerKind::lambert || s.kind == LayerKind::medium) && !have_albedo)
        missing("albedo");
    if (s.kind == LayerKind::medium && !have_tau)
        missing("tau");
    return s;
}

// Checks a stack's values and order; throws Error naming the layer and key.
inline void validate_stack(const Stack &stack) {
    if (stack.layers.empty())
        FBSDF_THROW Error("layered: the stack has no layers");
    double above = 1.0;
    for (size_t i = 0; i < stack.layers.size(); ++i) {
        const LayerSpec &s = stack.layers[i];
        const std::string where = detail::layer_label(i, layer_kind_name(s.kind));
        if (i > 0 && stack.layers[i - 1].opaque())
            FBSDF_THROW Error(where + ": lies below an opaque layer (layer " + std::to_string(i) +
                              ", " + layer_kind_name(stack.layers[i - 1].kind) +
                              ", must be the last)");
        if ((s.kind == LayerKind::dielectric || s.kind == LayerKind::conductor) &&
            !(s.alpha >= 0.01 && s.alpha <= 1.0))
            FBSDF_THROW Error(where + ": alpha: expected a value in [0.01, 1]");
        if (s.kind == LayerKind::dielectric) {
            if (!(s.eta > 0.0 && std::isfinite(s.eta)))
                FBSDF_THROW Error(where + ": eta: expected a positive index");
            if (std::fabs(s.eta / above - 1.0) < 1e-6)
                FBSDF_THROW Error(where + ": eta: equals the index above it (" +
                                  std::to_string(above) + "): the interface would not scatter");
            above = s.eta;
        }
        if (s.kind == LayerKind::conductor)
            for (int c = 0; c < 3; ++c) {
                if (!(s.eta_rgb[size_t(c)] > 0.0 && std::isfinite(s.eta_rgb[size_t(c)])))
                    FBSDF_THROW Error(where + ": eta: expected positive indices");
                if (!(s.k_rgb[size_t(c)] >= 0.0 && std::isfinite(s.k_rgb[size_t(c)])))
                    FBSDF_THROW Error(where + ": k: expected non-negative values");
            }
        if (s.kind == LayerKind::lambert || s.kind == LayerKind::medium)
            for (int c = 0; c < 3; ++c)
                if (!(s.albedo[size_t(c)] >= 0.0 && s.albedo[size_t(c)] <= 1.0))
                    FBSDF_THROW Error(where + ": albedo: expected values in [0, 1]");
        if (s.kind == LayerKind::medium) {
            if (!(s.tau >= 0.0 && std::isfinite(s.tau)))
                FBSDF_THROW Error(where + ": tau: expected a finite optical depth >= 0");
            if (!(s.g > -1.0 && s.g < 1.0))
                FBSDF_THROW Error(where + ": g: expected a value in (-1, 1)");
            if (i + 1 == stack.layers.size())
                FBSDF_THROW Error(where + ": a medium cannot be the last layer (its unscattered "
                                          "light would be a delta in transmission): put an "
                                          "interface or a base below it");
        }
    }
}

// The stack as JSON (table metadata).
inline std::string describe_stack(const Stack &stack) {
    std::ostringstream o;
    o.precision(9);
    o << "[";
    for (size_t i = 0; i < stack.layers.size(); ++i) {
        const LayerSpec &s = stack.layers[i];
        o << (i ? ", " : "") << "{\"kind\": \"" << layer_kind_name(s.kind) << "\"";
        if (s.kind == LayerKind::dielectric || s.kind == LayerKind::conductor)
            o << ", \"distribution\": \"" << analytic::distribution_name(s.distribution)
              << "\", \"alpha\": " << s.alpha;
        if (s.kind == LayerKind::dielectric)
            o << ", \"eta\": " << s.eta;
        if (s.kind == LayerKind::conductor)
            o << ", \"eta\": " << analytic::json_rgb(s.eta_rgb)
              << ", \"k\": " << analytic::json_rgb(s.k_rgb);
        if (s.kind == LayerKind::lambert || s.kind == LayerKind::medium)
            o << ", \"albedo\": " << analytic::json_rgb(s.albedo);
        if (s.kind == LayerKind::medium)
            o << ", \"tau\": " << s.tau << ", \"g\": " << s.g;
        o << "}";
    }
    o << "]";
    return o.str();
}

}  // namespace fbsdf
