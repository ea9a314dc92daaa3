#include "mesh.hpp"

#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <tuple>

namespace minipt {

void Mesh::transform(const glm::mat4 &m) {
    const glm::mat3 nm = glm::transpose(glm::inverse(glm::mat3(m)));
    for (vec3 &p : positions) p = vec3(m * glm::vec4(p, 1.0f));
    for (vec3 &n : normals) n = glm::normalize(nm * n);
    for (vec3 &t : tangents) t = glm::mat3(m) * t;
}

Mesh make_quad(const vec3 &center, const vec3 &u, const vec3 &v, int divisions, int material_a,
               int material_b) {
    Mesh m;
    const int n = std::max(1, divisions);
    const vec3 normal = glm::normalize(glm::cross(u, v)), tangent = glm::normalize(u);
    for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i) {
            const float a = 2.0f * float(i) / float(n) - 1.0f;
            const float b = 2.0f * float(j) / float(n) - 1.0f;
            m.positions.push_back(center + a * u + b * v);
            m.normals.push_back(normal);
            m.tangents.push_back(tangent);
        }
    const bool checker = material_a >= 0 && material_b >= 0;
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const unsigned v00 = unsigned(j * (n + 1) + i), v10 = v00 + 1,
                           v01 = v00 + unsigned(n + 1), v11 = v01 + 1;
            m.triangles.push_back({v00, v10, v11});
            m.triangles.push_back({v00, v11, v01});
            if (checker) {
                const int mat = (i + j) % 2 == 0 ? material_a : material_b;
                m.tri_material.push_back(mat);
                m.tri_material.push_back(mat);
            }
        }
    return m;
}

Mesh make_torus(const vec3 &center, const vec3 &axis, float major_radius, float minor_radius,
                int nu, int nv) {
    Mesh m;
    const vec3 a = glm::normalize(axis);
    const vec3 helper = std::abs(a.x) < 0.9f ? vec3(1, 0, 0) : vec3(0, 1, 0);
    const vec3 e1 = glm::normalize(glm::cross(a, helper)), e2 = glm::cross(a, e1);
    for (int i = 0; i < nu; ++i) {
        const float phi = 2.0f * kPi * float(i) / float(nu);
        const vec3 radial = std::cos(phi) * e1 + std::sin(phi) * e2;
        const vec3 along = -std::sin(phi) * e1 + std::cos(phi) * e2;
        for (int j = 0; j < nv; ++j) {
            const float theta = 2.0f * kPi * float(j) / float(nv);
            const vec3 n = std::cos(theta) * radial + std::sin(theta) * a;
            m.positions.push_back(center + major_radius * radial + minor_radius * n);
            m.normals.push_back(n);
            m.tangents.push_back(along);
        }
    }
    for (int i = 0; i < nu; ++i)
        for (int j = 0; j < nv; ++j) {
            const unsigned i1 = unsigned((i + 1) % nu), j1 = unsigned((j + 1) % nv);
            const unsigned v00 = unsigned(i * nv + j), v10 = i1 * unsigned(nv) + unsigned(j),
                           v01 = unsigned(i * nv) + j1, v11 = i1 * unsigned(nv) + j1;
            m.triangles.push_back({v00, v10, v11});
            m.triangles.push_back({v00, v11, v01});
        }
    return m;
}

