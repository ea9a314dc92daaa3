#pragma once

// Analytic BSDF models: what `fbsdf make` projects onto the Fourier basis and
// the ground truth of the tests. Conventions are those of Mitsuba 3's
// `diffuse`, `roughconductor` and `roughdielectric` plugins; every eval
// returns f(wi, wo) * |wo.z| per channel (R, G, B) in the API convention of
// docs/api.md (both directions point away from the surface, z = normal).
//
// Microfacet theory after B. Walter, S. Marschner, H. Li, K. Torrance,
// "Microfacet models for refraction through rough surfaces", EGSR 2007
// (equation numbers below refer to it), with the anisotropic extension of
// the distributions that Mitsuba 3 uses (alpha_u along local x, alpha_v along
// local y).
//
// Every model exposes the interface that project.hpp needs:
//   template <class V> RGB eval(const V &wi, const V &wo) const;
//   bool isotropic() const;        // F depends on the azimuths only through phi_o - phi_i
//   double table_eta() const;      // interior over exterior index (1: no transmission)
//   double lobe_width() const;     // narrowest roughness, drives the automatic node count
//   std::array<double, 2> roughness() const;  // alpha_u, alpha_v: informative (SCATFUN header)
//   std::string describe() const;  // JSON object with the parameters (table metadata)

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <complex>
#include <limits>
#include <sstream>
#include <string>

namespace fbsdf {
namespace analytic {

using RGB = std::array<double, 3>;

constexpr double kPi = 3.14159265358979323846;

enum class Distribution { GGX, Beckmann };

inline const char *distribution_name(Distribution d) {
    return d == Distribution::GGX ? "ggx" : "beckmann";
}

struct Vec3 {
    double x, y, z;
};

inline double dot(const Vec3 &a, const Vec3 &b) { return a.x * b.x + a.y * b.y + a.z * b.z; }

// Unit vector of any type with x, y, z; false for zero, NaN or infinite input.
template <class V>
inline bool unit(const V &v, Vec3 &out) {
    Vec3 w{double(v.x), double(v.y), double(v.z)};
    double len = std::sqrt(dot(w, w));
    if (!(len > 0.0 && len <= std::numeric_limits<double>::max()))
        return false;
    out = {w.x / len, w.y / len, w.z / len};
    return true;
}

// Microfacet distribution of normals m (upper hemisphere), normalized so that
// the integral of D(m) m.z over the hemisphere is 1.
struct Microfacet {
    Distribution type = Distribution::GGX;
    double alpha_u = 0.1, alpha_v = 0.1;

    // Beckmann: Walter eq. 25; GGX: eq. 33; both stretched by alpha_u along x
    // and alpha_v along y.
    double D(const Vec3 &m) const {
        if (!(m.z > 0.0))
            return 0.0;
        double sx = m.x / alpha_u, sy = m.y / alpha_v, z2 = m.z * m.z;
        if (type == Distribution::Beckmann)
            return std::exp(-(sx * sx + sy * sy) / z2) / (kPi * alpha_u * alpha_v * z2 * z2);
        double t = sx * sx + sy * sy + z2;
        return 1.0 / (kPi * alpha_u * alpha_v * t * t);
    }

    // Smith's masking of direction v by microfacets of normal m. Beckmann:
    // Walter eq. 26, the exact erf form (Mitsuba 3 evaluates a rational fit
    // of it, eq. 27, within 0.35 %); GGX: eq. 34. The projected roughness of
    // an anisotropic surface replaces alpha tan(theta). Zero where the
    // microfacet is seen from its back side (the chi+ factor).
    double G1(const Vec3 &v, const Vec3 &m) const {
        if (!(dot(v, m) * v.z > 0.0))
            return 0.0;
        double xy = alpha_u * alpha_u * v.x * v.x + alpha_v * alpha_v * v.y * v.y;
        if (xy == 0.0)
            return 1.0;
        double tan2 = xy / (v.z * v.z);  // (alpha tan theta)^2
        if (type == Distribution::Beckmann) {
            double a = 1.0 / std::sqrt(tan2);
            return 2.0 / (1.0 + std::erf(a) + std::exp(-a * a) / (a * std::sqrt(kPi)));
        }
        return 2.0 / (1.0 + std::sqrt(1.0 + tan2));
    }

