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
//
// Directions at which the output is wanted but the quadrature has no node
// (the grazing nodes of docs/layered.md section 7), `e` of them, carry no
// weight: a block's ExtraBlock holds light arriving along extra direction k
// as a row `from` (e x n: w_m A(e_k, b) sqrt(q_b)), light leaving along it
// as a column `to` (n x e: w_m sqrt(q_a) A(a, e_k)), `both` (e x e:
// w_m A(e_k, e_l)) and `delta` (e: the unscattered light along e_k, which
// the identity is on the nodes). Between two events only `delta` carries
// light along an extra direction (a smooth kernel gives a single direction
// no measure), so composition is
//   (X Y).from  = X.from Y + delta_X Y.from
//   (X Y).to    = X Y.to + X.to delta_Y
//   (X Y).both  = X.from Y.to + delta_X Y.both + X.both delta_Y
//   (X Y).delta = delta_X delta_Y.
// Empty vectors read as zero (a layer need not have every part).
struct ExtraBlock {
    std::vector<double> from, to, both, delta;
};

struct ScatteringMatrices {
    int n = 0;
    int e = 0;  // extra directions
    bool opaque = false;
    std::vector<double> Rt, Tt, Rb, Tb;
    ExtraBlock Rt_e, Tt_e, Rb_e, Tb_e;

