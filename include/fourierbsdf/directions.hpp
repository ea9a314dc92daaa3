#pragma once

// The mapping between the API convention (both directions point away from the
// surface, z = normal) and the table convention of the SCATFUN files
// (../docs/api.md "Table convention"): mu_i = wi.z, mu_o = -wo.z, azimuths
// of wi and of -wo.

#include <cmath>

#include "detail/math/fourier.hpp"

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

// Normalizes both directions; invalid when either is NaN, infinite or zero.
template <typename T, typename V>
inline TableAngles<T> to_table(const V &wi, const V &wo) noexcept {
    TableAngles<T> a{T(0), T(0), T(0), T(0), false};
    T xi = T(wi.x), yi = T(wi.y), zi = T(wi.z), xo = T(wo.x), yo = T(wo.y), zo = T(wo.z);
    T li = std::sqrt(xi * xi + yi * yi + zi * zi), lo = std::sqrt(xo * xo + yo * yo + zo * zo);
    if (!(li > T(0) && li <= std::numeric_limits<T>::max() && lo > T(0) &&
          lo <= std::numeric_limits<T>::max()))
        return a;
    a.mu_i = std::fmin(T(1), std::fmax(T(-1), zi / li));
    a.mu_o = std::fmin(T(1), std::fmax(T(-1), -zo / lo));
    a.phi_i = azimuth(yi, xi);
    a.phi_o = azimuth(-yo, -xo);
    a.valid = a.mu_i == a.mu_i && a.mu_o == a.mu_o;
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
