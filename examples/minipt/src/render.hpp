// minipt: the path tracer (next-event estimation, MIS with the power
// heuristic, Russian roulette) and its multithreaded tile loop.
#pragma once

#include "image_io.hpp"
#include "scene.hpp"

#include <cstdint>

namespace minipt {

// Which estimators contribute light. Mis is the normal mode; the other two
// exist to check it (each alone is unbiased when every light can be hit and
// sampled, so all three must agree in expectation).
enum class Strategy { Mis, Bsdf, Light };

struct RenderOptions {
    int width = 640, height = 400, spp = 64;
    int threads = 0;  // 0: all hardware threads
    uint64_t seed = 1;
    int max_depth = 16;  // path vertices after the camera
    int rr_depth = 3;    // Russian roulette from this many bounces on
    float clamp = 0.0f;  // > 0: clamp each sample's radiance (biased, removes fireflies)
    Strategy strategy = Strategy::Mis;
    bool progress = true;       // progress bar with ETA on stderr
    bool keep_variance = false; // fill RenderResult::variance
};

struct RenderStats {
    double seconds = 0.0;
    uint64_t samples = 0, rays = 0;
    uint64_t nonfinite = 0;  // camera samples that came out NaN or Inf (stored as 0)
};

struct RenderResult {
    Image image;     // per-pixel mean
    Image variance;  // per-pixel variance of that mean (keep_variance only)
    RenderStats stats;
};

// Deterministic for a given seed: every pixel draws from its own random
// stream, so neither the thread count nor the tile order changes the result.
RenderResult render(const Scene &scene, const RenderOptions &opt);

// Radiance along one camera ray (exposed for tests); may be NaN or Inf if
// something upstream misbehaves, which render() counts.
Color trace_path(const Scene &scene, vec3 origin, vec3 dir, Rng &rng, const RenderOptions &opt,
                 uint64_t &rays);

}  // namespace minipt
