// minipt: vectors, colour, shading frames, random numbers and sampling helpers.
#pragma once

#include <glm/glm.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace minipt {

using vec2 = glm::vec2;
using vec3 = glm::vec3;
using Color = glm::vec3;  // linear RGB, Rec. 709 primaries

constexpr float kPi = 3.14159265358979323846f;
constexpr float kInvPi = 1.0f / kPi;
constexpr float kInf = 1e30f;

inline float luminance(const Color &c) { return 0.2126f * c.r + 0.7152f * c.g + 0.0722f * c.b; }
inline float max_component(const Color &c) { return std::max(c.r, std::max(c.g, c.b)); }
inline bool is_black(const Color &c) { return c.r <= 0.0f && c.g <= 0.0f && c.b <= 0.0f; }
inline bool is_finite(const Color &c) {
    return std::isfinite(c.r) && std::isfinite(c.g) && std::isfinite(c.b);
}

// Orthonormal frame: t = tangent (local x), b = bitangent (local y), n = normal (local z),
// the local frame of docs/api.md.
struct Frame {
    vec3 t{1, 0, 0}, b{0, 1, 0}, n{0, 0, 1};

    vec3 to_local(const vec3 &v) const { return {glm::dot(v, t), glm::dot(v, b), glm::dot(v, n)}; }
    vec3 to_world(const vec3 &v) const { return t * v.x + b * v.y + n * v.z; }

    // Frame around the unit normal n with the tangent made orthogonal to n
    // (Gram-Schmidt). Where the tangent is zero or parallel to n, any tangent
    // (the branchless basis of Duff et al. 2017, JCGT 6(1)).
    static Frame from_normal_tangent(const vec3 &n, const vec3 &tangent) {
        Frame f;
        f.n = n;
        vec3 t = tangent - n * glm::dot(n, tangent);
        const float len2 = glm::dot(t, t);
        if (len2 > 1e-12f) {
            t /= std::sqrt(len2);
        } else {
            const float sign = std::copysign(1.0f, n.z);
            const float a = -1.0f / (sign + n.z);
            const float b = n.x * n.y * a;
            t = vec3(1.0f + sign * n.x * n.x * a, sign * b, -sign * n.x);
        }
        f.t = t;
        f.b = glm::cross(n, t);
        return f;
    }
    Frame flipped() const { return {t, -b, -n}; }  // stays right-handed
};

// splitmix64 finaliser: decorrelates seeds derived from (seed, pixel).
inline uint64_t mix64(uint64_t x) {
    x += 0x9E3779B97F4A7C15ull;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
}

// PCG32 (O'Neill 2014, XSH-RR output), one stream per pixel.
class Rng {
public:
    explicit Rng(uint64_t seed = 0, uint64_t stream = 0) : state_(0), inc_((stream << 1u) | 1u) {
        next_u32();
        state_ += seed;
        next_u32();
    }
    uint32_t next_u32() {
        const uint64_t old = state_;
        state_ = old * 6364136223846793005ull + inc_;
        const uint32_t xorshifted = uint32_t(((old >> 18u) ^ old) >> 27u);
        const uint32_t rot = uint32_t(old >> 59u);
        return (xorshifted >> rot) | (xorshifted << ((32u - rot) & 31u));
    }
    // Uniform in [0, 1): 24 random bits, never 1.
    float next() { return float(next_u32() >> 8) * (1.0f / 16777216.0f); }

private:
    uint64_t state_, inc_;
};

inline vec3 sample_uniform_sphere(float u1, float u2) {
    const float z = 1.0f - 2.0f * u1;
    const float r = std::sqrt(std::max(0.0f, 1.0f - z * z));
    const float phi = 2.0f * kPi * u2;
    return {r * std::cos(phi), r * std::sin(phi), z};
}

// Cosine-weighted upper hemisphere (Malley's method), density z / pi.
inline vec3 sample_cosine_hemisphere(float u1, float u2) {
    const float r = std::sqrt(u1);
    const float phi = 2.0f * kPi * u2;
    return {r * std::cos(phi), r * std::sin(phi), std::sqrt(std::max(0.0f, 1.0f - u1))};
}

// Uniform point on a triangle: barycentrics (b1, b2) of v1, v2.
inline vec2 sample_triangle(float u1, float u2) {
    const float s = std::sqrt(u1);
    return {1.0f - s, u2 * s};
}

// Veach's power heuristic with beta = 2 (thesis, eq. 9.13).
inline float power_heuristic(float pdf_a, float pdf_b) {
    const float a = pdf_a * pdf_a, b = pdf_b * pdf_b;
    return a + b > 0.0f ? a / (a + b) : 0.0f;
}

}  // namespace minipt
