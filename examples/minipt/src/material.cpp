#include "material.hpp"

#include <cstdio>
#include <vector>

namespace minipt {

Material Material::lambert(const Color &albedo) {
    Material m;
    m.kind_ = Kind::Lambert;
    m.albedo_ = albedo;
    char buf[128];
    std::snprintf(buf, sizeof buf, "analytic Lambert, albedo (%.3g, %.3g, %.3g)", albedo.r,
                  albedo.g, albedo.b);
    m.description_ = buf;
    return m;
}

Material Material::fourier(std::shared_ptr<const fbsdf::Table> table, std::string source,
                           fbsdf::Density density) {
    Material m;
    m.kind_ = Kind::Fourier;
    m.transmissive_ = table_transmits(*table);
    m.table_ = std::move(table);
    m.density_ = density;
    if (fbsdf::BSDF<float>(*m.table_, density).density() == fbsdf::Density::fourier)
        source += ", Fourier density";
    char buf[160];
    std::snprintf(buf, sizeof buf, " (%s, %s, %d nodes, orders %d/%d)",
                  m.transmissive_ ? "transmissive" : "reflective",
                  m.table_->anisotropic() ? "anisotropic" : "isotropic", m.table_->node_count(),
                  m.table_->max_order_s(), m.table_->max_order_d());
    m.description_ = "Fourier table " + source + buf;
    return m;
}

MaterialEval Material::eval_pdf(const vec3 &wi, const vec3 &wo) const {
    MaterialEval e;
    if (kind_ == Kind::Lambert) {
        if (!(wi.z * wo.z > 0.0f))
            return e;
        const float c = std::abs(wo.z) * kInvPi;
        e.value = albedo_ * c;
        e.pdf = c;
        return e;
    }
    const fbsdf::BSDF<float> bsdf(*table_, density_);
    const fbsdf::EvalPdf<float> ep = bsdf.eval_pdf(wi, wo);
    const float scale = bsdf.radiance_scale(wi, wo);
    e.value = Color(ep.value[0], ep.value[1], ep.value[2]) * scale;
    e.pdf = ep.pdf;
    return e;
}

MaterialSample Material::sample(const vec3 &wi, float u1, float u2) const {
    MaterialSample s;
    if (kind_ == Kind::Lambert) {
        if (!(wi.z != 0.0f))
            return s;
        s.wo = sample_cosine_hemisphere(u1, u2);
        if (wi.z < 0.0f)
            s.wo.z = -s.wo.z;
        s.pdf = std::abs(s.wo.z) * kInvPi;
        s.weight = albedo_;
        s.valid = s.pdf > 0.0f;
        return s;
    }
    const fbsdf::BSDF<float> bsdf(*table_, density_);
    const auto r = bsdf.sample(wi, u1, u2);
    if (!r.valid || !(r.pdf > 0.0f))
        return s;
    s.wo = r.wo;
    s.pdf = r.pdf;
    s.weight = Color(r.weight[0], r.weight[1], r.weight[2]) * bsdf.radiance_scale(wi, r.wo);
    s.valid = is_finite(s.weight) && std::isfinite(s.pdf);
    return s;
}

bool table_transmits(const fbsdf::Table &table) {
    const int n = table.node_count();
    const float *nodes = table.nodes();
    std::vector<float> scratch;  // an f16 table's pair, decoded
    for (int i = 0; i < n; ++i)
        for (int o = 0; o < n; ++o) {
            if (!(nodes[i] * nodes[o] > 0.0f))
                continue;
            const fbsdf::TableData::Pair &p = table.pair(i, o);
            const float *c = table.pair_coeffs(p, scratch);
            for (uint32_t k = 0; k < p.ms * p.md; ++k)  // channel 0 (Y)
                if (c[k] != 0.0f)
                    return true;
        }
    return false;
}

}  // namespace minipt
