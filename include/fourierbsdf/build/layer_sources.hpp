#pragma once

// The scattering matrices (layer.hpp) of one Fourier order of the layers a
// stack is made of (docs/layered.md section 3): interfaces from their
// projected tables (project.hpp on the stack's nodes), the Lambert base in
// closed form, and the thin starting layer of a Henyey-Greenstein medium
// (single scattering) that doubling thickens.

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "../detail/math/spline.hpp"
#include "../table_data.hpp"
#include "analytic.hpp"
#include "layer.hpp"
#include "layer_projection.hpp"
#include "quadrature.hpp"

namespace fbsdf {

// Coefficient of order m of RGB channel `rgb` (0, 1, 2) of pair (i, o) of an
// isotropic table: one channel is grey; three are Y, R, B, and green is
// recovered from the luminance (docs/representation.md section 2).
inline double pair_coefficient(const TableData &t, size_t i, size_t o, int rgb, int m) {
    const TableData::Pair &p = t.pairs[i * t.nodes.size() + o];
    if (int(p.md) <= m)
        return 0.0;
    const float *a = t.coeffs.data() + p.offset + size_t(m);
    const size_t md = p.md;
    if (t.channels == 1)
        return double(a[0]);
    const double Y = double(a[0]), R = double(a[md]), B = double(a[2 * md]);
    if (rgb == 0)
        return R;
    if (rgb == 2)
        return B;
    return (Y - 0.212671 * R - 0.072169 * B) / 0.715160;
}

// The highest order + 1 that a table stores (its largest md).
inline int table_orders(const TableData &t) {
    int m = 0;
    for (const TableData::Pair &p : t.pairs)
        m = std::max(m, int(p.md));
    return m;
}

// Which sides of a layer get their extra directions (ExtraBlock): light
// arriving or leaving above (Rt, Tt's rows, Tb's columns) and below.
constexpr unsigned kExtraAbove = 1, kExtraBelow = 2, kExtraSides = 3;

namespace detail {

// S[a][b] = w_m sqrt(q_a) A sqrt(q_b) of one block from the table's pairs
// (row(j), col(j): table node index of hemisphere direction j, extra
// directions first), and the extra parts of rows (`rows_x`) and columns
// (`cols_x`) along the extra directions, whose weight is 1.
template <class Row, class Col>
inline void fill_block(const TableData &t, const Quadrature &q, int m, int rgb, Row row, Col col,
                       std::vector<double> &S, ExtraBlock *x = nullptr, bool rows_x = false,
                       bool cols_x = false) {
    const size_t h = q.nodes.size(), e = q.extra.size();
    const double w = order_weight(m);
    double sq[512];  // sqrt(q_b); make_layered's stacks have at most 256 per hemisphere
    if (h > 512)
        FBSDF_THROW Error("layer matrices: expected at most 512 nodes per hemisphere");
    for (size_t b = 0; b < h; ++b)
        sq[b] = std::sqrt(q.weights[b]);
    for (size_t a = 0; a < h; ++a)
        for (size_t b = 0; b < h; ++b)
            S[a * h + b] = w * sq[a] * sq[b] * pair_coefficient(t, row(e + a), col(e + b), rgb, m);
    if (!x || e == 0)
        return;
    if (rows_x) {
        x->from.assign(e * h, 0.0);
        for (size_t k = 0; k < e; ++k)
            for (size_t b = 0; b < h; ++b)
                x->from[k * h + b] = w * sq[b] * pair_coefficient(t, row(k), col(e + b), rgb, m);
    }
    if (cols_x) {
        x->to.assign(h * e, 0.0);
        for (size_t a = 0; a < h; ++a)
            for (size_t k = 0; k < e; ++k)
                x->to[a * e + k] = w * sq[a] * pair_coefficient(t, row(e + a), col(k), rgb, m);
    }
    if (rows_x && cols_x) {
        x->both.assign(e * e, 0.0);
        for (size_t k = 0; k < e; ++k)
            for (size_t l = 0; l < e; ++l)
                x->both[k * e + l] = w * pair_coefficient(t, row(k), col(l), rgb, m);
    }
}

}  // namespace detail

// An interface's order m from its table projected on stack_nodes(q): all
// four blocks, or only Rt for an opaque one (a conductor); with q's extra
// directions on the sides `extra` (kExtraAbove, kExtraBelow).
inline void interface_matrices(const TableData &t, const Quadrature &q, int m, int rgb,
                               bool opaque, ScatteringMatrices &out,
                               unsigned extra = kExtraSides) {
    const size_t h = q.nodes.size(), H = h + q.extra.size();
    out.resize(int(h), opaque, int(q.extra.size()));
    auto down = [H](size_t a) { return node_down(H, a); };
    auto up = [H](size_t a) { return node_up(H, a); };
    const bool above = (extra & kExtraAbove) != 0, below = (extra & kExtraBelow) != 0;
    detail::fill_block(t, q, m, rgb, down, up, out.Rt, &out.Rt_e, above, above);
    if (opaque)
        return;
    detail::fill_block(t, q, m, rgb, down, down, out.Tt, &out.Tt_e, above, below);
    detail::fill_block(t, q, m, rgb, up, down, out.Rb, &out.Rb_e, below, below);
    detail::fill_block(t, q, m, rgb, up, up, out.Tb, &out.Tb_e, below, above);
}

// The weights c_j of the hemisphere's directions (hemisphere_directions)
// in the integral over mu of a table row's spline, int F dmu = sum_j c_j F_j
// (F = 0 on the doubled zero): how a made table integrates a row over the
// outgoing directions (docs/layered.md section 5).
inline std::vector<double> direction_weights(const Quadrature &q) {
    const std::vector<float> nodes = stack_nodes(q);
    const size_t H = q.nodes.size() + q.extra.size(), nt = nodes.size();
    std::vector<double> c(H), f(nt, 0.0), cum(nt);
    for (size_t j = 0; j < H; ++j) {
        f[node_down(H, j)] = 1.0;
        integrate_catmull_rom(nodes.data(), int(nt), f.data(), cum.data());
        // (The first guard's weight is slightly negative, the end derivative
        // taken across the fall to 0: at 0 it keeps a huge grazing value of
        // a near mirror from reading as a negative energy.)
        c[j] = std::max(0.0, cum[nt - 1]);
        f[node_down(H, j)] = 0.0;
    }
    return c;
}

// The energy of light arriving along each extra direction (side above: R =
// Rt_e, T = Tt_e; below: Rb_e, Tb_e) in S-space: the reflected part as the
// made table integrates it (direction_weights c, over the nodes and the
// extra directions), the transmitted part on the nodes, as the light that
// enters the stack, or as the table integrates it where that is more (a
// transmitted lobe the quadrature does not resolve; docs/layered.md
// section 5). Empty where R has no rows.
inline std::vector<double> extra_row_energy(const ExtraBlock &R, const ExtraBlock &T,
                                            const Quadrature &q, const std::vector<double> &c,
                                            int m = 0) {
    const size_t h = q.nodes.size(), e = q.extra.size();
    std::vector<double> E;
    if (R.from.empty() && T.from.empty())
        return E;
    E.assign(e, 0.0);
    const double w = order_weight(m) / (2.0 * kLayerPi);  // S = w_m A, albedo 2 pi int A
    auto table_rule = [&](const ExtraBlock &X, size_t k) {
        double r = 0.0;
        for (size_t b = 0; b < h && !X.from.empty(); ++b)
            r += c[e + b] * X.from[k * h + b] / std::sqrt(q.weights[b]);
        for (size_t l = 0; l < e && !X.both.empty(); ++l)
            r += c[l] * X.both[k * e + l];
        return r / w;
    };
    for (size_t k = 0; k < e; ++k) {
        double t = 0.0;
        for (size_t b = 0; b < h && !T.from.empty(); ++b)
            t += T.from[k * h + b] * std::sqrt(q.weights[b]);
        E[k] = table_rule(R, k) + std::max(t, T.from.empty() ? 0.0 : table_rule(T, k));
    }
    return E;
}

// The quadrature guard (docs/layered.md section 5): an interface's discrete
// energy E_a = w_0 sum_b A_0(a, b) q_b (reflected plus transmitted) for light
// arriving at node a from above (side 0) or below (side 1). A microfacet
// interface returns at most what arrives, so E_a > 1 is the quadrature not
// resolving a narrow lobe; row_guard gives 1 / E_a there (1 elsewhere), the
// factor that scale_rows applies to that row of every order.
// With q's extra directions the result has their factors first (the
// order of hemisphere_directions), from extra_row_energy: the reflected
// light as the table integrates it, the transmitted light on the nodes.
inline std::vector<double> row_guard(const TableData &t, const Quadrature &q, int rgb,
                                     bool opaque, int side, double *worst = nullptr) {
    const size_t h = q.nodes.size(), ne = q.extra.size(), H = h + ne;
    std::vector<double> g(H, 1.0);
    if (opaque && side == 1)
        return g;
    for (size_t a = 0; a < h; ++a) {
        const size_t i = side == 0 ? node_down(H, ne + a) : node_up(H, ne + a);
        double e = 0.0;
        for (size_t b = 0; b < h; ++b) {
            const size_t j = ne + b;
            e += q.weights[b] *
                 pair_coefficient(t, i, side == 0 ? node_up(H, j) : node_down(H, j), rgb, 0);
            if (!opaque)
                e += q.weights[b] *
                     pair_coefficient(t, i, side == 0 ? node_down(H, j) : node_up(H, j), rgb, 0);
        }
        e *= order_weight(0);
        if (worst)
            *worst = std::max(*worst, e);
        if (e > 1.0)
            g[ne + a] = 1.0 / e;
    }
    if (ne == 0)
        return g;
    ScatteringMatrices m0;
    interface_matrices(t, q, 0, rgb, opaque, m0, side == 0 ? kExtraAbove : kExtraBelow);
    const std::vector<double> c = direction_weights(q);
    const std::vector<double> E =
        side == 0 ? extra_row_energy(m0.Rt_e, m0.Tt_e, q, c)
                  : extra_row_energy(m0.Rb_e, m0.Tb_e, q, c);
    for (size_t k = 0; k < E.size(); ++k)
        if (E[k] > 1.0)
            g[k] = 1.0 / E[k];
    return g;
}

// Scales the rows of light arriving above by `top`, below by `bottom`
// (row_guard's factors, the extra directions first).
inline void scale_rows(ScatteringMatrices &s, const std::vector<double> &top,
                       const std::vector<double> &bottom) {
    const size_t n = size_t(s.n), e = top.size() - n;
    for (size_t a = 0; a < n; ++a)
        for (size_t b = 0; b < n; ++b) {
            s.Rt[a * n + b] *= top[e + a];
            if (!s.opaque) {
                s.Tt[a * n + b] *= top[e + a];
                s.Rb[a * n + b] *= bottom[e + a];
                s.Tb[a * n + b] *= bottom[e + a];
            }
        }
    if (e == 0)
        return;
    auto scale = [&](ExtraBlock &x, const std::vector<double> &f) {
        for (size_t j = 0; j < x.from.size(); ++j)
            x.from[j] *= f[j / n];
        for (size_t j = 0; j < x.to.size(); ++j)
            x.to[j] *= f[e + j / e];
        for (size_t j = 0; j < x.both.size(); ++j)
            x.both[j] *= f[j / e];
    };
    scale(s.Rt_e, top);
    if (!s.opaque) {
        scale(s.Tt_e, top);
        scale(s.Rb_e, bottom);
        scale(s.Tb_e, bottom);
    }
}

// Energy compensation (docs/layered.md section 5): what a single-scattering
// microfacet interface loses, put back as a symmetric rank-one lobe of
// order 0 per block, built from the interface's own discrete losses so that
// no row returns more than arrives and a non-absorbing interface returns
// exactly all of it. With l_a (l'_a) the loss of light arriving from above
// (below) at node a, in the energy of layer_albedo, and L = w_0 sum_b q_b x_b
// l_b, L' likewise, the added BSDFs are
//   reflection above   f = c_r  l_a  l_b       c_r  = (1 - tau) / L
//   reflection below   f = c_r' l'_a l'_b      c_r' = (1 - c_t L / eta^2) / L'
//   transmission down  f = c_t  l_a  l'_b      c_t  = tau / L'
//   transmission up    f = c_t  l'_a l_b / eta^2
// (reciprocal: reflection symmetric, transmission Walter's f / n_o^2 rule),
// whose rows add l_a and l'_a: c_r L + c_t L' = 1 and c_r' L' + c_t L / eta^2
// = 1. tau, the share of the lost light from above that goes down, is the
// interface's own transmitted share (cosine-weighted over the incident
// nodes), at most eta^2 L' / L so that c_r' >= 0. A multiply scattered
// path leaves the microsurface in a direction that has forgotten the
// incident one, which is what the rank-one (Kulla and Conty's) lobe
// assumes. The result is the order-0 matrices to add.
inline std::vector<double> row_losses(const std::vector<double> &R, const std::vector<double> &T,
                                      const Quadrature &q) {
    const size_t h = q.nodes.size();
    std::vector<double> l(h, 0.0);
    for (size_t a = 0; a < h; ++a) {
        double e = 0.0;
        for (size_t b = 0; b < h; ++b)
            e += (R[a * h + b] + (T.empty() ? 0.0 : T[a * h + b])) * std::sqrt(q.weights[b]);
        l[a] = std::max(0.0, 1.0 - e / std::sqrt(q.weights[a]));
    }
    return l;
}

// The rank-one block w_0 sqrt(q_a q_b) c u_a v_b x_b (order 0, S-space of
// layer.hpp) of the BSDF c u_a v_b.
inline void add_rank_one(std::vector<double> &S, const std::vector<double> &u,
                         const std::vector<double> &v, double c, const Quadrature &q) {
    const size_t h = q.nodes.size();
    S.resize(h * h, 0.0);
    for (size_t a = 0; a < h; ++a)
        for (size_t b = 0; b < h; ++b)
            S[a * h + b] += order_weight(0) * std::sqrt(q.weights[a] * q.weights[b]) * c * u[a] *
                            v[b] * q.nodes[b];
}

// The extra parts of that block that `shape` has (an interface's own), with
// u, v over the hemisphere's directions (extra directions first).
inline void add_rank_one_extra(ExtraBlock &X, const ExtraBlock &shape, const std::vector<double> &u,
                               const std::vector<double> &v, double c, const Quadrature &q) {
    const size_t h = q.nodes.size(), e = q.extra.size();
    const double w = order_weight(0) * c;
    if (!shape.from.empty()) {
        double *o = detail::grown(X.from, e * h);
        for (size_t k = 0; k < e; ++k)
            for (size_t b = 0; b < h; ++b)
                o[k * h + b] += w * std::sqrt(q.weights[b]) * u[k] * v[e + b] * q.nodes[b];
    }
    if (!shape.to.empty()) {
        double *o = detail::grown(X.to, h * e);
        for (size_t a = 0; a < h; ++a)
            for (size_t k = 0; k < e; ++k)
                o[a * e + k] += w * std::sqrt(q.weights[a]) * u[e + a] * v[k] * q.extra[k];
    }
    if (!shape.both.empty()) {
        double *o = detail::grown(X.both, e * e);
        for (size_t k = 0; k < e; ++k)
            for (size_t l = 0; l < e; ++l)
                o[k * e + l] += w * u[k] * v[l] * q.extra[l];
    }
}

// The lobes' outgoing factor v along the extra directions is scaled by
// min(1, L_v / L_v'), L_v its cosine moment on the nodes (the constants'
// normalization) and L_v' the same as the table integrates it over all its
// directions: where the nodes' losses are nearly nil (rows the quadrature
// guard held to 1) and the grazing ones are not, a lobe normalized on the
// nodes would put the grazing losses over L_v into the table's grazing
// columns. Elsewhere the two agree within the extra directions' share.
inline double extra_lobe_scale(const std::vector<double> &v, const Quadrature &q) {
    const std::vector<double> c = direction_weights(q), x = hemisphere_directions(q);
    const size_t e = q.extra.size();
    double nodes = 0.0, table = 0.0;
    for (size_t j = 0; j < x.size(); ++j) {
        table += c[j] * x[j] * v[j];
        if (j >= e)
            nodes += q.weights[j - e] * x[j] * v[j];
    }
    return table > nodes ? nodes / table : 1.0;
}

// The losses over the hemisphere's directions: the extra ones' from
// extra_row_energy (0 where the layer has none), then the nodes'.
inline std::vector<double> direction_losses(const std::vector<double> &nodes,
                                            const ExtraBlock &R, const ExtraBlock &T,
                                            const Quadrature &q) {
    const size_t e = q.extra.size();
    std::vector<double> l(e, 0.0);
    if (e > 0) {
        const std::vector<double> E = extra_row_energy(R, T, q, direction_weights(q));
        for (size_t k = 0; k < E.size(); ++k)
            l[k] = std::min(1.0, std::max(0.0, 1.0 - E[k]));
    }
    l.insert(l.end(), nodes.begin(), nodes.end());
    return l;
}

inline double cosine_moment(const std::vector<double> &l, const Quadrature &q) {
    double s = 0.0;
    for (size_t b = 0; b < l.size(); ++b)
        s += order_weight(0) * q.weights[b] * q.nodes[b] * l[b];
    return s;
}

// A dielectric's compensation from its order-0 matrices (row guard applied)
// and its relative index eta.
inline ScatteringMatrices dielectric_compensation(const ScatteringMatrices &order0,
                                                  const Quadrature &q, double eta) {
    const size_t h = q.nodes.size();
    ScatteringMatrices d;
    d.resize(int(h), false);
    const std::vector<double> l = row_losses(order0.Rt, order0.Tt, q),
                              lb = row_losses(order0.Rb, order0.Tb, q);
    const double L = cosine_moment(l, q), Lb = cosine_moment(lb, q);
    if (!(L > 0.0) && !(Lb > 0.0))
        return d;
    // The transmitted share of the single-scattered light from above.
    double tr = 0.0, all = 0.0;
    for (size_t a = 0; a < h; ++a)
        for (size_t b = 0; b < h; ++b) {
            const double w = std::sqrt(q.weights[a] * q.weights[b]) * q.nodes[a];
            tr += w * order0.Tt[a * h + b];
            all += w * (order0.Tt[a * h + b] + order0.Rt[a * h + b]);
        }
    double tau = all > 0.0 ? tr / all : 0.0;
    const double eta2 = eta * eta;
    if (!(Lb > 0.0))
        tau = 0.0;
    else if (L > 0.0)
        tau = std::min(tau, eta2 * Lb / L);
    const double ct = Lb > 0.0 ? tau / Lb : 0.0;
    const double cr = L > 0.0 ? (1.0 - tau) / L : 0.0,
                 crb = Lb > 0.0 ? std::max(0.0, 1.0 - ct * L / eta2) / Lb : 0.0;
    if (L > 0.0)
        add_rank_one(d.Rt, l, l, cr, q);
    if (Lb > 0.0)
        add_rank_one(d.Rb, lb, lb, crb, q);
    if (ct > 0.0) {
        add_rank_one(d.Tt, l, lb, ct, q);
        add_rank_one(d.Tb, lb, l, ct / eta2, q);
    }
    if (!q.extra.empty()) {
        // The same lobes along the extra directions, with their own losses.
        const std::vector<double> u = direction_losses(l, order0.Rt_e, order0.Tt_e, q),
                                  ub = direction_losses(lb, order0.Rb_e, order0.Tb_e, q);
        const double su = extra_lobe_scale(u, q), sub = extra_lobe_scale(ub, q);
        add_rank_one_extra(d.Rt_e, order0.Rt_e, u, u, cr * su, q);
        add_rank_one_extra(d.Rb_e, order0.Rb_e, ub, ub, crb * sub, q);
        // (one scale for both transmissions, which are each other's reciprocal)
        const double st = std::min(su, sub);
        add_rank_one_extra(d.Tt_e, order0.Tt_e, u, ub, ct * st, q);
        add_rank_one_extra(d.Tb_e, order0.Tb_e, ub, u, ct / eta2 * st, q);
    }
    return d;
}

// A conductor's compensation (opaque: reflection above). `white0`: the order-0
// reflection of the same microsurface with a perfect mirror's Fresnel
// (F = 1), whose losses l are the geometry's; the multiply scattered light
// meets the Fresnel reflectance at every bounce, so the lobe of the mirror,
// f = l_a l_b / L, is scaled by Kulla and Conty's
//   F_ms = F_avg^2 E_avg / (1 - F_avg (1 - E_avg)),
// F_avg and E_avg the cosine-weighted averages 2 int F mu dmu and
// 2 int E mu dmu (E = 1 - l) on the quadrature. F_ms <= 1, so the row adds at
// most the mirror's loss.
inline ScatteringMatrices conductor_compensation(const ScatteringMatrices &white0,
                                                 const Quadrature &q, double eta, double k) {
    const size_t h = q.nodes.size();
    ScatteringMatrices d;
    d.resize(int(h), true);
    const std::vector<double> l = row_losses(white0.Rt, std::vector<double>(), q);
    const double L = cosine_moment(l, q);
    if (!(L > 0.0))
        return d;
    double f_avg = 0.0, e_avg = 0.0;
    for (size_t a = 0; a < h; ++a) {
        f_avg += 2.0 * q.weights[a] * q.nodes[a] * analytic::fresnel_conductor(q.nodes[a], eta, k);
        e_avg += 2.0 * q.weights[a] * q.nodes[a] * (1.0 - l[a]);
    }
    const double f_ms = f_avg * f_avg * e_avg / (1.0 - f_avg * (1.0 - e_avg));
    add_rank_one(d.Rt, l, l, f_ms / L, q);
    if (!q.extra.empty()) {
        const std::vector<double> u = direction_losses(l, white0.Rt_e, ExtraBlock(), q);
        add_rank_one_extra(d.Rt_e, white0.Rt_e, u, u, f_ms / L * extra_lobe_scale(u, q), q);
    }
    return d;
}

inline void add_matrices(ScatteringMatrices &s, const ScatteringMatrices &d) {
    const std::vector<double> *from[4] = {&d.Rt, &d.Tt, &d.Rb, &d.Tb};
    std::vector<double> *to[4] = {&s.Rt, &s.Tt, &s.Rb, &s.Tb};
    for (int k = 0; k < 4; ++k)
        for (size_t j = 0; j < from[k]->size() && j < to[k]->size(); ++j)
            (*to[k])[j] += (*from[k])[j];
    detail::add_extra(d.Rt_e, s.Rt_e);
    if (!s.opaque) {
        detail::add_extra(d.Tt_e, s.Tt_e);
        detail::add_extra(d.Rb_e, s.Rb_e);
        detail::add_extra(d.Tb_e, s.Tb_e);
    }
}

// A Lambertian base: F = albedo |mu_o| / pi, order 0 only. Normalized by the
// quadrature's own 2 sum_b q_b x_b (1 up to its error) so that a white base
// returns exactly all light in the discrete system (docs/layered.md
// section 5, the white furnace).
// With `extra`, the extra directions too.
inline void lambert_matrices(double albedo, const Quadrature &q, int m, ScatteringMatrices &out,
                             bool extra = true) {
    const size_t h = q.nodes.size(), e = q.extra.size();
    out.resize(int(h), true, int(e));
    if (m != 0)
        return;
    double norm = 0.0;
    for (size_t b = 0; b < h; ++b)
        norm += 2.0 * q.weights[b] * q.nodes[b];
    const double c = 2.0 * albedo / norm;  // w_0 A / x_b
    for (size_t a = 0; a < h; ++a)
        for (size_t b = 0; b < h; ++b)
            out.Rt[a * h + b] = c * std::sqrt(q.weights[a] * q.weights[b]) * q.nodes[b];
    if (!extra || e == 0)
        return;
    const std::vector<double> one(h + e, 1.0);
    ExtraBlock all;
    all.from.resize(1);
    all.to.resize(1);
    all.both.resize(1);
    add_rank_one_extra(out.Rt_e, all, one, one, c / order_weight(0), q);
}

// The Henyey-Greenstein phase function as a model for project.hpp: its value
// p(cos theta) = (1 - g^2) / (4 pi (1 + g^2 - 2 g cos theta)^1.5) for every
// pair, with cos theta between the directions of travel -wi and wo
// (docs/layered.md section 3), in all three channels.
struct HenyeyGreensteinPhase {
    double g = 0.0;

