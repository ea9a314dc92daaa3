#pragma once

// The benchmark's fixed set of tables (docs/bench.md): made by projecting the
// analytic models (fbsdf::project) or read from the shared reference files,
// and the two operations of the speed-against-error sweep: truncation of
// every pair to a tolerance (as `fbsdf convert --tolerance`)
// and rounding of the coefficients to float16 (as `--precision f16`), with
// the library's own functions (build/truncate.hpp, detail/math/half.hpp) that convert uses.

#include <cmath>
#include <string>
#include <vector>

#include <fourierbsdf/build/analytic.hpp>
#include <fourierbsdf/fourierbsdf.hpp>
#include <fourierbsdf/detail/math/half.hpp>
#include <fourierbsdf/build/project.hpp>
#include <fourierbsdf/build/truncate.hpp>

namespace bench {

// One entry of the fixed set. Made entries have an analytic model (the
// ground truth); file entries are foreign tables without one.
struct TableSpec {
    enum class Kind { File, Conductor, Dielectric, Lambert } kind;
    std::string name;          // label in results and file names
    std::string what;          // one line for the reports
    std::string file;          // Kind::File: file name in the data folder
    const char *metal = "Au";  // Kind::Conductor
    double alpha_u = 0.2, alpha_v = 0.2;
    double eta = 1.5;          // Kind::Dielectric
    int channels = 3;
    fbsdf::analytic::RGB albedo{0.5, 0.5, 0.5};  // Kind::Lambert
    int nodes = 0, max_order_d = 0, max_order_s = 0;  // ProjectOptions caps, 0: automatic
};

inline std::vector<TableSpec> fixed_set() {
    using K = TableSpec::Kind;
    std::vector<TableSpec> s;
    s.push_back({K::Conductor, "conductor_au_a0.2_mono", "isotropic monochrome: GGX gold, alpha 0.2, Y only",
                 "", "Au", 0.2, 0.2, 1.5, 1});
    s.push_back({K::File, "roughgold_alpha_0.2", "isotropic RGB, ~170 orders (pbrt-v3's file)",
                 "roughgold_alpha_0.2.bsdf", "Au", 0.2, 0.2, 1.5, 3});
    s.push_back({K::Conductor, "conductor_au_a0.05_rgb", "very specular conductor: GGX gold, alpha 0.05, RGB",
                 "", "Au", 0.05, 0.05, 1.5, 3});
    s.push_back({K::Dielectric, "dielectric_a0.2_eta1.5", "transmissive dielectric: GGX, alpha 0.2, eta 1.5, Y only",
                 "", "Au", 0.2, 0.2, 1.5, 1});
    s.push_back({K::File, "aniso_gold_rgb_a0.2_0.4", "anisotropic RGB (Layer Laboratory file), alpha 0.2 x 0.4",
                 "aniso_gold_rgb_a0.2_0.4.bsdf", "Au", 0.2, 0.4, 1.5, 3});
    return s;
}

// The Fourier materials of the minipt default scene
// (examples/minipt/src/scene_file.cpp), named and capped as there, for the
// image-error study.
inline std::vector<TableSpec> image_materials() {
    using K = TableSpec::Kind;
    TableSpec gold{K::Conductor, "gold", "GGX gold, alpha 0.18", "", "Au", 0.18, 0.18, 1.5, 3};
    gold.nodes = 80;
    gold.max_order_d = 100;
    TableSpec brushed{K::Conductor, "brushed", "GGX aluminium, alpha 0.12 x 0.4", "", "Al",
                      0.12, 0.4, 1.5, 3};
    brushed.nodes = 48;
    brushed.max_order_d = 32;
    brushed.max_order_s = 4;
    TableSpec glass{K::Dielectric, "glass", "GGX dielectric, alpha 0.15, eta 1.5", "", "Au",
                    0.15, 0.15, 1.5, 3};
    glass.nodes = 64;
    glass.max_order_d = 64;
    TableSpec matte{K::Lambert, "matte", "Lambert 0.7 0.12 0.1", "", "Au", 0, 0, 1.5, 3};
    matte.albedo = {0.7, 0.12, 0.1};
    return {gold, brushed, glass, matte};
}

// The analytic model of a made entry, evaluated as eval() of the table
// would be: R, G, B, or luminance in all three for one-channel tables.
class Model {
public:
    explicit Model(const TableSpec &s) : spec_(s) {
        if (s.kind == TableSpec::Kind::Conductor) {
            fbsdf::analytic::find_metal(s.metal, conductor_.eta, conductor_.k);
            conductor_.alpha_u = s.alpha_u;
            conductor_.alpha_v = s.alpha_v;
        } else if (s.kind == TableSpec::Kind::Dielectric) {
            dielectric_.alpha = s.alpha_u;
            dielectric_.eta = s.eta;
        } else {
            lambert_.albedo = s.albedo;
        }
    }
    bool exists() const { return spec_.kind != TableSpec::Kind::File; }

    template <typename V>
    void eval(const V &wi, const V &wo, double out[3]) const {
        fbsdf::analytic::RGB v = spec_.kind == TableSpec::Kind::Conductor  ? conductor_.eval(wi, wo)
                                 : spec_.kind == TableSpec::Kind::Dielectric ? dielectric_.eval(wi, wo)
                                                                             : lambert_.eval(wi, wo);
        if (spec_.channels == 1) {
            double y = fbsdf::luminance(v[0], v[1], v[2]);
            v = {y, y, y};
        }
        for (int c = 0; c < 3; ++c)
            out[c] = v[c];
    }

    fbsdf::TableData project(double tolerance) const {
        fbsdf::ProjectOptions o;
        o.tolerance = tolerance;
        o.channels = spec_.channels;
        o.nodes = spec_.nodes;
        o.max_order_d = spec_.max_order_d;
        o.max_order_s = spec_.max_order_s;
        if (spec_.kind == TableSpec::Kind::Conductor)
            return fbsdf::project(conductor_, o);
        if (spec_.kind == TableSpec::Kind::Dielectric)
            return fbsdf::project(dielectric_, o);
        return fbsdf::project(lambert_, o);
    }

private:
    TableSpec spec_;
    fbsdf::analytic::Conductor conductor_;
    fbsdf::analytic::Dielectric dielectric_;
    fbsdf::analytic::Lambert lambert_;
};

// The table as Table::load holds a float16 .fbsdf file of it (fbsdf convert
// --precision f16): its coefficients as binary16 (LoadOptions::keep_f16).
inline fbsdf::TableData round_to_half(fbsdf::TableData d) {
    d.coeffs_f16.resize(d.coeffs.size());
    for (size_t k = 0; k < d.coeffs.size(); ++k)
        d.coeffs_f16[k] = fbsdf::float_to_half(d.coeffs[k]);
    d.coeffs = std::vector<float>();
    return d;
}

}  // namespace bench