    // Separable shadowing-masking G = G1(wi) G1(wo) (Walter eq. 23).
    double G(const Vec3 &wi, const Vec3 &wo, const Vec3 &m) const { return G1(wi, m) * G1(wo, m); }
};

// Unpolarized Fresnel reflectance of a conductor of complex index eta + i k
// relative to the outside, at incidence cosine c in [0, 1]. Exact form
// R = (|r_s|^2 + |r_p|^2) / 2 with w = sqrt(eta^2 - sin^2):
// r_s = (c - w) / (c + w), r_p = (eta^2 c - w) / (eta^2 c + w).
// k = +infinity gives a perfect mirror (R = 1).
inline double fresnel_conductor(double c, double eta, double k) {
    if (std::isinf(k))
        return 1.0;
    c = std::min(1.0, std::max(0.0, c));
    std::complex<double> n(eta, k), n2 = n * n;
    std::complex<double> w = std::sqrt(n2 - (1.0 - c * c));
    std::complex<double> rs = (c - w) / (c + w), rp = (n2 * c - w) / (n2 * c + w);
    return 0.5 * (std::norm(rs) + std::norm(rp));
}

// Unpolarized Fresnel reflectance of a dielectric interface (Walter eq. 22).
// `c` is the cosine between the direction and the microfacet normal m, where
// m points to the exterior; `eta` is interior over exterior. c < 0 means the
// direction is on the interior side (relative index 1 / eta). Total internal
// reflection gives 1.
inline double fresnel_dielectric(double c, double eta) {
    double e = c >= 0.0 ? eta : 1.0 / eta;  // transmitted over incident index
    c = std::min(1.0, std::abs(c));
    double g2 = e * e - 1.0 + c * c;
    if (g2 <= 0.0)
        return 1.0;
    double g = std::sqrt(g2);
    double a = (g - c) / (g + c), b = (c * (g + c) - 1.0) / (c * (g - c) + 1.0);
    return 0.5 * a * a * (1.0 + b * b);
}

inline std::string json_rgb(const RGB &v) {
    std::ostringstream s;
    s.precision(9);
    s << "[" << v[0] << ", " << v[1] << ", " << v[2] << "]";
    return s.str();
}

// Lambertian reflector of albedo `albedo` on both sides: f = albedo / pi when
// wi and wo are on the same side, 0 for transmission. Mitsuba 3's `diffuse`
// is one-sided (black from below); we reflect from below too because a table
// has both hemispheres and a surface lit from below (e.g. a two-sided leaf
// or a thin sheet) should not turn black.
struct Lambert {
    RGB albedo{0.5, 0.5, 0.5};

    template <class V>
    RGB eval(const V &wi_, const V &wo_) const {
        Vec3 wi, wo;
        if (!unit(wi_, wi) || !unit(wo_, wo) || !(wi.z * wo.z > 0.0))
            return {0.0, 0.0, 0.0};
        double s = std::abs(wo.z) / kPi;
        return {albedo[0] * s, albedo[1] * s, albedo[2] * s};
    }
    bool isotropic() const { return true; }
    double table_eta() const { return 1.0; }
    double lobe_width() const { return 1.0; }
    std::array<double, 2> roughness() const { return {0.0, 0.0}; }
    std::string describe() const {
        return "{\"model\": \"lambert\", \"albedo\": " + json_rgb(albedo) + "}";
    }
};

// Rough conductor (Mitsuba 3 `roughconductor`): f = F D G / (4 |wi.z| |wo.z|)
// with the half vector h = normalize(wi + wo) (Walter eqs. 13, 20) and the
// conductor Fresnel term per channel. Like Mitsuba 3 it reflects only above
// the surface (wi.z > 0 and wo.z > 0) and is 0 elsewhere; `two_sided` mirrors
// the same reflection to the lower side (wi.z < 0 and wo.z < 0), as
// Mitsuba's `twosided` wrapper does.
struct Conductor {
    Distribution distribution = Distribution::GGX;
    double alpha_u = 0.1, alpha_v = 0.1;
    RGB eta{0.0, 0.0, 0.0};
    RGB k{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
          std::numeric_limits<double>::infinity()};
    bool two_sided = false;