    template <class V>
    std::array<double, 3> eval(const V &wi, const V &wo) const {
        const double li = std::sqrt(double(wi.x) * double(wi.x) + double(wi.y) * double(wi.y) +
                                    double(wi.z) * double(wi.z));
        const double lo = std::sqrt(double(wo.x) * double(wo.x) + double(wo.y) * double(wo.y) +
                                    double(wo.z) * double(wo.z));
        if (!(li > 0.0 && lo > 0.0))
            return {0.0, 0.0, 0.0};
        const double c =
            -(double(wi.x) * double(wo.x) + double(wi.y) * double(wo.y) +
              double(wi.z) * double(wo.z)) /
            (li * lo);
        const double d = 1.0 + g * g - 2.0 * g * c;
        const double p = (1.0 - g * g) / (4.0 * kLayerPi * d * std::sqrt(d));
        return {p, p, p};
    }
    bool isotropic() const { return true; }
    double table_eta() const { return 1.0; }
    double lobe_width() const { return std::max(0.05, 1.0 - std::fabs(g)); }
    std::array<double, 2> roughness() const { return {0.0, 0.0}; }
    std::string describe() const {
        std::ostringstream s;
        s.precision(9);
        s << "{\"model\": \"henyey-greenstein\", \"g\": " << g << "}";
        return s.str();
    }
};

// The thin layer of optical depth dtau of a medium of single-scattering
// albedo `albedo`, order m, from the phase function's table on
// stack_nodes(q): exact single scattering (docs/layered.md section 4)
//   reflection    A = albedo P_m (1 - exp(-dtau (1/x_a + 1/x_b))) x_b / (x_a + x_b)
//   transmission  A = albedo P_m (exp(-dtau/x_b) - exp(-dtau/x_a)) x_b / (x_b - x_a)
//                 (dtau exp(-dtau/x) / x at x_a = x_b), plus the unscattered
//                 exp(-dtau / x_a) on the diagonal of S.
// With phase == nullptr (orders the phase function does not have), only the
// unscattered light: R = 0, T = diag(exp(-dtau / x_a)).
// With `extra`, along q's extra directions too (their unscattered light
// exp(-dtau / x) as `delta`).
inline void medium_thin_matrices(const TableData *phase, const Quadrature &q, int m,
                                 double albedo, double dtau, ScatteringMatrices &out,
                                 bool extra = true) {
    const size_t h = q.nodes.size(), e = extra ? q.extra.size() : 0, ne = q.extra.size(),
                 H = h + ne;
    out.resize(int(h), false, int(ne));
    const double w = order_weight(m);
    const std::vector<double> x = hemisphere_directions(q);
    std::vector<double> wt(H, 1.0);
    for (size_t a = 0; a < h; ++a)
        wt[ne + a] = std::sqrt(q.weights[a]);
    // Light along direction j (hemisphere index) into j2, each block; j, j2
    // below ne - e are skipped (no extra directions wanted).
    ExtraBlock *xb[4] = {&out.Rt_e, &out.Tt_e, &out.Rb_e, &out.Tb_e};
    std::vector<double> *qq[4] = {&out.Rt, &out.Tt, &out.Rb, &out.Tb};
    if (e > 0)
        for (ExtraBlock *b : xb) {
            b->from.assign(e * h, 0.0);
            b->to.assign(h * e, 0.0);
            b->both.assign(e * e, 0.0);
        }
    auto put = [&](int bl, size_t j, size_t j2, double v) {
        if (j >= ne && j2 >= ne)
            (*qq[bl])[(j - ne) * h + (j2 - ne)] += v;
        else if (j < ne && j2 >= ne)
            xb[bl]->from[j * h + (j2 - ne)] += v;
        else if (j >= ne)
            xb[bl]->to[(j - ne) * e + j2] += v;
        else
            xb[bl]->both[j * e + j2] += v;
    };
    const size_t first = ne - e;
    for (size_t j = first; j < H; ++j) {
        const double xa = x[j], t = std::exp(-dtau / xa);
        if (j >= ne)
            out.Tt[(j - ne) * h + (j - ne)] = out.Tb[(j - ne) * h + (j - ne)] = t;
        if (!phase || albedo == 0.0)
            continue;
        for (size_t j2 = first; j2 < H; ++j2) {
            const double xb2 = x[j2], sc = w * wt[j] * wt[j2] * albedo;
            const double gr = -std::expm1(-dtau * (1.0 / xa + 1.0 / xb2)) * xb2 / (xa + xb2);
            const double gt = j == j2 ? dtau * std::exp(-dtau / xa) / xa
                                      : (std::exp(-dtau / xb2) - std::exp(-dtau / xa)) * xb2 /
                                            (xb2 - xa);
            put(0, j, j2,
                sc * gr * pair_coefficient(*phase, node_down(H, j), node_up(H, j2), 0, m));
            put(2, j, j2,
                sc * gr * pair_coefficient(*phase, node_up(H, j), node_down(H, j2), 0, m));
            put(1, j, j2,
                sc * gt * pair_coefficient(*phase, node_down(H, j), node_down(H, j2), 0, m));
            put(3, j, j2, sc * gt * pair_coefficient(*phase, node_up(H, j), node_up(H, j2), 0, m));
        }
    }
    if (e > 0) {
        out.Tt_e.delta.resize(e);
        for (size_t k = 0; k < e; ++k)
            out.Tt_e.delta[k] = std::exp(-dtau / x[k]);
        out.Tb_e.delta = out.Tt_e.delta;
    }
}

// A medium of optical depth tau: the thin layer of depth tau / 2^k doubled k
// times, k the least with tau / 2^k <= dtau_max (docs/layered.md section 4).
// Returns k.
inline int medium_matrices(const TableData *phase, const Quadrature &q, int m, double albedo,
                           double tau, double dtau_max, ScatteringMatrices &out, AddScratch &s,
                           bool extra = true) {
    if (!phase || albedo == 0.0) {
        // No scattering: the unscattered light is exact at any depth.
        medium_thin_matrices(nullptr, q, m, 0.0, tau, out, extra);
        return 0;
    }
    int k = 0;
    while (tau / std::ldexp(1.0, k) > dtau_max && k < 60)
        ++k;
    medium_thin_matrices(phase, q, m, albedo, std::ldexp(tau, -k), out, extra);
    double_layer(out, k, s);
    return k;
}

}  // namespace fbsdf
