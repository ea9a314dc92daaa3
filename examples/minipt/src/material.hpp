// minipt: the two kinds of material, in the local shading frame of docs/api.md
// (z = normal, x = tangent, wi and wo both pointing away from the surface).
//
// wi points towards the previous path vertex (the camera side), wo towards the
// next one. Values are f(wi, wo) |wo.z| times the radiance scale of
// transmission (BSDF::radiance_scale), so a path's throughput is the product
// of the sample weights. A tagged struct rather than virtual calls: the path
// tracer's inner loop branches on `kind` once per query.
#pragma once

#include "common.hpp"

#include <fourierbsdf/fourierbsdf.hpp>

#include <memory>
#include <string>

namespace minipt {

struct MaterialEval {
    Color value{0.0f};  // f |wo.z| radiance_scale
    float pdf = 0.0f;   // density of sample() producing wo, per unit solid angle
};

struct MaterialSample {
    vec3 wo{0.0f};
    Color weight{0.0f};  // value / pdf
    float pdf = 0.0f;
    bool valid = false;
};

class Material {
public:
    // Built-in analytic Lambertian reflector (both sides, reflection only).
    static Material lambert(const Color &albedo);
    // A tabulated Fourier BSDF, queried through fbsdf::BSDF<float>, sampled
    // from the table's own grid (the library's default) or, with
    // Density::fourier, its two-step Fourier density.
    static Material fourier(std::shared_ptr<const fbsdf::Table> table, std::string source,
                            fbsdf::Density density = fbsdf::Density::grid);

    MaterialEval eval_pdf(const vec3 &wi, const vec3 &wo) const;
    MaterialSample sample(const vec3 &wi, float u1, float u2) const;

    // Opaque materials are shaded two-sided (the frame is flipped so that
    // wi.z > 0). Transmissive ones keep the outward normal: wi.z < 0 means the
    // path arrives from inside, where the table's lower hemisphere applies.
    bool transmissive() const { return transmissive_; }
    bool is_fourier() const { return kind_ == Kind::Fourier; }
    const fbsdf::Table *table() const { return table_.get(); }
    const std::string &description() const { return description_; }

private:
    enum class Kind { Lambert, Fourier };
    Kind kind_ = Kind::Lambert;
    Color albedo_{0.0f};
    std::shared_ptr<const fbsdf::Table> table_;
    fbsdf::Density density_ = fbsdf::Density::grid;
    bool transmissive_ = false;
    std::string description_;
};

// Does the table hold any non-zero transmission pair (mu_i, mu_o of the same
// sign in the table convention)?
bool table_transmits(const fbsdf::Table &table);

}  // namespace minipt
