#pragma once

// One Fourier order of a layer's scattering matrices and the adding-doubling
// calculus on them (Jakob et al. 2014, section 5; docs/layered.md sections
// 2-4).
//
// A layer scatters light arriving from above (travelling down) into the
// reflected (up) and the transmitted (down) hemisphere, and light arriving
// from below likewise. In the table convention (docs/representation.md
// section 5) a direction "travelling down" has mu > 0 and one travelling up
// mu < 0, and composing two scattering events is
//   F12(i, o) = integral F1(i, k) F2(k, o) dmu_k dphi_k,
// which for the cosine coefficients A_m of order m is
//   A12_m(i, o) = w_m integral A1_m(i, k) A2_m(k, o) dmu_k,   w_0 = 2 pi, w_m = pi
// (docs/layered.md section 2). On the hemisphere quadrature (nodes mu_a,
// weights q_a; quadrature.hpp) the matrices
//   S_m[a][b] = w_m sqrt(q_a) A_m(a, b) sqrt(q_b)
// compose by plain products, S12 = S1 S2, with rows the incident node: these
// are what ScatteringMatrices holds. The identity matrix is the unscattered
// light (a delta function in direction) of every order.

#include <cmath>
#include <cstddef>
#include <utility>
#include <vector>

#include "../error.hpp"

namespace fbsdf {

constexpr double kLayerPi = 3.14159265358979323846;

// w_m of the composition integral over the azimuth (docs/layered.md section 2).
inline double order_weight(int m) { return m == 0 ? 2.0 * kLayerPi : kLayerPi; }

// One order (one channel) of a layer on n hemisphere nodes; n x n matrices,
// row-major, row = incident node, column = outgoing node:
//   Rt  light from above reflected up       (table: mu_i > 0, mu_o < 0)
//   Tt  light from above transmitted down   (mu_i > 0, mu_o > 0)
//   Rb  light from below reflected down     (mu_i < 0, mu_o > 0)
//   Tb  light from below transmitted up     (mu_i < 0, mu_o < 0)
// An opaque layer (a conductor or Lambert base) has only Rt; the others are
// empty vectors and read as zero.
struct ScatteringMatrices {
    int n = 0;
    bool opaque = false;
    std::vector<double> Rt, Tt, Rb, Tb;

