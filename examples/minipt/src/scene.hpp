// minipt: the scene (shapes, materials, lights, camera) and its Embree 3 BVH.
#pragma once

#include "common.hpp"
#include "distribution.hpp"
#include "environment.hpp"
#include "material.hpp"
#include "mesh.hpp"

#include <embree3/rtcore.h>

#include <map>
#include <optional>
#include <string>
#include <vector>

namespace minipt {

struct Camera {
    vec3 position{0.0f, 1.0f, 5.0f}, target{0.0f}, up{0.0f, 1.0f, 0.0f};
    float fov_deg = 40.0f;  // vertical field of view

    // Unit direction of the ray through film position (fx, fy) in [0, 1)^2, y down.
    vec3 direction(float fx, float fy, float aspect) const;
};

struct Shape {
    enum class Kind { Sphere, Mesh };
    Kind kind = Kind::Mesh;
    std::string name;
    int material = -1;  // -1: black (an emitter's back, for instance)
    int light = -1;     // index into Scene::area_lights() if it emits
    vec3 center{0.0f};  // sphere
    float radius = 1.0f;
    vec3 axis{0.0f, 1.0f, 0.0f};  // sphere tangent = axis x normal (circles of latitude)
    Mesh mesh;
    vec3 tangent_hint{1.0f, 0.0f, 0.0f};  // meshes without tangents
};

// Every triangle of a mesh emits `radiance` on the side its winding faces
// (counter-clockwise seen from the front), or on both sides.
struct AreaLight {
    int shape = -1;
    Color radiance{0.0f};
    bool two_sided = false;
    Distribution1D triangles;  // by area
    float area = 0.0f;
};

struct Hit {
    float t = kInf;
    vec3 p{0.0f};
    vec3 ng{0.0f, 0.0f, 1.0f};  // geometric normal: outward for spheres, winding for meshes
    vec3 ns{0.0f, 0.0f, 1.0f};  // shading normal, same side as ng
    vec3 tangent{1.0f, 0.0f, 0.0f};
    int shape = -1, material = -1, light = -1;
};

struct LightSample {
    vec3 dir{0.0f};      // unit, from the shading point towards the light
    float dist = kInf;   // to the sampled point; kInf for the environment
    Color radiance{0.0f};
    float pdf = 0.0f;    // per solid angle, including the selection probability
};

class Scene {
public:
    Scene();
    ~Scene();
    Scene(const Scene &) = delete;
    Scene &operator=(const Scene &) = delete;

    int add_material(const std::string &name, Material m);  // replaces one of the same name
    int find_material(const std::string &name) const;        // -1 if unknown
    int add_shape(Shape s);
    void add_area_light(int shape, const Color &radiance, bool two_sided);
    void set_environment(Environment env) { env_ = std::move(env); }
    void commit();  // builds the Embree scene and the light tables

    bool intersect(const vec3 &o, const vec3 &d, float tmax, Hit *hit) const;
    bool occluded(const vec3 &o, const vec3 &d, float tmax) const;

    bool has_lights() const { return env_.has_value() || !area_lights_.empty(); }
    LightSample sample_light(const vec3 &p, float u0, float u1, float u2) const;
    // Densities of sample_light (solid angle, with selection) for a direction
    // that escaped, and for one that hit `light` at distance dist, cosine cos_l.
    float env_pdf(const vec3 &d) const;
    float area_light_pdf(int light, float dist, float cos_l) const;
    Color env_radiance(const vec3 &d) const { return env_ ? env_->eval(d) : Color(0.0f); }
    // Emitted radiance towards direction `to_viewer` (unit) at a hit of light `light`.
    Color emitted(const Hit &h, const vec3 &to_viewer) const;

    const Material *material(int i) const { return i >= 0 ? &materials_[size_t(i)] : nullptr; }
    const std::vector<Material> &materials() const { return materials_; }
    const std::vector<std::string> &material_names() const { return material_names_; }
    const std::vector<Shape> &shapes() const { return shapes_; }
    const std::vector<AreaLight> &area_lights() const { return area_lights_; }
    const std::optional<Environment> &environment() const { return env_; }
    size_t triangle_count() const;
    float ray_epsilon() const { return epsilon_; }

    Camera camera;

private:
    RTCDevice device_ = nullptr;
    RTCScene rtc_ = nullptr;
    std::vector<unsigned> shape_of_geometry_;
    std::vector<Material> materials_;
    std::vector<std::string> material_names_;
    std::map<std::string, int> material_index_;
    std::vector<Shape> shapes_;
    std::vector<AreaLight> area_lights_;
    std::optional<Environment> env_;
    Distribution1D light_select_;  // area lights by power
    float env_select_ = 0.0f;      // probability of picking the environment
    float epsilon_ = 1e-4f;
};

// Origin for a ray leaving surface point p towards d: pushed off the surface
// along ng to d's side, so the ray does not hit the surface it starts on.
inline vec3 offset_origin(const vec3 &p, const vec3 &ng, const vec3 &d, float eps) {
    return p + ng * (glm::dot(d, ng) >= 0.0f ? eps : -eps);
}

}  // namespace minipt
