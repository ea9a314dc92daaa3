// minipt: triangle meshes, generated in code or read from Wavefront OBJ files.
#pragma once

#include "common.hpp"

#include <functional>
#include <string>
#include <vector>

namespace minipt {

struct Mesh {
    std::vector<vec3> positions;
    std::vector<vec3> normals;   // per vertex, optional (shading normals)
    std::vector<vec3> tangents;  // per vertex, optional (anisotropic materials)
    std::vector<glm::uvec3> triangles;
    std::vector<int> tri_material;  // per triangle, optional: scene material index, -1 = default

    void transform(const glm::mat4 &m);  // positions by m, normals by its inverse transpose
};

// A rectangle centred on `center` spanned by +-u and +-v (normal along u x v),
// cut into divisions x divisions cells; with both materials >= 0 the cells
// alternate between them like a checkerboard. Tangent along u.
Mesh make_quad(const vec3 &center, const vec3 &u, const vec3 &v, int divisions = 1,
               int material_a = -1, int material_b = -1);

// A torus around `axis` through `center`; tangents follow the major circle.
Mesh make_torus(const vec3 &center, const vec3 &axis, float major_radius, float minor_radius,
                int nu = 128, int nv = 64);

// Wavefront OBJ: v, vt, vn, f (polygons, fan-triangulated, negative indices),
// usemtl (names mapped by `material_of`, -1 keeps the shape's material).
// Tangents follow the texture u direction where there are texture coordinates.
// Throws std::runtime_error naming the file, the line and what was expected.
Mesh load_obj(const std::string &path, const std::function<int(const std::string &)> &material_of);

}  // namespace minipt
