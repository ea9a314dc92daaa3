// minipt: the scene description file (docs/minipt.md) and the default scene.
#pragma once

#include "render.hpp"
#include "scene.hpp"

#include <string>

namespace minipt {

// What a scene file may set besides the scene itself; command-line flags win.
struct SceneSettings {
    RenderOptions render;  // width, height, spp, seed, max_depth, rr_depth, clamp, strategy
    float exposure = 1.0f; // PNG only
};

struct LoadOptions {
    std::string cache_dir;  // projected tables (empty: no cache)
    bool verbose = true;    // one line per material on stderr
    bool fourier = false;   // --sampler fourier: the tables' Fourier density (else their grids)
};

// Parses scene text; `name` is used in error messages ("file:line: ..."),
// relative paths are resolved against base_dir. Throws std::runtime_error.
void parse_scene(const std::string &text, const std::string &name, const std::string &base_dir,
                 const LoadOptions &lo, Scene &scene, SceneSettings &settings);
void load_scene_file(const std::string &path, const LoadOptions &lo, Scene &scene,
                     SceneSettings &settings);

// The scene rendered when no --scene is given, in the same format.
extern const char *const kDefaultScene;

}  // namespace minipt