    template <class V>
    RGB eval(const V &wi_, const V &wo_) const {
        Vec3 wi, wo;
        if (!unit(wi_, wi) || !unit(wo_, wo))
            return {0.0, 0.0, 0.0};
        if (two_sided && wi.z < 0.0 && wo.z < 0.0) {
            wi.z = -wi.z;
            wo.z = -wo.z;
        }
        if (!(wi.z > 0.0 && wo.z > 0.0))
            return {0.0, 0.0, 0.0};
        Vec3 h{wi.x + wo.x, wi.y + wo.y, wi.z + wo.z};
        double len = std::sqrt(dot(h, h));
        h = {h.x / len, h.y / len, h.z / len};
        Microfacet mf{distribution, alpha_u, alpha_v};
        double common = mf.D(h) * mf.G(wi, wo, h) / (4.0 * wi.z);
        if (common == 0.0)
            return {0.0, 0.0, 0.0};
        double c = dot(wi, h);
        return {common * fresnel_conductor(c, eta[0], k[0]),
                common * fresnel_conductor(c, eta[1], k[1]),
                common * fresnel_conductor(c, eta[2], k[2])};
    }
    bool isotropic() const { return alpha_u == alpha_v; }
    double table_eta() const { return 1.0; }
    double lobe_width() const { return std::min(alpha_u, alpha_v); }
    std::array<double, 2> roughness() const { return {alpha_u, alpha_v}; }
    std::string describe() const {
        std::ostringstream s;
        s.precision(9);
        s << "{\"model\": \"conductor\", \"distribution\": \"" << distribution_name(distribution)
          << "\", \"alpha_u\": " << alpha_u << ", \"alpha_v\": " << alpha_v
          << ", \"eta\": " << json_rgb(eta) << ", \"k\": ";
        if (std::isinf(k[0]) || std::isinf(k[1]) || std::isinf(k[2]))
            s << "\"infinity\"";
        else
            s << json_rgb(k);
        s << ", \"two_sided\": " << (two_sided ? "true" : "false") << "}";
        return s.str();
    }
};

// Rough dielectric interface (Mitsuba 3 `roughdielectric`), monochrome.
// `eta` is the interior (z < 0) over the exterior (z > 0) index. Reflection:
// Walter eq. 20 with h_r (eq. 13); transmission: eq. 21 with
// h_t = normalize(wi + e wo) (eq. 16), e = index on wo's side over index on
// wi's side, h oriented to z > 0:
//   f |wo.z| = (1 - F) D G e^2 |wi.m| |wo.m| / (|wi.z| (wi.m + e wo.m)^2).
// This is the plain BSDF (Mitsuba 3's value in importance transport mode).
// Mitsuba 3 multiplies transmission by 1 / e^2 when tracing radiance (the
// solid angle compression across the interface); that factor is left out
// here because tables store the plain BSDF and the library applies it on
// request (BSDF::radiance_scale). With it left out the model obeys the
// generalized reciprocity f(wi, wo) / n(wo)^2 = f(wo, wi) / n(wi)^2.
struct Dielectric {
    Distribution distribution = Distribution::GGX;
    double alpha = 0.1;
    double eta = 1.5;

    template <class V>
    RGB eval(const V &wi_, const V &wo_) const {
        return evaluate(wi_, wo_, false);
    }