Mesh load_obj(const std::string &path,
              const std::function<int(const std::string &)> &material_of) {
    std::ifstream in(path);
    if (!in)
        throw std::runtime_error(path + ": cannot open OBJ file");
    std::vector<vec3> v, vn;
    std::vector<vec2> vt;
    Mesh m;
    std::vector<vec2> uv_of_vertex;
    std::map<std::tuple<int, int, int>, unsigned> vertex_of;
    int material = -1;
    bool any_material = false;
    std::string line;
    int line_no = 0;
    auto fail = [&](const std::string &msg) {
        return std::runtime_error(path + ":" + std::to_string(line_no) + ": " + msg);
    };
    auto read_floats = [&](std::istringstream &ss, float *out, int count, const char *what) {
        for (int k = 0; k < count; ++k)
            if (!(ss >> out[k]) || !std::isfinite(out[k]))
                throw fail(std::string("expected ") + std::to_string(count) +
                           " finite numbers after '" + what + "'");
    };
    // Resolves an index of the OBJ (1-based, or negative: relative to the end).
    auto resolve = [&](long idx, size_t count, const char *what) -> int {
        const long r = idx < 0 ? long(count) + idx : idx - 1;
        if (idx == 0 || r < 0 || r >= long(count))
            throw fail(std::string(what) + " index " + std::to_string(idx) + " out of range (" +
                       std::to_string(count) + " defined so far)");
        return int(r);
    };
    while (std::getline(in, line)) {
        ++line_no;
        std::istringstream ss(line);
        std::string tag;
        if (!(ss >> tag) || tag[0] == '#')
            continue;
        float f[3];
        if (tag == "v") {
            read_floats(ss, f, 3, "v");
            v.emplace_back(f[0], f[1], f[2]);
        } else if (tag == "vn") {
            read_floats(ss, f, 3, "vn");
            vn.emplace_back(f[0], f[1], f[2]);
        } else if (tag == "vt") {
            read_floats(ss, f, 2, "vt");
            vt.emplace_back(f[0], f[1]);
        } else if (tag == "usemtl") {
            std::string name;
            ss >> name;
            material = material_of ? material_of(name) : -1;
            any_material = any_material || material >= 0;
        } else if (tag == "f") {
            std::vector<unsigned> corners;
            std::string tok;
            while (ss >> tok) {
                long idx[3] = {0, 0, 0};
                int field = 0;
                size_t pos = 0;
                while (field < 3 && pos <= tok.size()) {
                    size_t slash = tok.find('/', pos);
                    const std::string part =
                        tok.substr(pos, slash == std::string::npos ? slash : slash - pos);
                    if (!part.empty()) {
                        try {
                            size_t used = 0;
                            idx[field] = std::stol(part, &used);
                            if (used != part.size())
                                throw std::invalid_argument(part);
                        } catch (const std::exception &) {
                            throw fail("bad face corner '" + tok +
                                       "' (expected v, v/vt, v//vn or v/vt/vn)");
                        }
                    }
                    ++field;
                    if (slash == std::string::npos)
                        break;
                    pos = slash + 1;
                }
                const int iv = resolve(idx[0], v.size(), "vertex");
                const int it = idx[1] ? resolve(idx[1], vt.size(), "texture coordinate") : -1;
                const int in_ = idx[2] ? resolve(idx[2], vn.size(), "normal") : -1;
                const auto key = std::make_tuple(iv, it, in_);
                auto found = vertex_of.find(key);
                if (found == vertex_of.end()) {
                    found = vertex_of.emplace(key, unsigned(m.positions.size())).first;
                    m.positions.push_back(v[size_t(iv)]);
                    m.normals.push_back(in_ >= 0 ? glm::normalize(vn[size_t(in_)]) : vec3(0.0f));
                    uv_of_vertex.push_back(it >= 0 ? vt[size_t(it)] : vec2(0.0f));
                }
                corners.push_back(found->second);
            }
            if (corners.size() < 3)
                throw fail("face with fewer than 3 corners");
            for (size_t k = 1; k + 1 < corners.size(); ++k) {
                m.triangles.push_back({corners[0], corners[k], corners[k + 1]});
                m.tri_material.push_back(material);
            }
        }
        // Other statements (o, g, s, mtllib, l, p) do not change the geometry: ignored.
    }
    if (m.triangles.empty())
        throw std::runtime_error(path + ": no faces");
    if (!any_material)
        m.tri_material.clear();
    // Vertices without a normal get the area-weighted face normals.
    std::vector<vec3> face_sum(m.positions.size(), vec3(0.0f));
    std::vector<vec3> tan_sum(m.positions.size(), vec3(0.0f));
    bool any_tangent = false;
    for (const glm::uvec3 &t : m.triangles) {
        const vec3 p0 = m.positions[t.x], e1 = m.positions[t.y] - p0, e2 = m.positions[t.z] - p0;
        const vec3 ng = glm::cross(e1, e2);
        const vec2 uv0 = uv_of_vertex[t.x];
        const vec2 d1 = uv_of_vertex[t.y] - uv0, d2 = uv_of_vertex[t.z] - uv0;
        const float det = d1.x * d2.y - d1.y * d2.x;
        vec3 dpdu(0.0f);
        if (std::abs(det) > 1e-12f) {
            dpdu = (d2.y * e1 - d1.y * e2) / det;
            any_tangent = true;
        }
        for (int c = 0; c < 3; ++c) {
            face_sum[t[c]] += ng;
            tan_sum[t[c]] += dpdu;
        }
    }
    for (size_t k = 0; k < m.positions.size(); ++k) {
        if (glm::dot(m.normals[k], m.normals[k]) == 0.0f) {
            const float len = glm::length(face_sum[k]);
            m.normals[k] = len > 0.0f ? face_sum[k] / len : vec3(0, 0, 1);
        }
    }
    if (any_tangent)
        m.tangents = tan_sum;
    return m;
}

}  // namespace minipt
