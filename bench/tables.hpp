#pragma once

// The benchmark's fixed set of tables (issue 5): made by projecting the
// analytic models (fbsdf::project) or read from the shared reference files,
// and the two operations of the speed-against-error sweep: truncation of
// every pair to a tolerance (truncate.hpp, as `fbsdf convert --tolerance`)
// and rounding of the coefficients to float16 (as `--precision f16`).

#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include <fourierbsdf/analytic.hpp>
#include <fourierbsdf/fourierbsdf.hpp>
#include <fourierbsdf/project.hpp>
#include <fourierbsdf/truncate.hpp>

namespace bench {

// One entry of the fixed set. Made entries have an analytic model (the
// ground truth); file entries are foreign tables without one.
struct TableSpec {
    enum class Kind { File, Conductor, Dielectric } kind;
    std::string name;          // label in results and file names
    std::string what;          // one line for the reports
    std::string file;          // Kind::File: file name in the data folder
    const char *metal = "Au";  // Kind::Conductor
    double alpha_u = 0.2, alpha_v = 0.2;
    double eta = 1.5;          // Kind::Dielectric
    int channels = 3;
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
        }
    }
    bool exists() const { return spec_.kind != TableSpec::Kind::File; }

    template <typename V>
    void eval(const V &wi, const V &wo, double out[3]) const {
        fbsdf::analytic::RGB v = spec_.kind == TableSpec::Kind::Conductor
                                     ? conductor_.eval(wi, wo)
                                     : dielectric_.eval(wi, wo);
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
        return spec_.kind == TableSpec::Kind::Conductor ? fbsdf::project(conductor_, o)
                                                        : fbsdf::project(dielectric_, o);
    }

private:
    TableSpec spec_;
    fbsdf::analytic::Conductor conductor_;
    fbsdf::analytic::Dielectric dielectric_;
};

// Per pair and channel peak |F| (truncate.hpp's P_c), computed once per
// reference table: truncating to many tolerances reuses them.
inline std::vector<double> all_pair_peaks(const fbsdf::TableData &d) {
    std::vector<double> peaks(d.pairs.size() * size_t(d.channels), 0.0);
    for (size_t k = 0; k < d.pairs.size(); ++k) {
        const auto &p = d.pairs[k];
        if (p.md)
            fbsdf::pair_peaks(d.coeffs.data() + p.offset, d.channels, int(p.ms / 2), int(p.md),
                              peaks.data() + k * size_t(d.channels));
    }
    return peaks;
}

// Every pair cut to the smallest block whose dropped |A| sum stays within
// tolerance * peak (truncate_pair), no order caps.
inline fbsdf::TableData truncate_table(const fbsdf::TableData &d, const std::vector<double> &peaks,
                                       double tolerance) {
    fbsdf::TableData out = d;
    out.coeffs.clear();
    for (size_t k = 0; k < d.pairs.size(); ++k) {
        const auto &p = d.pairs[k];
        auto &q = out.pairs[k];
        q = {};
        if (!p.md)
            continue;
        const float *a = d.coeffs.data() + p.offset;
        const int K = int(p.ms / 2), md = int(p.md);
        fbsdf::PairTruncation keep = fbsdf::truncate_pair(
            a, d.channels, K, md, peaks.data() + k * size_t(d.channels), tolerance, K, md);
        if (keep.md == 0)
            continue;
        q.offset = uint32_t(out.coeffs.size());
        q.ms = uint32_t(2 * keep.K + 1);
        q.md = uint32_t(keep.md);
        fbsdf::append_block(a, d.channels, K, md, keep, out.coeffs);
    }
    return out;
}

// IEEE 754 binary16, round to nearest even; overflow saturates to the
// largest finite half (65504), so no table coefficient becomes infinite.
inline uint16_t float_to_half(float f) {
    uint32_t x;
    std::memcpy(&x, &f, 4);
    const uint32_t sign = (x >> 16) & 0x8000u;
    const uint32_t absx = x & 0x7fffffffu;
    if (absx >= 0x477fe000u)  // >= 65520 rounds past the largest half
        return uint16_t(sign | 0x7bffu);
    if (absx < 0x33000000u)  // < 2^-25: rounds to zero
        return uint16_t(sign);
    int e = int(absx >> 23) - 127;
    uint32_t mant = (absx & 0x7fffffu) | 0x800000u;
    int shift = e < -14 ? 13 + (-14 - e) : 13;  // subnormal halves lose more bits
    uint32_t h = mant >> shift, rest = mant & ((1u << shift) - 1u), halfway = 1u << (shift - 1);
    if (rest > halfway || (rest == halfway && (h & 1u)))
        ++h;
    // Normal: add the biased exponent (the implicit bit in h carries into it).
    uint32_t bits = e < -14 ? h : (uint32_t(e + 14) << 10) + h;
    return uint16_t(sign | bits);
}

inline float half_to_float(uint16_t h) {
    const uint32_t sign = uint32_t(h & 0x8000u) << 16;
    const int e = (h >> 10) & 0x1f;
    const uint32_t m = h & 0x3ffu;
    float v;
    if (e == 0)
        v = std::ldexp(float(m), -24);
    else
        v = std::ldexp(float(m | 0x400u), e - 25);
    uint32_t x;
    std::memcpy(&x, &v, 4);
    x |= sign;
    std::memcpy(&v, &x, 4);
    return v;
}

// The table as a float16 file would hold it, expanded back to float (the
// library computes in float or double whatever the stored precision).
inline fbsdf::TableData round_to_half(fbsdf::TableData d) {
    for (float &c : d.coeffs)
        c = half_to_float(float_to_half(c));
    return d;
}

}  // namespace bench
