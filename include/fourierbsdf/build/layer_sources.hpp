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

namespace detail {

// S[a][b] = w_m sqrt(q_a) A sqrt(q_b) of one block from the table's pairs
// (row node index row(a), column node index col(b)).
template <class Row, class Col>
inline void fill_block(const TableData &t, const Quadrature &q, int m, int rgb, Row row, Col col,
                       std::vector<double> &S) {
    const size_t h = q.nodes.size();
    const double w = order_weight(m);
    double sq[512];  // sqrt(q_b); make_layered's stacks have at most 256 per hemisphere
    if (h > 512)
        FBSDF_THROW Error("layer matrices: expected at most 512 nodes per hemisphere");
    for (size_t b = 0; b < h; ++b)
        sq[b] = std::sqrt(q.weights[b]);
    for (size_t a = 0; a < h; ++a)
        for (size_t b = 0; b < h; ++b)
            S[a * h + b] = w * sq[a] * sq[b] * pair_coefficient(t, row(a), col(b), rgb, m);
}

}  // namespace detail

// An interface's order m from its table projected on stack_nodes(q): all
// four blocks, or only Rt for an opaque one (a conductor).
inline void interface_matrices(const TableData &t, const Quadrature &q, int m, int rgb,
                               bool opaque, ScatteringMatrices &out) {
    const size_t h = q.nodes.size();
    out.resize(int(h), opaque);
    auto down = [h](size_t a) { return node_down(h, a); };
    auto up = [h](size_t a) { return node_up(h, a); };
    detail::fill_block(t, q, m, rgb, down, up, out.Rt);
    if (opaque)
        return;
    detail::fill_block(t, q, m, rgb, down, down, out.Tt);
    detail::fill_block(t, q, m, rgb, up, down, out.Rb);
    detail::fill_block(t, q, m, rgb, up, up, out.Tb);
}

// The quadrature guard (docs/layered.md section 5): an interface's discrete
// energy E_a = w_0 sum_b A_0(a, b) q_b (reflected plus transmitted) for light
// arriving at node a from above (side 0) or below (side 1). A microfacet
// interface returns at most what arrives, so E_a > 1 is the quadrature not
// resolving a narrow lobe; row_guard gives 1 / E_a there (1 elsewhere), the
// factor that scale_rows applies to that row of every order.
inline std::vector<double> row_guard(const TableData &t, const Quadrature &q, int rgb,
                                     bool opaque, int side, double *worst = nullptr) {
    const size_t h = q.nodes.size();
    std::vector<double> g(h, 1.0);
    if (opaque && side == 1)
        return g;
    for (size_t a = 0; a < h; ++a) {
        const size_t i = side == 0 ? node_down(h, a) : node_up(h, a);
        double e = 0.0;
        for (size_t b = 0; b < h; ++b) {
            e += q.weights[b] * pair_coefficient(t, i, side == 0 ? node_up(h, b) : node_down(h, b), rgb, 0);
            if (!opaque)
                e += q.weights[b] *
                     pair_coefficient(t, i, side == 0 ? node_down(h, b) : node_up(h, b), rgb, 0);
        }
        e *= order_weight(0);
        if (worst)
            *worst = std::max(*worst, e);
        if (e > 1.0)
            g[a] = 1.0 / e;
    }
    return g;
}

