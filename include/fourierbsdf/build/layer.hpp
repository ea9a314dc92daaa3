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

#include <algorithm>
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

// Whether an n x n matrix is all zero (a Lambert base beyond order 0, a
// medium without scattering) or diagonal (the unscattered light of a
// medium): the adding equations then lose their inverse or their products
// (add_layers).
inline bool is_zero(const std::vector<double> &A) {
    for (double v : A)
        if (v != 0.0)
            return false;
    return true;
}
inline bool is_diagonal(const double *A, size_t n) {
    for (size_t i = 0; i < n; ++i)
        for (size_t j = 0; j < n; ++j)
            if (i != j && A[i * n + j] != 0.0)
                return false;
    return true;
}

// C = A B (or C += A B) for n x n row-major matrices; C aliases neither.
// Blocks of four rows of C share each row of B (one load of B per four
// rows); a diagonal B scales the columns of A.
inline void mat_mul(const double *A, const double *B, double *C, size_t n, bool accumulate) {
    if (!accumulate)
        std::fill(C, C + n * n, 0.0);
    if (is_diagonal(B, n)) {
        for (size_t i = 0; i < n; ++i)
            for (size_t j = 0; j < n; ++j)
                C[i * n + j] += A[i * n + j] * B[j * n + j];
        return;
    }
    size_t i = 0;
    for (; i + 4 <= n; i += 4) {
        double *c0 = C + i * n, *c1 = c0 + n, *c2 = c1 + n, *c3 = c2 + n;
        const double *a0 = A + i * n, *a1 = a0 + n, *a2 = a1 + n, *a3 = a2 + n;
        for (size_t k = 0; k < n; ++k) {
            const double x0 = a0[k], x1 = a1[k], x2 = a2[k], x3 = a3[k];
            if (x0 == 0.0 && x1 == 0.0 && x2 == 0.0 && x3 == 0.0)
                continue;
            const double *b = B + k * n;
            for (size_t j = 0; j < n; ++j) {
                const double v = b[j];
                c0[j] += x0 * v;
                c1[j] += x1 * v;
                c2[j] += x2 * v;
                c3[j] += x3 * v;
            }
        }
    }
    for (; i < n; ++i) {
        double *c = C + i * n;
        for (size_t k = 0; k < n; ++k) {
            const double x = A[i * n + k];
            if (x == 0.0)
                continue;
            const double *b = B + k * n;
            for (size_t j = 0; j < n; ++j)
                c[j] += x * b[j];
        }
    }
}

// out = I - A B (n x n): the matrix of the inter-reflections of two layers.
inline void identity_minus_product(const double *A, const double *B, size_t n,
                                   std::vector<double> &out) {
    out.resize(n * n);
    mat_mul(A, B, out.data(), n, false);
    for (double &v : out)
        v = -v;
    for (size_t k = 0; k < n; ++k)
        out[k * n + k] += 1.0;
}

// X = B A^-1 for `rows` x n B (in place) and n x n A (destroyed): A = P L U
// by Gaussian elimination with partial pivoting (rows), then X P L U = B is
// solved for Y = X P L by Y U = B and X P by (X P) L = Y, each a sweep of
// row updates along the contiguous rows of U and L, and X from X P by
// swapping columns back.
inline void solve_right(double *A, double *B, size_t rows, size_t n, std::vector<size_t> &piv) {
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
            std::swap_ranges(A + k * n, A + k * n + n, A + p * n);
        const double inv = 1.0 / A[k * n + k];
        const double *u = A + k * n;
        for (size_t i = k + 1; i < n; ++i) {
            double *r = A + i * n;
            const double l = (r[k] *= inv);
            if (l == 0.0)
                continue;
            for (size_t j = k + 1; j < n; ++j)
                r[j] -= l * u[j];
        }
    }
    // Four rows of B at a time share each row of U and L.
    size_t r = 0;
    for (; r + 4 <= rows; r += 4) {
        double *x0 = B + r * n, *x1 = x0 + n, *x2 = x1 + n, *x3 = x2 + n;
        // y U = b: y_k = b_k / U_kk, then b_j -= y_k U_kj (j > k).
        for (size_t k = 0; k < n; ++k) {
            const double *u = A + k * n, d = 1.0 / u[k];
            const double y0 = (x0[k] *= d), y1 = (x1[k] *= d), y2 = (x2[k] *= d),
                         y3 = (x3[k] *= d);
            for (size_t j = k + 1; j < n; ++j) {
                const double v = u[j];
                x0[j] -= y0 * v;
                x1[j] -= y1 * v;
                x2[j] -= y2 * v;
                x3[j] -= y3 * v;
            }
        }
        // z L = y (L unit lower): z_k = y_k, then y_j -= z_k L_kj (j < k).
        for (size_t k = n; k-- > 1;) {
            const double *l = A + k * n;
            const double z0 = x0[k], z1 = x1[k], z2 = x2[k], z3 = x3[k];
            for (size_t j = 0; j < k; ++j) {
                const double v = l[j];
                x0[j] -= z0 * v;
                x1[j] -= z1 * v;
                x2[j] -= z2 * v;
                x3[j] -= z3 * v;
            }
        }
    }
    for (; r < rows; ++r) {
        double *x = B + r * n;
        for (size_t k = 0; k < n; ++k) {
            const double *u = A + k * n;
            const double y = (x[k] /= u[k]);
            for (size_t j = k + 1; j < n; ++j)
                x[j] -= y * u[j];
        }
        for (size_t k = n; k-- > 1;) {
            const double *l = A + k * n;
            const double z = x[k];
            for (size_t j = 0; j < k; ++j)
                x[j] -= z * l[j];
        }
    }
    // x = z P^T: the row swaps of the factorization, undone in reverse on
    // the columns.
    for (size_t k = n; k-- > 0;)
        if (piv[k] != k)
            for (size_t i = 0; i < rows; ++i)
                std::swap(B[i * n + k], B[i * n + piv[k]]);
}

}  // namespace detail

