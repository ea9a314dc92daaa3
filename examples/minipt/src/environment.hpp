// minipt: light arriving from infinitely far away, as an equirectangular RGB
// image (procedural skies are rasterised into one) or a constant.
//
// World y is up. Direction d maps to theta = acos(d.y), phi = atan2(d.z, d.x)
// minus the rotation; u = phi / 2 pi, v = theta / pi; row 0 is the zenith.
// Lookups are nearest-pixel, so eval and the piecewise-constant sampling
// density describe the same function (MIS needs both exact).
#pragma once

#include "common.hpp"
#include "distribution.hpp"

#include <string>
#include <vector>

namespace minipt {

struct SkyParams {
    Color zenith{0.22f, 0.36f, 0.70f}, horizon{0.85f, 0.90f, 1.0f}, ground{0.25f, 0.23f, 0.21f};
    vec3 sun_direction{0.5f, 0.6f, 0.4f};
    Color sun{1.0f, 0.92f, 0.8f};
    float sun_intensity = 400.0f;  // radiance of the disk, times `sun`
    float sun_radius_deg = 2.5f;
    float intensity = 1.0f;        // scales the whole sky
};

class Environment {
public:
    static Environment constant(const Color &c);
    static Environment sky(const SkyParams &p, int width = 512, int height = 256);
    static Environment image(int width, int height, std::vector<Color> pixels, float scale,
                             float rotation_deg);

    Color eval(const vec3 &d) const;
    // Unit direction towards the environment, its radiance and density per solid angle.
    vec3 sample(float u1, float u2, Color *value, float *pdf) const;
    float pdf(const vec3 &d) const;
    const std::string &description() const { return description_; }

private:
    void build();
    vec2 to_uv(const vec3 &d) const;
    int w_ = 1, h_ = 1;
    std::vector<Color> pix_;
    float rotation_ = 0.0f;  // radians
    bool constant_ = false;
    Distribution2D dist_;
    std::string description_;
};

}  // namespace minipt
