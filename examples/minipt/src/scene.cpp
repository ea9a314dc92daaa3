#include "scene.hpp"

#include <cstdio>
#include <stdexcept>

namespace minipt {

vec3 Camera::direction(float fx, float fy, float aspect) const {
    const vec3 w = glm::normalize(target - position);
    const vec3 u = glm::normalize(glm::cross(w, up)), v = glm::cross(u, w);
    const float h = std::tan(0.5f * fov_deg * kPi / 180.0f);
    return glm::normalize(w + u * ((2.0f * fx - 1.0f) * h * aspect) + v * ((1.0f - 2.0f * fy) * h));
}

namespace {
void embree_error(void *, RTCError code, const char *msg) {
    std::fprintf(stderr, "minipt: Embree error %d: %s\n", int(code), msg ? msg : "");
}
}  // namespace

Scene::Scene() {
    device_ = rtcNewDevice(nullptr);
    if (!device_)
        throw std::runtime_error("cannot create the Embree device (error " +
                                 std::to_string(int(rtcGetDeviceError(nullptr))) + ")");
    rtcSetDeviceErrorFunction(device_, embree_error, nullptr);
    rtc_ = rtcNewScene(device_);
}

Scene::~Scene() {
    if (rtc_)
        rtcReleaseScene(rtc_);
    if (device_)
        rtcReleaseDevice(device_);
}

int Scene::add_material(const std::string &name, Material m) {
    auto it = material_index_.find(name);
    if (it != material_index_.end()) {
        materials_[size_t(it->second)] = std::move(m);
        return it->second;
    }
    materials_.push_back(std::move(m));
    material_names_.push_back(name);
    const int id = int(materials_.size()) - 1;
    material_index_[name] = id;
    return id;
}

int Scene::find_material(const std::string &name) const {
    auto it = material_index_.find(name);
    return it == material_index_.end() ? -1 : it->second;
}

int Scene::add_shape(Shape s) {
    shapes_.push_back(std::move(s));
    return int(shapes_.size()) - 1;
}

void Scene::add_area_light(int shape, const Color &radiance, bool two_sided) {
    Shape &s = shapes_.at(size_t(shape));
    if (s.kind != Shape::Kind::Mesh)
        throw std::runtime_error("area light '" + s.name + "': only meshes can emit");
    AreaLight l;
    l.shape = shape;
    l.radiance = radiance;
    l.two_sided = two_sided;
    std::vector<float> areas;
    for (const glm::uvec3 &t : s.mesh.triangles) {
        const vec3 &a = s.mesh.positions[t.x], &b = s.mesh.positions[t.y],
                   &c = s.mesh.positions[t.z];
        areas.push_back(0.5f * glm::length(glm::cross(b - a, c - a)));
        l.area += areas.back();
    }
    l.triangles = Distribution1D(std::move(areas));
    s.light = int(area_lights_.size());
    area_lights_.push_back(std::move(l));
}

size_t Scene::triangle_count() const {
    size_t n = 0;
    for (const Shape &s : shapes_) n += s.mesh.triangles.size();
    return n;
}

void Scene::commit() {
    for (size_t k = 0; k < shapes_.size(); ++k) {
        const Shape &s = shapes_[k];
        RTCGeometry g;
        if (s.kind == Shape::Kind::Sphere) {
            g = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_SPHERE_POINT);
            auto *vb = static_cast<float *>(rtcSetNewGeometryBuffer(
                g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4, 4 * sizeof(float), 1));
            vb[0] = s.center.x;
            vb[1] = s.center.y;
            vb[2] = s.center.z;
            vb[3] = s.radius;
        } else {
            g = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
            auto *vb = static_cast<float *>(
                rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                        3 * sizeof(float), s.mesh.positions.size()));
            for (size_t i = 0; i < s.mesh.positions.size(); ++i)
                for (int c = 0; c < 3; ++c) vb[3 * i + size_t(c)] = s.mesh.positions[i][c];
            auto *ib = static_cast<unsigned *>(
                rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                        3 * sizeof(unsigned), s.mesh.triangles.size()));
            for (size_t i = 0; i < s.mesh.triangles.size(); ++i)
                for (int c = 0; c < 3; ++c) ib[3 * i + size_t(c)] = s.mesh.triangles[i][c];
        }
        rtcCommitGeometry(g);
        const unsigned id = rtcAttachGeometry(rtc_, g);
        rtcReleaseGeometry(g);
        if (shape_of_geometry_.size() <= id)
            shape_of_geometry_.resize(id + 1, ~0u);
        shape_of_geometry_[id] = unsigned(k);
    }
    rtcSetSceneBuildQuality(rtc_, RTC_BUILD_QUALITY_HIGH);
    rtcCommitScene(rtc_);
    RTCBounds b;
    rtcGetSceneBounds(rtc_, &b);
    float extent = 1.0f;
    for (float v : {b.lower_x, b.lower_y, b.lower_z, b.upper_x, b.upper_y, b.upper_z})
        if (std::isfinite(v))
            extent = std::max(extent, std::abs(v));
    epsilon_ = 2e-5f * extent;

    std::vector<float> power;
    for (const AreaLight &l : area_lights_)
        power.push_back(luminance(l.radiance) * l.area * (l.two_sided ? 2.0f : 1.0f) + 1e-12f);
    light_select_ = Distribution1D(std::move(power));
    env_select_ = env_ ? (area_lights_.empty() ? 1.0f : 0.5f) : 0.0f;
}

