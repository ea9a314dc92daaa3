#include "environment.hpp"

#include <cstdio>

namespace minipt {

Environment Environment::constant(const Color &c) {
    Environment e;
    e.constant_ = true;
    e.pix_.assign(1, c);
    char buf[96];
    std::snprintf(buf, sizeof buf, "constant (%.3g, %.3g, %.3g)", c.r, c.g, c.b);
    e.description_ = buf;
    return e;
}

Environment Environment::sky(const SkyParams &p, int width, int height) {
    Environment e;
    e.w_ = width;
    e.h_ = height;
    e.pix_.resize(size_t(width) * size_t(height));
    const vec3 sun = glm::normalize(p.sun_direction);
    const float cos_sun = std::cos(p.sun_radius_deg * kPi / 180.0f);
    // Supersample each pixel 4x4 so the sun disk's edge is antialiased in the map.
    const int ss = 4;
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) {
            Color acc(0.0f);
            for (int sy = 0; sy < ss; ++sy)
                for (int sx = 0; sx < ss; ++sx) {
                    const float theta = kPi * (float(y) + (float(sy) + 0.5f) / ss) / float(height);
                    const float phi =
                        2.0f * kPi * (float(x) + (float(sx) + 0.5f) / ss) / float(width);
                    const vec3 d(std::sin(theta) * std::cos(phi), std::cos(theta),
                                 std::sin(theta) * std::sin(phi));
                    Color c;
                    if (d.y >= 0.0f) {
                        // Brighter towards the horizon, and a glow around the sun.
                        const float t = std::pow(1.0f - d.y, 3.0f);
                        c = p.zenith * (1.0f - t) + p.horizon * t;
                        const float cs = std::max(0.0f, glm::dot(d, sun));
                        c += p.sun * (0.6f * std::pow(cs, 32.0f) + 0.15f * std::pow(cs, 4.0f));
                    } else {
                        const float t = std::min(1.0f, -d.y * 8.0f);
                        c = p.horizon * 0.6f * (1.0f - t) + p.ground * t;
                    }
                    if (glm::dot(d, sun) >= cos_sun)
                        c += p.sun * p.sun_intensity;
                    acc += c;
                }
            e.pix_[size_t(y) * size_t(width) + size_t(x)] = acc * (p.intensity / float(ss * ss));
        }
    e.build();
    char buf[160];
    std::snprintf(buf, sizeof buf, "procedural sky %dx%d, sun (%.2f, %.2f, %.2f)", width, height,
                  sun.x, sun.y, sun.z);
    e.description_ = buf;
    return e;
}

Environment Environment::image(int width, int height, std::vector<Color> pixels, float scale,
                               float rotation_deg) {
    Environment e;
    e.w_ = width;
    e.h_ = height;
    e.pix_ = std::move(pixels);
    for (Color &c : e.pix_) {
        c *= scale;
        if (!is_finite(c))
            c = Color(0.0f);  // never pass NaN / Inf from a file on
        c = glm::max(c, Color(0.0f));
    }
    e.rotation_ = rotation_deg * kPi / 180.0f;
    e.build();
    char buf[96];
    std::snprintf(buf, sizeof buf, "environment map %dx%d", width, height);
    e.description_ = buf;
    return e;
}

void Environment::build() {
    // Sampling weight: luminance times sin(theta), the Jacobian of the
    // equirectangular map; a floor keeps every direction reachable.
    std::vector<float> w(pix_.size());
    for (int y = 0; y < h_; ++y) {
        const float s = std::sin(kPi * (float(y) + 0.5f) / float(h_));
        for (int x = 0; x < w_; ++x) {
            const size_t k = size_t(y) * size_t(w_) + size_t(x);
            w[k] = (max_component(pix_[k]) + 1e-4f) * s;
        }
    }
    dist_ = Distribution2D(w, w_, h_);
}

vec2 Environment::to_uv(const vec3 &d) const {
    const float theta = std::acos(std::clamp(d.y, -1.0f, 1.0f));
    float phi = std::atan2(d.z, d.x) - rotation_;
    phi -= 2.0f * kPi * std::floor(phi / (2.0f * kPi));
    return {std::min(phi / (2.0f * kPi), 0.99999994f), std::min(theta / kPi, 0.99999994f)};
}

Color Environment::eval(const vec3 &d) const {
    if (constant_)
        return pix_[0];
    const vec2 uv = to_uv(d);
    const int x = std::min(w_ - 1, int(uv.x * float(w_)));
    const int y = std::min(h_ - 1, int(uv.y * float(h_)));
    return pix_[size_t(y) * size_t(w_) + size_t(x)];
}

vec3 Environment::sample(float u1, float u2, Color *value, float *pdf) const {
    if (constant_) {
        const vec3 d = sample_uniform_sphere(u1, u2);
        *value = pix_[0];
        *pdf = 1.0f / (4.0f * kPi);
        return d;
    }
    float u, v, pdf_uv;
    dist_.sample(u2, u1, &u, &v, &pdf_uv);
    const float theta = v * kPi, phi = u * 2.0f * kPi + rotation_;
    const float st = std::sin(theta);
    const vec3 d(st * std::cos(phi), std::cos(theta), st * std::sin(phi));
    // Per solid angle: dA(u, v) = 2 pi^2 sin(theta) du dv.
    *pdf = st > 0.0f ? pdf_uv / (2.0f * kPi * kPi * st) : 0.0f;
    *value = eval(d);
    return d;
}

float Environment::pdf(const vec3 &d) const {
    if (constant_)
        return 1.0f / (4.0f * kPi);
    const vec2 uv = to_uv(d);
    const float st = std::sqrt(std::max(0.0f, 1.0f - d.y * d.y));
    return st > 0.0f ? dist_.pdf(uv.x, uv.y) / (2.0f * kPi * kPi * st) : 0.0f;
}

}  // namespace minipt
