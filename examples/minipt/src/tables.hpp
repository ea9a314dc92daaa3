// minipt: Fourier tables made in code (an exact Lambert table) and by
// projecting analytic models (fbsdf::project), cached as SCATFUN files.
#pragma once

#include "common.hpp"

#include <fourierbsdf/fourierbsdf.hpp>

#include <memory>
#include <string>
#include <vector>

namespace minipt {

// Y of linear Rec. 709 RGB, the inverse of the library's G recovery rule
// G = 1.39829 Y - 0.100913 B - 0.297375 R (docs/api.md).
inline float table_luminance(const Color &c) {
    return (0.297375f * c.r + c.g + 0.100913f * c.b) / 1.39829f;
}

// Lambert table: F = albedo |mu_o| / pi on reflection pairs, order 1. The
// spline through |mu_o| is exact (Catmull-Rom reproduces linear functions);
// each zero node's row belongs to its own hemisphere, so along mu_i only
// [0, 1e-3] feels the step to the other side.
fbsdf::Table make_lambert_table(const Color &albedo);

// The analytic models the scene file can ask for (fourierbsdf/build/analytic.hpp).
struct AnalyticSpec {
    enum class Model { Lambert, Conductor, Dielectric } model = Model::Lambert;
    Color albedo{0.8f};                       // Lambert
    std::string metal = "Au";                 // Conductor: name for fbsdf::analytic::find_metal
    bool custom_ior = false;                  // Conductor: use ior_eta, ior_k instead of metal
    Color ior_eta{0.0f}, ior_k{0.0f};
    float alpha_u = 0.1f, alpha_v = 0.1f;     // Conductor; Dielectric uses alpha_u
    float eta = 1.5f;                         // Dielectric
    bool ggx = true;                          // GGX, else Beckmann
    int nodes = 0, max_order_d = 0, max_order_s = 0;  // 0: the projector chooses
    float tolerance = 0.0f;  // 0: the projector's automatic tolerance (docs/make.md)
};

bool have_projection();  // compiled with fourierbsdf/build/project.hpp

// Projects the model (fbsdf::project), or loads the cached result from
// cache_dir (empty: no cache). `what` receives a short description
// (cache hit or projection time). Throws fbsdf::Error / std::runtime_error.
std::shared_ptr<const fbsdf::Table> project_cached(const AnalyticSpec &spec,
                                                   const std::string &cache_dir,
                                                   std::string *what);

// A stack of layers, top to bottom, in the specs of `fbsdf make layered`
// (docs/layered.md), made by fbsdf::make_layered.
struct LayeredSpec {
    std::vector<std::string> layers;  // "dielectric eta=1.5 alpha=0.1", "lambert albedo=0.7"
    int nodes = 0, max_orders = 0;    // 0: automatic
    float tolerance = 0.0f;           // 0: make_layered's default
};

// Makes the stack's table (fbsdf::make_layered), or loads it from cache_dir,
// as project_cached does.
std::shared_ptr<const fbsdf::Table> layered_cached(const LayeredSpec &spec,
                                                   const std::string &cache_dir,
                                                   std::string *what);

// MINIPT_CACHE_DIR from the environment, else the folder configured at build
// time (build/examples/minipt/tables).
std::string default_cache_dir();

}  // namespace minipt