bool Scene::intersect(const vec3 &o, const vec3 &d, float tmax, Hit *hit) const {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRayHit rh;
    rh.ray.org_x = o.x;
    rh.ray.org_y = o.y;
    rh.ray.org_z = o.z;
    rh.ray.tnear = 0.0f;
    rh.ray.dir_x = d.x;
    rh.ray.dir_y = d.y;
    rh.ray.dir_z = d.z;
    rh.ray.time = 0.0f;
    rh.ray.tfar = tmax;
    rh.ray.mask = ~0u;
    rh.ray.id = 0;
    rh.ray.flags = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(rtc_, &ctx, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID)
        return false;
    const unsigned si = shape_of_geometry_[rh.hit.geomID];
    const Shape &s = shapes_[si];
    Hit &h = *hit;
    h.t = rh.ray.tfar;
    h.shape = int(si);
    h.material = s.material;
    h.light = s.light;
    if (s.kind == Shape::Kind::Sphere) {
        // Re-project onto the sphere: fewer self-intersections than o + t d.
        const vec3 n = glm::normalize(o + d * h.t - s.center);
        h.p = s.center + n * s.radius;
        h.ng = h.ns = n;
        h.tangent = glm::cross(s.axis, n);
        return true;
    }
    const glm::uvec3 tri = s.mesh.triangles[rh.hit.primID];
    const float b1 = rh.hit.u, b2 = rh.hit.v, b0 = 1.0f - b1 - b2;
    const vec3 &p0 = s.mesh.positions[tri.x], &p1 = s.mesh.positions[tri.y],
               &p2 = s.mesh.positions[tri.z];
    h.p = b0 * p0 + b1 * p1 + b2 * p2;
    h.ng = glm::normalize(glm::cross(p1 - p0, p2 - p0));
    h.ns = h.ng;
    if (!s.mesh.normals.empty()) {
        const vec3 n = b0 * s.mesh.normals[tri.x] + b1 * s.mesh.normals[tri.y] +
                       b2 * s.mesh.normals[tri.z];
        const float len = glm::length(n);
        if (len > 0.0f)
            h.ns = glm::dot(n, h.ng) >= 0.0f ? n / len : -n / len;
    }
    h.tangent = s.mesh.tangents.empty()
                    ? s.tangent_hint
                    : b0 * s.mesh.tangents[tri.x] + b1 * s.mesh.tangents[tri.y] +
                          b2 * s.mesh.tangents[tri.z];
    if (!s.mesh.tri_material.empty() && s.mesh.tri_material[rh.hit.primID] >= 0)
        h.material = s.mesh.tri_material[rh.hit.primID];
    return true;
}

bool Scene::occluded(const vec3 &o, const vec3 &d, float tmax) const {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRay r;
    r.org_x = o.x;
    r.org_y = o.y;
    r.org_z = o.z;
    r.tnear = 0.0f;
    r.dir_x = d.x;
    r.dir_y = d.y;
    r.dir_z = d.z;
    r.time = 0.0f;
    r.tfar = tmax;
    r.mask = ~0u;
    r.id = 0;
    r.flags = 0;
    rtcOccluded1(rtc_, &ctx, &r);
    return r.tfar < 0.0f;  // Embree sets tfar to -inf on a hit
}

LightSample Scene::sample_light(const vec3 &p, float u0, float u1, float u2) const {
    LightSample ls;
    if (env_ && (area_lights_.empty() || u0 < env_select_)) {
        ls.dir = env_->sample(u1, u2, &ls.radiance, &ls.pdf);
        ls.pdf *= env_select_;
        ls.dist = kInf;
        return ls;
    }
    if (area_lights_.empty())
        return ls;
    if (env_)
        u0 = std::min((u0 - env_select_) / (1.0f - env_select_), 0.99999994f);
    float u1r;
    const size_t li = light_select_.sample_discrete(u0, nullptr);
    const AreaLight &l = area_lights_[li];
    const Mesh &m = shapes_[size_t(l.shape)].mesh;
    const size_t ti = l.triangles.sample_discrete(u1, nullptr, &u1r);
    const glm::uvec3 t = m.triangles[ti];
    const vec2 b = sample_triangle(u1r, u2);
    const vec3 &p0 = m.positions[t.x], &p1 = m.positions[t.y], &p2 = m.positions[t.z];
    const vec3 q = (1.0f - b.x - b.y) * p0 + b.x * p1 + b.y * p2;
    const vec3 ng = glm::normalize(glm::cross(p1 - p0, p2 - p0));
    vec3 to = q - p;
    const float d2 = glm::dot(to, to);
    if (!(d2 > 0.0f))
        return ls;
    const float dist = std::sqrt(d2);
    to /= dist;
    const float cos_l = -glm::dot(ng, to);
    if (!(l.two_sided ? cos_l != 0.0f : cos_l > 0.0f))
        return ls;
    ls.dir = to;
    ls.dist = dist;
    ls.radiance = l.radiance;
    ls.pdf = area_light_pdf(int(li), dist, cos_l);
    return ls;
}

float Scene::env_pdf(const vec3 &d) const { return env_ ? env_select_ * env_->pdf(d) : 0.0f; }

float Scene::area_light_pdf(int light, float dist, float cos_l) const {
    const AreaLight &l = area_lights_[size_t(light)];
    if (!(l.area > 0.0f) || cos_l == 0.0f)
        return 0.0f;
    return (1.0f - env_select_) * light_select_.pmf(size_t(light)) * dist * dist /
           (l.area * std::abs(cos_l));
}

Color Scene::emitted(const Hit &h, const vec3 &to_viewer) const {
    if (h.light < 0)
        return Color(0.0f);
    const AreaLight &l = area_lights_[size_t(h.light)];
    return l.two_sided || glm::dot(h.ng, to_viewer) > 0.0f ? l.radiance : Color(0.0f);
}

}  // namespace minipt