    // The transmission continued across the horizon of its generalized half
    // vector: where wi + e wo turns upward (m.z < 0 once oriented as on the
    // side where the model is > 0), eval is 0 with a jump of D(horizontal)
    // (GGX); here m keeps that orientation and D, even in m.z, goes on
    // smoothly. Equal to eval wherever eval is > 0 and for reflection. The
    // projection (project.hpp) samples it in the pairs next to the horizon,
    // so that the node spline blurs the jump on the side where the model
    // is 0 (docs/make.md, "What a table cannot follow").
    template <class V>
    RGB eval_continued(const V &wi_, const V &wo_) const {
        return evaluate(wi_, wo_, true);
    }
    bool isotropic() const { return true; }
    double table_eta() const { return eta; }
    // The roughness: the automatic node count (as for a conductor) and,
    // with project.hpp's lower scale for transmissive models, the order cap.
    // (The transmitted lobe near normal incidence is narrower, about
    // alpha (eta - 1) / eta in angle for eta > 1; nodes for that width, the
    // choice before, cost 4 times the bytes for the same per-lobe errors:
    // docs/make.md.)
    double lobe_width() const { return alpha; }
    std::array<double, 2> roughness() const { return {alpha, alpha}; }
    std::string describe() const {
        std::ostringstream s;
        s.precision(9);
        s << "{\"model\": \"dielectric\", \"distribution\": \"" << distribution_name(distribution)
          << "\", \"alpha\": " << alpha << ", \"eta\": " << eta << "}";
        return s.str();
    }

private:
    template <class V>
    RGB evaluate(const V &wi_, const V &wo_, bool continued) const {
        Vec3 wi, wo;
        if (!unit(wi_, wi) || !unit(wo_, wo) || wi.z == 0.0 || wo.z == 0.0)
            return {0.0, 0.0, 0.0};
        bool reflect = wi.z * wo.z > 0.0;
        double e = reflect ? 1.0 : (wi.z > 0.0 ? eta : 1.0 / eta);
        Vec3 m{wi.x + e * wo.x, wi.y + e * wo.y, wi.z + e * wo.z};
        double len = std::sqrt(dot(m, m));
        if (!(len > 0.0))
            return {0.0, 0.0, 0.0};
        // A transmission's m is -(wi + e wo) / len on the side where it is > 0.
        double sgn = (continued && !reflect) || m.z < 0.0 ? -1.0 : 1.0;
        m = {sgn * m.x / len, sgn * m.y / len, sgn * m.z / len};
        Microfacet mf{distribution, alpha, alpha};
        double G = mf.G(wi, wo, m);  // includes the side checks (chi+)
        if (G == 0.0)
            return {0.0, 0.0, 0.0};
        double D = mf.D({m.x, m.y, std::abs(m.z)}), ci = dot(wi, m), co = dot(wo, m);
        double F = fresnel_dielectric(ci, eta);
        double v;
        if (reflect) {
            v = F * D * G / (4.0 * std::abs(wi.z));
        } else {
            double den = ci + e * co;
            v = (1.0 - F) * D * G * e * e * std::abs(ci * co) / (std::abs(wi.z) * den * den);
        }
        return {v, v, v};
    }
};

// Complex indices of refraction of common metals at RGB wavelengths, the
// widely used table of the LabPBR material standard (values derived from the
// refractiveindex.info data sets), per channel R, G, B:
//   Au  n = 0.18299 0.42108 1.37340   k = 3.4242 2.3459 1.7704
//   Ag  n = 0.15943 0.14512 0.13547   k = 3.9291 3.1900 2.3808
//   Al  n = 1.34560 0.96521 0.61722   k = 7.4746 6.3995 5.3031
//   Cu  n = 0.27105 0.67693 1.31640   k = 3.6092 2.6248 2.2921
//   Cr  n = 3.10710 3.18120 2.32300   k = 3.3314 3.3291 3.1350
// "mirror" is a perfect reflector (k = infinity, F = 1).
struct MetalIOR {
    const char *name;
    RGB eta, k;
};

inline bool find_metal(const std::string &name, RGB &eta, RGB &k) {
    static const MetalIOR table[] = {
        {"Au", {0.18299, 0.42108, 1.37340}, {3.4242, 2.3459, 1.7704}},
        {"Ag", {0.15943, 0.14512, 0.13547}, {3.9291, 3.1900, 2.3808}},
        {"Al", {1.34560, 0.96521, 0.61722}, {7.4746, 6.3995, 5.3031}},
        {"Cu", {0.27105, 0.67693, 1.31640}, {3.6092, 2.6248, 2.2921}},
        {"Cr", {3.10710, 3.18120, 2.32300}, {3.3314, 3.3291, 3.1350}},
    };
    auto lower = [](std::string s) {
        for (char &c : s)
            c = char(std::tolower(static_cast<unsigned char>(c)));
        return s;
    };
    std::string key = lower(name);
    if (key == "mirror") {
        double inf = std::numeric_limits<double>::infinity();
        eta = {0.0, 0.0, 0.0};
        k = {inf, inf, inf};
        return true;
    }
    for (const auto &m : table)
        if (lower(m.name) == key) {
            eta = m.eta;
            k = m.k;
            return true;
        }
    return false;
}

}  // namespace analytic
}  // namespace fbsdf
