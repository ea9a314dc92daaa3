#pragma once

// Catmull-Rom splines on non-uniform nodes (docs/representation.md
// section 2), their integral (the CDF tables) and the inversion of that
// integral within one segment (docs/representation.md section 3.1).

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "../fp_contract.hpp"
#include "root.hpp"

FBSDF_NO_CONTRACT_BEGIN
namespace fbsdf {

// Weights of the four node values f[offset .. offset+3] whose blend is the
// spline at x. Weights of nodes outside [0, n) are zero and must be skipped by
// the caller. Returns false when x is NaN or outside [nodes[0], nodes[n-1]].
//
// The segment is [nodes[k], nodes[k+1]] with k the last node <= x, kept within
// 0 .. n-2, so with the doubled mu = 0 node of SCATFUN files x = 0 lands on the
// second zero with t = 0 and never on the zero-width segment. End derivatives
// are the finite differences of pbrt-v3 / layerlab, one-sided at the ends.
template <typename T>
inline void catmull_rom_segment_weights(const float *nodes, int n, int k, T x, int &offset,
                                        T w[4]) noexcept;

// The last k in [0, n) with T(a[k]) <= x, for non-decreasing a with
// T(a[0]) <= x: branch-free halving, so the search costs log2(n) conditional
// moves and no mispredicted branch (node search; the grid sampler's searches
// of its cumulative masses, floats and 16-bit units).
template <typename T, typename A>
inline int last_not_above(const A *a, int n, T x) noexcept {
    int base = 0, len = n;
    while (len > 1) {
        const int half = len >> 1;
        base = T(a[base + half]) <= x ? base + half : base;
        len -= half;
    }
    return base;
}

template <typename T>
inline bool catmull_rom_weights(const float *nodes, int n, T x, int &offset, T w[4]) noexcept {
    if (!(n >= 2) || !(x >= T(nodes[0]) && x <= T(nodes[n - 1])))
        return false;
    catmull_rom_segment_weights(nodes, n, std::min(last_not_above(nodes, n, x), n - 2), x,
                                offset, w);
    return true;
}

// What catmull_rom_segment_weights needs of segment k besides x and the
// nodes, in T: the reciprocal of its width (0 for the zero-width segment of
// a doubled node) and the scales of its end derivatives, s0 = (x1 - x0) /
// (x1 - x_prev) where a node precedes the segment and s1 = (x1 - x0) /
// (x_next - x0) where one follows it (0 where none does). Table keeps them
// per segment (TableState::spline_scales): a query's weights then take no
// division.
template <typename T>
struct SegmentScales {
    T inv_width = 0, s0 = 0, s1 = 0;
};
template <typename T>
inline SegmentScales<T> catmull_rom_scales(const float *nodes, int n, int k) noexcept {
    const T x0 = T(nodes[k]), x1 = T(nodes[k + 1]), width = x1 - x0;
    SegmentScales<T> s;
    s.inv_width = width > T(0) ? T(1) / width : T(0);
    s.s0 = k > 0 ? width / (x1 - T(nodes[k - 1])) : T(0);
    s.s1 = k + 2 < n ? width / (T(nodes[k + 2]) - x0) : T(0);
    return s;
}

// The weights of catmull_rom_weights once the segment k (the last node <= x,
// at most n - 2) is known, e.g. from TableState::segment, with its scales
// (catmull_rom_scales).
template <typename T>
inline void catmull_rom_segment_weights(const float *nodes, int n, int k, T x,
                                        const SegmentScales<T> &s, int &offset,
                                        T w[4]) noexcept {
    // t = (x - x0) / width as a product: within 1.5 ulp of the quotient.
    const T t = (x - T(nodes[k])) * s.inv_width;
    const T t2 = t * t, t3 = t2 * t;
    const T h00 = T(2) * t3 - T(3) * t2 + T(1), h01 = T(-2) * t3 + T(3) * t2;
    const T h10 = t3 - T(2) * t2 + t, h11 = t3 - t2;
    offset = k - 1;
    w[0] = T(0);
    w[1] = h00;
    w[2] = h01;
    w[3] = T(0);
    if (k > 0) {
        // d0 = (f1 - f_prev) (x1 - x0) / (x1 - x_prev)
        w[0] -= h10 * s.s0;
        w[2] += h10 * s.s0;
    } else {
        w[1] -= h10;
        w[2] += h10;
    }
    if (k + 2 < n) {
        // d1 = (f_next - f0) (x1 - x0) / (x_next - x0)
        w[1] -= h11 * s.s1;
        w[3] += h11 * s.s1;
    } else {
        w[1] -= h11;
        w[2] += h11;
    }
}

template <typename T>
inline void catmull_rom_segment_weights(const float *nodes, int n, int k, T x, int &offset,
                                        T w[4]) noexcept {
    catmull_rom_segment_weights(nodes, n, k, x, catmull_rom_scales<T>(nodes, n, k), offset, w);
}

// End derivatives of segment k of the spline through values f (scaled to the
// segment, as in catmull_rom_weights). f is indexed by node.
template <typename T, typename F>
inline void catmull_rom_derivatives(const float *nodes, int n, int k, const F &f, T f0, T f1,
                                    T &d0, T &d1) noexcept {
    T width = T(nodes[k + 1]) - T(nodes[k]);
    d0 = k > 0 ? width * (f1 - f(k - 1)) / (T(nodes[k + 1]) - T(nodes[k - 1])) : f1 - f0;
    d1 = k + 2 < n ? width * (f(k + 2) - f0) / (T(nodes[k + 2]) - T(nodes[k])) : f1 - f0;
}

// Integral of the Hermite cubic over one segment of the given width:
// int_0^1 (h00 f0 + h01 f1 + h10 d0 + h11 d1) dt = (f0 + f1)/2 + (d0 - d1)/12.
template <typename T>
inline T hermite_segment_integral(T f0, T f1, T d0, T d1, T width) noexcept {
    return ((f0 + f1) * T(0.5) + (d0 - d1) * T(1.0 / 12.0)) * width;
}

// Cumulative integral of the spline through values[0..n) on nodes:
// cdf[0] = 0, cdf[k+1] = cdf[k] + integral over segment k. Zero-width
// segments add nothing.
template <typename T, typename V>
inline void integrate_catmull_rom(const float *nodes, int n, const V *values, T *cdf) noexcept {
    cdf[0] = T(0);
    auto f = [&](int k) { return T(values[k]); };
    for (int k = 0; k + 1 < n; ++k) {
        T f0 = T(values[k]), f1 = T(values[k + 1]), d0, d1;
        T width = T(nodes[k + 1]) - T(nodes[k]);
        if (width > T(0)) {
            catmull_rom_derivatives<T>(nodes, n, k, f, f0, f1, d0, d1);
            cdf[k + 1] = cdf[k] + hermite_segment_integral(f0, f1, d0, d1, width);
        } else {
            cdf[k + 1] = cdf[k];
        }
    }
}

// Hermite cubic on t in [0, 1] and its integral from 0 to t (Horner form).
template <typename T>
inline void hermite_eval_integral(T f0, T f1, T d0, T d1, T t, T &value, T &integral) noexcept {
    value = f0 + t * (d0 + t * (T(-2) * d0 - d1 + T(3) * (f1 - f0) + t * (d0 + d1 + T(2) * (f0 - f1))));
    integral = t * (f0 + t * (T(0.5) * d0 + t * (T(1.0 / 3.0) * (T(-2) * d0 - d1) + f1 - f0 +
                                                 t * (T(0.25) * (d0 + d1) + T(0.5) * (f0 - f1)))));
}

// Solve int_0^t spline = y for t in [0, 1] by Newton's method with a
// bisection fallback. The caller guarantees int_0^0 = 0 <= y <= int_0^1 (by
// the choice of segment), so a root lies in the bracket even where the cubic
// dips below zero; the bracket only shrinks, the tolerance is relative to the
// segment's integral, and the iteration count is capped.
// Returns t; `density` receives the cubic's value there.
template <typename T>
inline T invert_hermite_integral(T f0, T f1, T d0, T d1, T y, T &density,
                                 int max_iterations = 64) noexcept {
    T total, dummy;
    hermite_eval_integral(f0, f1, d0, d1, T(1), dummy, total);
    const T tol = (sizeof(T) == 4 ? T(2e-6) : T(1e-12)) * std::max(std::abs(total), std::abs(y));
    T a = 0, b = 1;
    // Initial guess: invert the linear interpolant of f0, f1.
    T t;
    T yt = total > T(0) ? y / total : T(0.5);
    if (f0 != f1 && f0 >= T(0) && f1 >= T(0)) {
        T disc = f0 * f0 + T(2) * (f1 - f0) * y;
        t = disc >= T(0) ? (f0 - std::sqrt(disc)) / (f0 - f1) : yt;
    } else {
        t = yt;
    }
    T value = 0;
    t = detail::bracketed_root(a, b, t, tol, std::numeric_limits<T>::epsilon(), max_iterations,
                               [&](T x, T &next) {
                                   T integral;
                                   hermite_eval_integral(f0, f1, d0, d1, x, value, integral);
                                   const T r = integral - y;
                                   next = value != T(0) ? x - r / value
                                                        : std::numeric_limits<T>::quiet_NaN();
                                   return r;
                               });
    density = value;
    return t;
}

}  // namespace fbsdf
FBSDF_NO_CONTRACT_END
