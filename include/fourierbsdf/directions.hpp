#pragma once

// The mapping between the API convention (both directions point away from the
// surface, z = normal) and the table convention of the SCATFUN files
// (docs/api.md "Table convention", docs/representation.md section 5):
// mu_i = wi.z, mu_o = -wo.z, azimuths of wi and of -wo. to_table gives the
// queries' own mapping as angles; from_table_* are its inverse.

#include <cmath>

#include "bsdf.hpp"

FBSDF_NO_CONTRACT_BEGIN
namespace fbsdf {

// Angles of one query in the table convention.
template <typename T>
struct TableAngles {
    T mu_i, phi_i, mu_o, phi_o;
    bool valid;
};

// atan2 mapped to [0, 2 pi).
template <typename T>
inline T azimuth(T y, T x) noexcept {
    T p = std::atan2(y, x);
    return p < T(0) ? p + T(kTwoPi) : p;
}

// The table angles of a query, by the mapping every query uses
// (detail/query/frame.inl: the directions normalized in double, the cosines
// and sines of phi_i and phi_d taken from their components); invalid when
// either direction is NaN, infinite or zero. For tests and tools: the queries
// themselves never compute the angles.
template <typename T, typename V>
inline TableAngles<T> to_table(const V &wi, const V &wo) noexcept {
    const detail::Frame<T> f = detail::Kernels<T>::frame(wi, wo);
    TableAngles<T> a{T(0), T(0), T(0), T(0), false};
    if (!f.valid)
        return a;
    a.mu_i = f.mu_i;
    a.mu_o = f.mu_o;
    a.phi_i = azimuth(f.si, f.ci);
    const T phi_o = a.phi_i + std::atan2(f.sd, f.cd);
    a.phi_o = phi_o < T(0) ? phi_o + T(kTwoPi) : (phi_o >= T(kTwoPi) ? phi_o - T(kTwoPi) : phi_o);
    a.valid = true;
    return a;
}

// The outgoing direction of table angles (mu_o, phi_o), in the API convention.
template <typename V, typename T>
inline V from_table_outgoing(T mu_o, T phi_o) noexcept {
    T sin_o = std::sqrt(std::fmax(T(0), T(1) - mu_o * mu_o));
    V v;
    v.x = decltype(v.x)(-sin_o * std::cos(phi_o));
    v.y = decltype(v.y)(-sin_o * std::sin(phi_o));
    v.z = decltype(v.z)(-mu_o);
    return v;
}

// The incident direction of table angles (mu_i, phi_i), in the API convention.
template <typename V, typename T>
inline V from_table_incident(T mu_i, T phi_i) noexcept {
    T sin_i = std::sqrt(std::fmax(T(0), T(1) - mu_i * mu_i));
    V v;
    v.x = decltype(v.x)(sin_i * std::cos(phi_i));
    v.y = decltype(v.y)(sin_i * std::sin(phi_i));
    v.z = decltype(v.z)(mu_i);
    return v;
}

}  // namespace fbsdf
FBSDF_NO_CONTRACT_END