inline void scale_rows(ScatteringMatrices &s, const std::vector<double> &top,
                       const std::vector<double> &bottom) {
    const size_t n = size_t(s.n);
    for (size_t a = 0; a < n; ++a)
        for (size_t b = 0; b < n; ++b) {
            s.Rt[a * n + b] *= top[a];
            if (!s.opaque) {
                s.Tt[a * n + b] *= top[a];
                s.Rb[a * n + b] *= bottom[a];
                s.Tb[a * n + b] *= bottom[a];
            }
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
    if (L > 0.0)
        add_rank_one(d.Rt, l, l, (1.0 - tau) / L, q);
    if (Lb > 0.0)
        add_rank_one(d.Rb, lb, lb, std::max(0.0, 1.0 - ct * L / eta2) / Lb, q);
    if (ct > 0.0) {
        add_rank_one(d.Tt, l, lb, ct, q);
        add_rank_one(d.Tb, lb, l, ct / eta2, q);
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
    return d;
}

inline void add_matrices(ScatteringMatrices &s, const ScatteringMatrices &d) {
    const std::vector<double> *from[4] = {&d.Rt, &d.Tt, &d.Rb, &d.Tb};
    std::vector<double> *to[4] = {&s.Rt, &s.Tt, &s.Rb, &s.Tb};
    for (int k = 0; k < 4; ++k)
        for (size_t j = 0; j < from[k]->size() && j < to[k]->size(); ++j)
            (*to[k])[j] += (*from[k])[j];
}

// A Lambertian base: F = albedo |mu_o| / pi, order 0 only. Normalized by the
// quadrature's own 2 sum_b q_b x_b (1 up to its error) so that a white base
// returns exactly all light in the discrete system (docs/layered.md
// section 5, the white furnace).
inline void lambert_matrices(double albedo, const Quadrature &q, int m, ScatteringMatrices &out) {
    const size_t h = q.nodes.size();
    out.resize(int(h), true);
    if (m != 0)
        return;
    double norm = 0.0;
    for (size_t b = 0; b < h; ++b)
        norm += 2.0 * q.weights[b] * q.nodes[b];
    for (size_t a = 0; a < h; ++a)
        for (size_t b = 0; b < h; ++b)
            out.Rt[a * h + b] = 2.0 * kLayerPi * std::sqrt(q.weights[a] * q.weights[b]) * albedo *
                                q.nodes[b] / (kLayerPi * norm);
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
inline void medium_thin_matrices(const TableData *phase, const Quadrature &q, int m,
                                 double albedo, double dtau, ScatteringMatrices &out) {
    const size_t h = q.nodes.size();
    out.resize(int(h), false);
    const double w = order_weight(m);
    for (size_t a = 0; a < h; ++a) {
        const double xa = q.nodes[a];
        out.Tt[a * h + a] = out.Tb[a * h + a] = std::exp(-dtau / xa);
        if (!phase || albedo == 0.0)
            continue;
        for (size_t b = 0; b < h; ++b) {
            const double xb = q.nodes[b], s = w * std::sqrt(q.weights[a] * q.weights[b]) * albedo;
            const double gr = -std::expm1(-dtau * (1.0 / xa + 1.0 / xb)) * xb / (xa + xb);
            const double gt = a == b ? dtau * std::exp(-dtau / xa) / xa
                                     : (std::exp(-dtau / xb) - std::exp(-dtau / xa)) * xb / (xb - xa);
            const size_t hd = h;
            out.Rt[a * h + b] = s * gr * pair_coefficient(*phase, node_down(hd, a), node_up(hd, b), 0, m);
            out.Rb[a * h + b] = s * gr * pair_coefficient(*phase, node_up(hd, a), node_down(hd, b), 0, m);
            out.Tt[a * h + b] += s * gt * pair_coefficient(*phase, node_down(hd, a), node_down(hd, b), 0, m);
            out.Tb[a * h + b] += s * gt * pair_coefficient(*phase, node_up(hd, a), node_up(hd, b), 0, m);
        }
    }
}

// A medium of optical depth tau: the thin layer of depth tau / 2^k doubled k
// times, k the least with tau / 2^k <= dtau_max (docs/layered.md section 4).
// Returns k.
inline int medium_matrices(const TableData *phase, const Quadrature &q, int m, double albedo,
                           double tau, double dtau_max, ScatteringMatrices &out, AddScratch &s) {
    if (!phase || albedo == 0.0) {
        // No scattering: the unscattered light is exact at any depth.
        medium_thin_matrices(nullptr, q, m, 0.0, tau, out);
        return 0;
    }
    int k = 0;
    while (tau / std::ldexp(1.0, k) > dtau_max && k < 60)
        ++k;
    medium_thin_matrices(phase, q, m, albedo, std::ldexp(tau, -k), out);
    double_layer(out, k, s);
    return k;
}

}  // namespace fbsdf