    void resize(int nodes, bool is_opaque) {
        n = nodes;
        opaque = is_opaque;
        const size_t s = size_t(nodes) * size_t(nodes);
        Rt.assign(s, 0.0);
        Tt.assign(is_opaque ? 0 : s, 0.0);
        Rb.assign(is_opaque ? 0 : s, 0.0);
        Tb.assign(is_opaque ? 0 : s, 0.0);
    }
};

// The clear layer: no scattering, all light passes (R = 0, T = I), the
// identity of adding.
inline ScatteringMatrices clear_layer(int n) {
    ScatteringMatrices s;
    s.resize(n, false);
    for (size_t a = 0; a < size_t(n); ++a)
        s.Tt[a * size_t(n) + a] = s.Tb[a * size_t(n) + a] = 1.0;
    return s;
}

namespace detail {

// C = A B (or C += A B) for n x n row-major matrices; C aliases neither.
inline void mat_mul(const double *A, const double *B, double *C, size_t n, bool accumulate) {
    if (!accumulate)
        for (size_t k = 0; k < n * n; ++k)
            C[k] = 0.0;
    for (size_t i = 0; i < n; ++i) {
        double *c = C + i * n;
        for (size_t k = 0; k < n; ++k) {
            const double a = A[i * n + k];
            if (a == 0.0)
                continue;
            const double *b = B + k * n;
            for (size_t j = 0; j < n; ++j)
                c[j] += a * b[j];
        }
    }
}

// X = B A^-1 for `rows` x n B (in place) and n x n A (destroyed): the rows of
// X solve A^T x = b, by an LU factorization of A^T with partial pivoting.
inline void solve_right(double *A, double *B, size_t rows, size_t n, std::vector<size_t> &piv) {
    // A^T in place.
    for (size_t i = 0; i < n; ++i)
        for (size_t j = i + 1; j < n; ++j) {
            const double t = A[i * n + j];
            A[i * n + j] = A[j * n + i];
            A[j * n + i] = t;
        }
    piv.resize(n);
    for (size_t k = 0; k < n; ++k) {
        size_t p = k;
        for (size_t i = k + 1; i < n; ++i)
            if (std::fabs(A[i * n + k]) > std::fabs(A[p * n + k]))
                p = i;
        piv[k] = p;
        if (!(std::fabs(A[p * n + k]) > 0.0))
            FBSDF_THROW Error("layer adding: I - R2 R1' is singular (a lossless cavity)");
        if (p != k)
            for (size_t j = 0; j < n; ++j) {
                const double t = A[k * n + j];
                A[k * n + j] = A[p * n + j];
                A[p * n + j] = t;
            }
        const double inv = 1.0 / A[k * n + k];
        for (size_t i = k + 1; i < n; ++i) {
            double *r = A + i * n;
            const double l = (r[k] *= inv);
            if (l == 0.0)
                continue;
            const double *u = A + k * n;
            for (size_t j = k + 1; j < n; ++j)
                r[j] -= l * u[j];
        }
    }
    for (size_t r = 0; r < rows; ++r) {
        double *x = B + r * n;
        for (size_t k = 0; k < n; ++k)
            if (piv[k] != k) {
                const double t = x[k];
                x[k] = x[piv[k]];
                x[piv[k]] = t;
            }
        for (size_t i = 1; i < n; ++i) {
            const double *l = A + i * n;
            double s = x[i];
            for (size_t j = 0; j < i; ++j)
                s -= l[j] * x[j];
            x[i] = s;
        }
        for (size_t i = n; i-- > 0;) {
            const double *u = A + i * n;
            double s = x[i];
            for (size_t j = i + 1; j < n; ++j)
                s -= u[j] * x[j];
            x[i] = s / u[i];
        }
    }
}

}  // namespace detail

// Work space of add_layers, kept between calls (one per thread).
struct AddScratch {
    std::vector<double> a, uv, p, w;
    std::vector<size_t> piv;
};

// Adds layer `bottom` below layer `top` (the adding equations, Jakob et al.
// 2014 eq. 12; docs/layered.md section 3). With 1 = top, 2 = bottom,
// R1 = top.Rt, T1 = top.Tt, R1' = top.Rb, T1' = top.Tb and A = I - R2 R1':
//   R  = R1  + T1 A^-1 R2 T1'
//   T  = T1 A^-1 T2
//   R' = R2' + T2' R1' A^-1 T2
//   T' = T2' (T1' + R1' A^-1 R2 T1')
// (the last from (I - R1' R2)^-1 = I + R1' A^-1 R2). An opaque bottom gives
// an opaque result and needs only the first. `out` must be neither input.
inline void add_layers(const ScatteringMatrices &top, const ScatteringMatrices &bottom,
                       ScatteringMatrices &out, AddScratch &s) {
    if (top.n != bottom.n)
        FBSDF_THROW Error("add_layers: the layers have different quadratures");
    if (top.opaque) {
        out = top;  // nothing reaches the bottom layer
        return;
    }
    const size_t n = size_t(top.n), nn = n * n;
    out.resize(top.n, bottom.opaque);
    s.a.assign(nn, 0.0);
    s.p.resize(nn);
    s.uv.resize(2 * nn);
    // A = I - R2 R1'
    detail::mat_mul(bottom.Rt.data(), top.Rb.data(), s.a.data(), n, false);
    for (size_t k = 0; k < nn; ++k)
        s.a[k] = -s.a[k];
    for (size_t k = 0; k < n; ++k)
        s.a[k * n + k] += 1.0;
    // [U; V] = [T1; R1'] A^-1
    for (size_t k = 0; k < nn; ++k) {
        s.uv[k] = top.Tt[k];
        s.uv[nn + k] = top.Rb[k];
    }
    detail::solve_right(s.a.data(), s.uv.data(), bottom.opaque ? n : 2 * n, n, s.piv);
    const double *U = s.uv.data(), *V = s.uv.data() + nn;
    // P = R2 T1', R = R1 + U P
    detail::mat_mul(bottom.Rt.data(), top.Tb.data(), s.p.data(), n, false);
    out.Rt = top.Rt;
    detail::mat_mul(U, s.p.data(), out.Rt.data(), n, true);
    if (bottom.opaque)
        return;
    s.w.resize(nn);
    // T = U T2
    detail::mat_mul(U, bottom.Tt.data(), out.Tt.data(), n, false);
    // R' = R2' + (T2' V) T2
    detail::mat_mul(bottom.Tb.data(), V, s.w.data(), n, false);
    out.Rb = bottom.Rb;
    detail::mat_mul(s.w.data(), bottom.Tt.data(), out.Rb.data(), n, true);
    // T' = T2' (T1' + V P)
    s.a = top.Tb;
    detail::mat_mul(V, s.p.data(), s.a.data(), n, true);
    detail::mat_mul(bottom.Tb.data(), s.a.data(), out.Tb.data(), n, false);
}

inline ScatteringMatrices add_layers(const ScatteringMatrices &top,
                                     const ScatteringMatrices &bottom) {
    ScatteringMatrices out;
    AddScratch s;
    add_layers(top, bottom, out, s);
    return out;
}

// Doubling (Jakob et al. 2014, section 5.2; docs/layered.md section 4): a
// homogeneous layer added to itself `times` times, thickness x 2^times.
inline void double_layer(ScatteringMatrices &layer, int times, AddScratch &s) {
    ScatteringMatrices next;
    for (int k = 0; k < times; ++k) {
        add_layers(layer, layer, next, s);
        std::swap(layer, next);
    }
}

// The energy that a layer returns and passes, per incident node of the top
// side, of order 0: E_a = sum_b (Rt[a][b] + Tt[a][b]) sqrt(q_b) / sqrt(q_a)
// (docs/layered.md section 5). The kernels are those of radiance arriving
// along wi (analytic.hpp's transmission carries Walter's eta^2 of solid-angle
// compression), so their integral over the outgoing directions is the energy
// on either side, without a factor of the indices.
inline std::vector<double> layer_albedo(const ScatteringMatrices &order0,
                                        const std::vector<double> &weights) {
    const size_t n = size_t(order0.n);
    std::vector<double> e(n, 0.0);
    for (size_t a = 0; a < n; ++a) {
        double sum = 0.0;
        for (size_t b = 0; b < n; ++b) {
            double v = order0.Rt[a * n + b];
            if (!order0.opaque)
                v += order0.Tt[a * n + b];
            sum += v * std::sqrt(weights[b]);
        }
        e[a] = sum / std::sqrt(weights[a]);
    }
    return e;
}

}  // namespace fbsdf