// Work space of add_layers, kept between calls (one per thread).
struct AddScratch {
    std::vector<double> a, uv, p, w;
    std::vector<size_t> piv;
};

// Adds layer `bottom` below layer `top` (the adding equations, Jakob et al.
// 2014 eq. 12; docs/layered.md section 4). With 1 = top, 2 = bottom,
// R1 = top.Rt, T1 = top.Tt, R1' = top.Rb, T1' = top.Tb and A = I - R2 R1':
//   R  = R1  + T1 A^-1 R2 T1'
//   T  = T1 A^-1 T2
//   R' = R2' + T2' R1' A^-1 T2
//   T' = T2' (T1' + R1' A^-1 R2 T1')
// (the last from (I - R1' R2)^-1 = I + R1' A^-1 R2). An opaque bottom gives
// an opaque result and needs only the first. Where R2 or R1' is zero, A = I
// and the terms through R2 or R1' vanish. `out` must be neither input.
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
    const bool r2 = !detail::is_zero(bottom.Rt), r1b = !detail::is_zero(top.Rb);
    const double *U = top.Tt.data(), *V = top.Rb.data();
    if (r2 && r1b) {
        // A = I - R2 R1', [U; V] = [T1; R1'] A^-1
        detail::identity_minus_product(bottom.Rt.data(), top.Rb.data(), n, s.a);
        s.uv.resize(2 * nn);
        std::copy(top.Tt.begin(), top.Tt.end(), s.uv.begin());
        std::copy(top.Rb.begin(), top.Rb.end(), s.uv.begin() + long(nn));
        detail::solve_right(s.a.data(), s.uv.data(), bottom.opaque ? n : 2 * n, n, s.piv);
        U = s.uv.data();
        V = s.uv.data() + nn;
    }
    // P = R2 T1', R = R1 + U P
    out.Rt = top.Rt;
    if (r2) {
        s.p.resize(nn);
        detail::mat_mul(bottom.Rt.data(), top.Tb.data(), s.p.data(), n, false);
        detail::mat_mul(U, s.p.data(), out.Rt.data(), n, true);
    }
    if (bottom.opaque)
        return;
    // T = U T2
    detail::mat_mul(U, bottom.Tt.data(), out.Tt.data(), n, false);
    // R' = R2' + (T2' V) T2
    out.Rb = bottom.Rb;
    if (r1b) {
        s.w.resize(nn);
        detail::mat_mul(bottom.Tb.data(), V, s.w.data(), n, false);
        detail::mat_mul(s.w.data(), bottom.Tt.data(), out.Rb.data(), n, true);
    }
    // T' = T2' (T1' + V P)
    s.a = top.Tb;
    if (r2 && r1b)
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

// A layer that is its own mirror image through its plane (Rb = Rt, Tb = Tt:
// a homogeneous medium with a phase function of the scattering angle alone)
// added to itself: A = I - R R, U = T A^-1, R + U R T and U T, half the
// products of add_layers.
inline void add_symmetric_twin(const ScatteringMatrices &layer, ScatteringMatrices &out,
                               AddScratch &s) {
    const size_t n = size_t(layer.n), nn = n * n;
    out.resize(layer.n, false);
    out.Rt = layer.Rt;
    if (detail::is_zero(layer.Rt)) {
        detail::mat_mul(layer.Tt.data(), layer.Tt.data(), out.Tt.data(), n, false);
    } else {
        detail::identity_minus_product(layer.Rt.data(), layer.Rt.data(), n, s.a);
        s.uv = layer.Tt;
        detail::solve_right(s.a.data(), s.uv.data(), n, n, s.piv);
        s.p.resize(nn);
        detail::mat_mul(layer.Rt.data(), layer.Tt.data(), s.p.data(), n, false);
        detail::mat_mul(s.uv.data(), s.p.data(), out.Rt.data(), n, true);
        detail::mat_mul(s.uv.data(), layer.Tt.data(), out.Tt.data(), n, false);
    }
    out.Rb = out.Rt;
    out.Tb = out.Tt;
}

// Doubling (Jakob et al. 2014, section 5.2; docs/layered.md section 4): a
// homogeneous layer added to itself `times` times, thickness x 2^times.
// A layer with Rb = Rt and Tb = Tt doubles by add_symmetric_twin.
inline void double_layer(ScatteringMatrices &layer, int times, AddScratch &s) {
    ScatteringMatrices next;
    const bool symmetric = !layer.opaque && layer.Rb == layer.Rt && layer.Tb == layer.Tt;
    for (int k = 0; k < times; ++k) {
        if (symmetric)
            add_symmetric_twin(layer, next, s);
        else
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