    void resize(int nodes, bool is_opaque, int extra = 0) {
        n = nodes;
        e = extra;
        opaque = is_opaque;
        const size_t s = size_t(nodes) * size_t(nodes);
        Rt.assign(s, 0.0);
        Tt.assign(is_opaque ? 0 : s, 0.0);
        Rb.assign(is_opaque ? 0 : s, 0.0);
        Tb.assign(is_opaque ? 0 : s, 0.0);
        Rt_e = Tt_e = Rb_e = Tb_e = ExtraBlock();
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

// C += A B for row-major A (r x k) and B (k x c): the products of the extra
// parts, where r or c is the count of extra directions,
// and the rows of mat_mul past its blocks of four.
inline void mul_rect(const double *A, const double *B, double *C, size_t r, size_t k, size_t c) {
    for (size_t i = 0; i < r; ++i) {
        double *ci = C + i * c;
        for (size_t j = 0; j < k; ++j) {
            const double a = A[i * k + j];
            if (a == 0.0)
                continue;
            const double *b = B + j * c;
            for (size_t l = 0; l < c; ++l)
                ci[l] += a * b[l];
        }
    }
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
    mul_rect(A + i * n, B, C + i * n, n - i, n, n);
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

inline double *grown(std::vector<double> &v, size_t size) {
    if (v.empty())
        v.assign(size, 0.0);
    return v.data();
}

constexpr unsigned kExtraFrom = 1, kExtraTo = 2, kExtraBoth = 4, kExtraDelta = 8,
                   kExtraAll = 15;

// out += the `parts` of the extra parts of the composition X Y (the rules
// of ExtraBlock), X and Y the n x n matrices on the nodes (nullptr: zero).
inline void add_extra_product(const double *X, const ExtraBlock &Xe, const double *Y,
                              const ExtraBlock &Ye, size_t n, size_t e, unsigned parts,
                              ExtraBlock &out) {
    if (parts & kExtraFrom) {
        if (Y && !Xe.from.empty())
            mul_rect(Xe.from.data(), Y, grown(out.from, e * n), e, n, n);
        if (!Xe.delta.empty() && !Ye.from.empty()) {
            double *o = grown(out.from, e * n);
            for (size_t k = 0; k < e; ++k)
                for (size_t b = 0; b < n; ++b)
                    o[k * n + b] += Xe.delta[k] * Ye.from[k * n + b];
        }
    }
    if (parts & kExtraTo) {
        if (X && !Ye.to.empty())
            mul_rect(X, Ye.to.data(), grown(out.to, n * e), n, n, e);
        if (!Xe.to.empty() && !Ye.delta.empty()) {
            double *o = grown(out.to, n * e);
            for (size_t a = 0; a < n; ++a)
                for (size_t k = 0; k < e; ++k)
                    o[a * e + k] += Xe.to[a * e + k] * Ye.delta[k];
        }
    }
    if (parts & kExtraBoth) {
        if (!Xe.from.empty() && !Ye.to.empty())
            mul_rect(Xe.from.data(), Ye.to.data(), grown(out.both, e * e), e, n, e);
        if (!Xe.delta.empty() && !Ye.both.empty()) {
            double *o = grown(out.both, e * e);
            for (size_t k = 0; k < e; ++k)
                for (size_t l = 0; l < e; ++l)
                    o[k * e + l] += Xe.delta[k] * Ye.both[k * e + l];
        }
        if (!Xe.both.empty() && !Ye.delta.empty()) {
            double *o = grown(out.both, e * e);
            for (size_t k = 0; k < e; ++k)
                for (size_t l = 0; l < e; ++l)
                    o[k * e + l] += Xe.both[k * e + l] * Ye.delta[l];
        }
    }
    if ((parts & kExtraDelta) && !Xe.delta.empty() && !Ye.delta.empty()) {
        double *o = grown(out.delta, e);
        for (size_t k = 0; k < e; ++k)
            o[k] += Xe.delta[k] * Ye.delta[k];
    }
}

inline void add_extra(const ExtraBlock &d, ExtraBlock &out) {
    const std::vector<double> *from[4] = {&d.from, &d.to, &d.both, &d.delta};
    std::vector<double> *to[4] = {&out.from, &out.to, &out.both, &out.delta};
    for (int k = 0; k < 4; ++k) {
        if (from[k]->empty())
            continue;
        double *o = grown(*to[k], from[k]->size());
        for (size_t j = 0; j < from[k]->size(); ++j)
            o[j] += (*from[k])[j];
    }
}

inline bool has_extras(const ScatteringMatrices &s) {
    const ExtraBlock *b[4] = {&s.Rt_e, &s.Tt_e, &s.Rb_e, &s.Tb_e};
    for (const ExtraBlock *x : b)
        if (!x->from.empty() || !x->to.empty() || !x->both.empty() || !x->delta.empty())
            return true;
    return false;
}

}  // namespace detail

// Work space of add_layers, kept between calls (one per thread).
struct AddScratch {
    std::vector<double> a, uv, p, w;
    std::vector<size_t> piv;
    ExtraBlock z, u, v, pe, we, qe;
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
//
// The extra directions (ExtraBlock) follow from the same equations with
// A^-1 the series sum_k (R2 R1')^k of the extended composition: with
// Z = R2 R1' (no delta: reflections have none), its extra rows are those
// of X = T1 or R1' solved against A, (X.from + delta_X Z.from) A^-1; its
// columns X A^-1 Z.to + X.to, and X's `both` (X A^-1).from Z.to +
// delta_X Z.both + X.both (docs/layered.md section 7). They cost
// O(n^2 e) next to the n^3 of the nodes, and parts a layer does not have
// (empty) cost nothing.
inline void add_layers(const ScatteringMatrices &top, const ScatteringMatrices &bottom,
                       ScatteringMatrices &out, AddScratch &s) {
    if (top.n != bottom.n || top.e != bottom.e)
        FBSDF_THROW Error("add_layers: the layers have different quadratures");
    if (top.opaque) {
        out = top;  // nothing reaches the bottom layer
        return;
    }
    const size_t n = size_t(top.n), nn = n * n, e = size_t(top.e);
    out.resize(top.n, bottom.opaque, top.e);
    const bool extras = e > 0 && (detail::has_extras(top) || detail::has_extras(bottom));
    const bool r2 = !detail::is_zero(bottom.Rt), r1b = !detail::is_zero(top.Rb);
    // (nullptr: zero, for the extra parts' products)
    const double *R2 = r2 ? bottom.Rt.data() : nullptr, *R1b = r1b ? top.Rb.data() : nullptr;
    using detail::add_extra_product;
    using detail::kExtraAll;
    using detail::kExtraBoth;
    using detail::kExtraFrom;
    using detail::kExtraTo;
    // Z = R2 R1' on the extra directions, and the extra rows to solve.
    size_t eu = 0, ev = 0;
    if (extras) {
        s.z = ExtraBlock();
        add_extra_product(R2, bottom.Rt_e, R1b, top.Rb_e, n, e, kExtraAll, s.z);
        s.u = ExtraBlock();
        s.u.from = top.Tt_e.from;
        if (!top.Tt_e.delta.empty() && !s.z.from.empty()) {
            double *o = detail::grown(s.u.from, e * n);
            for (size_t k = 0; k < e; ++k)
                for (size_t b = 0; b < n; ++b)
                    o[k * n + b] += top.Tt_e.delta[k] * s.z.from[k * n + b];
        }
        s.v = ExtraBlock();
        s.v.from = top.Rb_e.from;
        eu = s.u.from.empty() ? 0 : e;
        ev = s.v.from.empty() || bottom.opaque ? 0 : e;
    }
    const double *U = top.Tt.data(), *V = top.Rb.data();
    if (r2 && r1b) {
        // A = I - R2 R1', [U; U.from; V; V.from] = [T1; ..; R1'; ..] A^-1
        detail::identity_minus_product(bottom.Rt.data(), top.Rb.data(), n, s.a);
        const size_t rows = bottom.opaque ? n + eu : 2 * n + eu + ev;
        s.uv.resize(rows * n);
        std::copy(top.Tt.begin(), top.Tt.end(), s.uv.begin());
        if (eu)
            std::copy(s.u.from.begin(), s.u.from.end(), s.uv.begin() + long(nn));
        if (!bottom.opaque) {
            std::copy(top.Rb.begin(), top.Rb.end(), s.uv.begin() + long(nn + eu * n));
            if (ev)
                std::copy(s.v.from.begin(), s.v.from.end(),
                          s.uv.begin() + long(2 * nn + eu * n));
        }
        detail::solve_right(s.a.data(), s.uv.data(), rows, n, s.piv);
        U = s.uv.data();
        V = s.uv.data() + nn + eu * n;
        if (eu)
            std::copy(s.uv.begin() + long(nn), s.uv.begin() + long(nn + eu * n),
                      s.u.from.begin());
        if (ev)
            std::copy(s.uv.begin() + long(2 * nn + eu * n),
                      s.uv.begin() + long(2 * nn + (eu + ev) * n), s.v.from.begin());
    }
    const double *Vx = r1b ? V : nullptr;  // (V = R1' A^-1 is zero with R1')
    if (extras) {
        s.u.delta = top.Tt_e.delta;
        if (!bottom.opaque) {
            // U's and V's columns and `both` (U A^-1 Z.to + T1.to, ...).
            s.u.to = top.Tt_e.to;
            s.u.both = top.Tt_e.both;
            s.v.to = top.Rb_e.to;
            s.v.both = top.Rb_e.both;
            ExtraBlock zt;
            zt.to = s.z.to;
            add_extra_product(U, s.u, nullptr, zt, n, e, kExtraTo | kExtraBoth, s.u);
            add_extra_product(Vx, s.v, nullptr, zt, n, e, kExtraTo | kExtraBoth, s.v);
            if (!top.Tt_e.delta.empty() && !s.z.both.empty()) {
                double *o = detail::grown(s.u.both, e * e);
                for (size_t k = 0; k < e; ++k)
                    for (size_t l = 0; l < e; ++l)
                        o[k * e + l] += top.Tt_e.delta[k] * s.z.both[k * e + l];
            }
        }
    }
    // P = R2 T1', R = R1 + U P
    out.Rt = top.Rt;
    if (r2) {
        s.p.resize(nn);
        detail::mat_mul(bottom.Rt.data(), top.Tb.data(), s.p.data(), n, false);
        detail::mat_mul(U, s.p.data(), out.Rt.data(), n, true);
    }
    const double *P = r2 ? s.p.data() : nullptr;
    if (extras) {
        s.pe = ExtraBlock();
        add_extra_product(R2, bottom.Rt_e, top.Tb.data(), top.Tb_e, n, e, kExtraAll, s.pe);
        out.Rt_e = top.Rt_e;
        add_extra_product(U, s.u, P, s.pe, n, e, kExtraFrom | kExtraTo | kExtraBoth, out.Rt_e);
    }
    if (bottom.opaque)
        return;
    // T = U T2
    detail::mat_mul(U, bottom.Tt.data(), out.Tt.data(), n, false);
    if (extras)
        add_extra_product(U, s.u, bottom.Tt.data(), bottom.Tt_e, n, e, kExtraAll, out.Tt_e);
    // R' = R2' + (T2' V) T2
    out.Rb = bottom.Rb;
    if (r1b) {
        s.w.resize(nn);
        detail::mat_mul(bottom.Tb.data(), V, s.w.data(), n, false);
        detail::mat_mul(s.w.data(), bottom.Tt.data(), out.Rb.data(), n, true);
    }
    if (extras) {
        s.we = ExtraBlock();
        add_extra_product(bottom.Tb.data(), bottom.Tb_e, Vx, s.v, n, e, kExtraAll, s.we);
        out.Rb_e = bottom.Rb_e;
        add_extra_product(r1b ? s.w.data() : nullptr, s.we, bottom.Tt.data(), bottom.Tt_e, n, e,
                          kExtraFrom | kExtraTo | kExtraBoth, out.Rb_e);
    }
    // T' = T2' (T1' + V P)
    s.a = top.Tb;
    if (r2 && r1b)
        detail::mat_mul(V, s.p.data(), s.a.data(), n, true);
    detail::mat_mul(bottom.Tb.data(), s.a.data(), out.Tb.data(), n, false);
    if (extras) {
        s.qe = top.Tb_e;
        add_extra_product(Vx, s.v, P, s.pe, n, e, kExtraAll, s.qe);
        add_extra_product(bottom.Tb.data(), bottom.Tb_e, s.a.data(), s.qe, n, e, kExtraAll,
                          out.Tb_e);
    }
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
    out.resize(layer.n, false, layer.e);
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
// A layer with Rb = Rt and Tb = Tt doubles by add_symmetric_twin (one with
// extra directions by add_layers).
inline void double_layer(ScatteringMatrices &layer, int times, AddScratch &s) {
    ScatteringMatrices next;
    const bool symmetric = !layer.opaque && layer.Rb == layer.Rt && layer.Tb == layer.Tt &&
                           !detail::has_extras(layer);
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
