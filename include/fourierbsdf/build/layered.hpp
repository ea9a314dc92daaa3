#pragma once

// Layered materials by the adding-doubling method of Jakob et al. 2014
// (section 5): make_layered turns a Stack (layer_spec.hpp) into a table
// (docs/layered.md). Every interface is projected (project.hpp) on the
// stack's shared zenith quadrature (quadrature.hpp); then, one Fourier order
// at a time and in parallel over orders (they are independent), each
// layer's scattering matrices (layer_sources.hpp) are added from the bottom
// up (layer.hpp) and the result's coefficients are stored; last, every pair
// is truncated to the tolerance as project does (truncate.hpp). The output's
// nodes are the quadrature's and grazing ones below them, along which the
// adding runs on rectangular blocks (docs/layered.md section 7).
//
//   fbsdf::Stack s;
//   s.layers.push_back(fbsdf::parse_layer_spec("dielectric eta=1.5 alpha=0.1", 0));
//   s.layers.push_back(fbsdf::parse_layer_spec("lambert albedo=0.5", 1));
//   fbsdf::Table t = fbsdf::Table::from_data(fbsdf::make_layered(s, fbsdf::LayeredOptions()));

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <exception>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "../error.hpp"
#include "../table_data.hpp"
#include "../version.hpp"
#include "analytic.hpp"
#include "layer.hpp"
#include "layer_sources.hpp"
#include "layer_spec.hpp"
#include "project.hpp"
#include "quadrature.hpp"
#include "truncate.hpp"

namespace fbsdf {

struct LayeredOptions {
    int nodes = 0;       // quadrature nodes over both hemispheres (even, 8 .. 512); the table
                         // has nodes + 2 (0 twice) and the grazing nodes. 0: automatic
                         // (automatic_layered_nodes)
    int max_orders = 0;  // cap on the Fourier orders (md); 0: automatic
    double tolerance = 1e-3;  // per-pair truncation error of the table, as project's
    int channels = 3;         // 3: Y, R, B; 1: Y
    bool energy_compensation = false;  // put back what single-scattering interfaces lose
                                       // (docs/layered.md section 5)
    int threads = 0;                   // 0: std::thread::hardware_concurrency()
    double max_thin_depth = 1.0 / 1024.0;  // largest optical depth of doubling's start
    // Output nodes at grazing incidence besides the quadrature's (the
    // ladder and guards of fbsdf make: docs/layered.md section 7), so that
    // the table keeps its value as mu -> 0. false: the quadrature's nodes.
    bool grazing_nodes = true;
    // Pairs the order cap holds short of the tolerance are tapered (as
    // ProjectOptions::taper, truncate.hpp).
    bool taper = true;
};

struct LayeredReport {
    int quadrature_nodes = 0;  // n (the table has n + 2 + 2 grazing_nodes nodes)
    int grazing_nodes = 0;     // output nodes per hemisphere off the quadrature
    int orders = 0;            // Fourier orders added (the stack's non-zero ones, <= the cap)
    int order_cap = 0;         // the cap (max_orders or automatic)
    int max_order_d = 0;       // largest md kept in the table
    int channels_layered = 0;  // 1 (a grey stack) or 3 (R, G, B)
    int doublings = 0;         // most doublings of a medium
    int threads = 0;
    uint64_t coefficients = 0;
    double max_truncation_error = 0.0;
    double max_albedo = 0.0;  // largest energy albedo over incident directions and channels:
                              // max_albedo_nodes and the grazing nodes' (as the table
                              // integrates their rows)
    double max_albedo_nodes = 0.0;  // over the quadrature's nodes (the discrete system)
    double max_interface_energy = 0.0;  // largest discrete energy of an interface's row before
                                        // the quadrature guard (above 1: guarded)
    double seconds_projection = 0.0, seconds_adding = 0.0, seconds_output = 0.0,
           seconds_total = 0.0;
    // The per-order phase (seconds_adding, wall) split in thread-seconds (summed
    // over the threads): the layers' matrices, a medium's start and doublings,
    // the additions and the order's output.
    double thread_seconds_layers = 0.0, thread_seconds_doubling = 0.0,
           thread_seconds_adding = 0.0;
    uint64_t working_bytes = 0;  // the projected layers, the order buffer and the scratch
};

// The narrowest feature of a stack: the smallest alpha, or 1 - |g| of a medium.
inline double stack_width(const Stack &s) {
    double w = 1.0;
    for (const LayerSpec &l : s.layers) {
        if (l.kind == LayerKind::dielectric || l.kind == LayerKind::conductor)
            w = std::min(w, l.alpha);
        if (l.kind == LayerKind::medium && l.tau > 0.0)
            w = std::min(w, std::max(0.05, 1.0 - std::fabs(l.g)));
    }
    return w;
}

// Automatic sizes (docs/layered.md section 7): 12 / w quadrature nodes
// (120 for alpha = 0.1), 16 .. 400; order cap 27 / w (270 for 0.1), 32 .. 2048.
inline int automatic_layered_nodes(const Stack &s) {
    const int n = int(std::ceil(12.0 / stack_width(s)));
    return std::max(16, std::min(400, n + (n % 2)));
}
inline int automatic_layered_orders(const Stack &s) {
    return std::max(32, std::min(2048, int(std::ceil(27.0 / stack_width(s)))));
}

namespace detail {

// What one layer contributes: a projected table (interfaces, a medium's phase
// function) or closed forms (Lambert, the unscattered light of a medium).
struct LayerSource {
    LayerSpec spec;
    TableData table;
    bool has_table = false;
    int orders = 1;
    unsigned extra = 0;  // the sides with the extra directions (kExtraAbove, kExtraBelow)
    std::vector<double> guard[3][2];  // row_guard per RGB channel and side (interfaces)
    ScatteringMatrices compensation[3];  // order 0, per RGB channel (energy compensation)
    bool compensated = false;
    double max_interface_energy = 0.0;
};

inline double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The output's grazing directions below the quadrature's smallest node s,
// ascending: fbsdf make's two guards and its ladder s/8, s/4, s/2
// (project.hpp, docs/make.md "Grazing incidence"), as floats.
inline std::vector<double> grazing_directions(double smallest) {
    std::vector<double> x = {double(float(kGrazingGuard)),
                             double(float(kGrazingGuard * (1.0 + kGrazingGuardGap)))};
    for (int k = kGrazingLadder; k >= 1; --k)
        x.push_back(double(float(std::ldexp(smallest, -k))));
    return x;
}

}  // namespace detail

// The sides of layer l of a stack whose light along an extra direction the
// output needs (docs/layered.md section 7): between layers light travels
// along one only unscattered (ExtraBlock), so above where every layer above
// is a medium (the top layer always), below at the last layer of a
// transmitting stack. A medium reached from above keeps both sides.
inline unsigned layer_extra_sides(const Stack &s, size_t l, bool opaque) {
    bool reached = true;
    for (size_t k = 0; k < l; ++k)
        reached = reached && s.layers[k].kind == LayerKind::medium;
    unsigned sides = reached ? kExtraAbove : 0u;
    if (!opaque && l + 1 == s.layers.size())
        sides |= kExtraBelow;
    if (s.layers[l].kind == LayerKind::medium && reached)
        sides = kExtraSides;
    return sides;
}

namespace detail {

}  // namespace detail

inline TableData make_layered(const Stack &stack, const LayeredOptions &opt,
                              LayeredReport *report = nullptr) {
    const auto t_start = std::chrono::steady_clock::now();
    validate_stack(stack);
    if (opt.channels != 1 && opt.channels != 3)
        FBSDF_THROW Error("layered: channels: expected 1 or 3");
    if (!(opt.tolerance > 0.0 && opt.tolerance < 1.0))
        FBSDF_THROW Error("layered: tolerance: expected a value in (0, 1)");
    if (opt.nodes != 0 && (opt.nodes < 8 || opt.nodes > 512 || opt.nodes % 2 != 0))
        FBSDF_THROW Error("layered: nodes: expected an even count in 8 .. 512 (or 0: automatic)");
    if (opt.max_orders < 0 || opt.max_orders > kMaxOrderD)
        FBSDF_THROW Error("layered: max orders: expected 0 .. " + std::to_string(kMaxOrderD));
    if (!(opt.max_thin_depth > 0.0 && opt.max_thin_depth <= 1.0))
        FBSDF_THROW Error("layered: max_thin_depth: expected a value in (0, 1]");
    LayeredReport rep;
    const int n = opt.nodes ? opt.nodes : automatic_layered_nodes(stack);
    const int cap = opt.max_orders ? opt.max_orders : automatic_layered_orders(stack);
    const int threads = opt.threads > 0
                            ? opt.threads
                            : std::max(1, int(std::thread::hardware_concurrency()));
    rep.quadrature_nodes = n;
    rep.order_cap = cap;
    rep.threads = threads;

    // The shared quadrature, its nodes rounded to the table's floats, and
    // the output's grazing directions.
    Quadrature q = hemisphere_quadrature(n);
    for (double &x : q.nodes)
        x = double(float(x));
    if (opt.grazing_nodes)
        q.extra = detail::grazing_directions(q.nodes[0]);
    const size_t h = q.nodes.size(), ne = q.extra.size(), H = h + ne, nt = 2 * H + 2;
    const std::vector<float> nodes = stack_nodes(q);
    rep.grazing_nodes = int(ne);

    // Relative indices, grey or not, and the projections (in parallel).
    bool grey = true, opaque = false;
    double above = 1.0;
    std::vector<detail::LayerSource> src(stack.layers.size());
    for (size_t l = 0; l < stack.layers.size(); ++l) {
        LayerSpec s = stack.layers[l];
        if (s.kind == LayerKind::dielectric) {
            const double below = s.eta;
            s.eta = below / above;
            above = below;
        } else if (s.kind == LayerKind::conductor) {
            for (size_t c = 0; c < 3; ++c) {
                s.eta_rgb[c] /= above;
                s.k_rgb[c] /= above;
            }
        }
        grey = grey && s.grey();
        opaque = opaque || s.opaque();
        src[l].spec = s;
    }
    for (size_t l = 0; l < src.size(); ++l)
        src[l].extra = ne ? layer_extra_sides(stack, l, opaque) : 0u;
    const int C = grey ? 1 : 3;  // channels layered: grey stacks once
    const double eta_bottom = opaque ? 1.0 : above;
    rep.channels_layered = C;
    // Every table on the stack's quadrature, at a tenth of the table's
    // tolerance (docs/layered.md section 3); the rows of all layers share the
    // threads.
    QuadratureProjection po;
    po.tolerance = 0.1 * opt.tolerance;
    po.max_orders = std::min(cap, kMaxOrderD);
    const auto t_proj = std::chrono::steady_clock::now();
    for (detail::LayerSource &L : src) {
        const LayerSpec &s = L.spec;
        QuadratureProjection o = po;
        o.reciprocal = s.kind != LayerKind::medium;
        o.extra_above = (L.extra & kExtraAbove) != 0;
        o.extra_below = (L.extra & kExtraBelow) != 0;
        if (s.kind == LayerKind::dielectric) {
            analytic::Dielectric m;
            m.distribution = s.distribution;
            m.alpha = s.alpha;
            m.eta = s.eta;
            L.table = project_on_quadrature(m, q, o, threads);
        } else if (s.kind == LayerKind::conductor) {
            analytic::Conductor m;
            m.distribution = s.distribution;
            m.alpha_u = m.alpha_v = s.alpha;
            m.eta = s.eta_rgb;
            m.k = s.k_rgb;
            o.channels = s.grey() ? 1 : 3;
            o.blocks = 1;  // reflection from above only
            L.table = project_on_quadrature(m, q, o, threads);
        } else if (s.kind == LayerKind::medium && s.tau > 0.0) {
            HenyeyGreensteinPhase m;
            m.g = s.g;
            L.table = project_on_quadrature(m, q, o, threads);
        } else {
            continue;
        }
        L.has_table = true;
        L.orders = table_orders(L.table);
        if (s.kind != LayerKind::medium)
            for (int c = 0; c < (s.grey() ? 1 : 3); ++c)
                for (int side = 0; side < 2; ++side)
                    L.guard[c][side] = row_guard(L.table, q, c, s.opaque(), side,
                                                 &L.max_interface_energy);
        if (!opt.energy_compensation || s.kind == LayerKind::medium)
            continue;
        // The order-0 lobes that put back what the interface loses.
        L.compensated = true;
        if (s.kind == LayerKind::dielectric) {
            ScatteringMatrices m0;
            interface_matrices(L.table, q, 0, 0, false, m0, L.extra);
            scale_rows(m0, L.guard[0][0], L.guard[0][1]);
            L.compensation[0] = dielectric_compensation(m0, q, s.eta);
        } else {
            analytic::Conductor white;
            white.distribution = s.distribution;
            white.alpha_u = white.alpha_v = s.alpha;  // k = infinity: F = 1
            QuadratureProjection wo = po;
            wo.reciprocal = true;
            wo.blocks = 1;
            wo.extra_above = o.extra_above;
            const TableData w = project_on_quadrature(white, q, wo, threads);
            ScatteringMatrices w0;
            interface_matrices(w, q, 0, 0, true, w0, L.extra);
            const std::vector<double> g = row_guard(w, q, 0, true, 0), one(H, 1.0);
            scale_rows(w0, g, one);
            for (int c = 0; c < (s.grey() ? 1 : 3); ++c)
                L.compensation[c] = conductor_compensation(w0, q, s.eta_rgb[size_t(c)],
                                                           s.k_rgb[size_t(c)]);
        }
    }
    for (const detail::LayerSource &L : src)
        rep.max_interface_energy = std::max(rep.max_interface_energy, L.max_interface_energy);
    rep.seconds_projection = detail::seconds_since(t_proj);

    int M = 1;
    for (const detail::LayerSource &L : src)
        M = std::max(M, L.orders);
    M = std::min(M, cap);
    rep.orders = M;

    // The order buffer: per stored pair, [channel][order] (truncate.hpp's
    // layout with K = 0). Opaque stacks store the top reflection only.
    const int Cout = opt.channels;
    const size_t blocks = opaque ? 1 : 4, per_pair = size_t(Cout) * size_t(M);
    std::vector<float> dense(blocks * H * H * per_pair, 0.0f);
    std::vector<double> albedo_max(size_t(threads), 0.0), albedo_nodes(size_t(threads), 0.0);
    std::vector<int> doublings(size_t(threads), 0);
    std::vector<std::array<double, 3>> split(size_t(threads), {0.0, 0.0, 0.0});
    // 1 / the weight of a direction in S (layer.hpp): 1 / sqrt(q_a) on the
    // nodes, 1 along the extra directions; and the table's integration
    // weights, for the albedo along the extra directions.
    std::vector<double> inv_sqrt_weight(H, 1.0);
    for (size_t a = 0; a < h; ++a)
        inv_sqrt_weight[ne + a] = 1.0 / std::sqrt(q.weights[a]);
    const std::vector<double> out_weights = ne ? direction_weights(q) : std::vector<double>();
    struct Work {
        std::vector<ScatteringMatrices> layers;
        ScatteringMatrices acc, tmp;
        AddScratch scratch;
        std::vector<double> result;  // [rgb][block][a][b]
    };
    std::vector<Work> work;
    work.resize(size_t(threads));
    const auto t_add = std::chrono::steady_clock::now();
    detail::parallel_for(M, threads, [&](int m, int id) {
        Work &wk = work[size_t(id)];
        std::vector<ScatteringMatrices> &layers = wk.layers;
        ScatteringMatrices &acc = wk.acc, &tmp = wk.tmp;
        AddScratch &scratch = wk.scratch;
        std::vector<double> &result = wk.result;
        layers.resize(src.size());
        result.assign(size_t(C) * blocks * H * H, 0.0);
        const double w = order_weight(m);
        std::array<double, 3> &sp = split[size_t(id)];
        for (int rgb = 0; rgb < C; ++rgb) {
            for (size_t l = 0; l < src.size(); ++l) {
                const auto t0 = std::chrono::steady_clock::now();
                const detail::LayerSource &L = src[l];
                if (rgb > 0 && L.spec.grey())
                    continue;  // the same matrices as channel 0
                const LayerSpec &s = L.spec;
                if (s.kind == LayerKind::lambert)
                    lambert_matrices(s.albedo[size_t(rgb)], q, m, layers[l], L.extra != 0);
                else if (s.kind == LayerKind::medium) {
                    const TableData *phase = L.has_table && m < L.orders ? &L.table : nullptr;
                    const int k = medium_matrices(phase, q, m, s.albedo[size_t(rgb)], s.tau,
                                                  opt.max_thin_depth, layers[l], scratch,
                                                  L.extra != 0);
                    doublings[size_t(id)] = std::max(doublings[size_t(id)], k);
                    sp[1] += detail::seconds_since(t0);
                    continue;
                } else {
                    interface_matrices(L.table, q, m, rgb, s.opaque(), layers[l], L.extra);
                    scale_rows(layers[l], L.guard[rgb][0], L.guard[rgb][1]);
                    if (m == 0 && L.compensated)
                        add_matrices(layers[l],
                                     L.compensation[s.kind == LayerKind::dielectric ? 0 : rgb]);
                }
                sp[0] += detail::seconds_since(t0);
            }
            const auto t0 = std::chrono::steady_clock::now();
            acc = layers.back();
            for (size_t l = src.size() - 1; l-- > 0;) {
                add_layers(layers[l], acc, tmp, scratch);
                std::swap(acc, tmp);
            }
            if (m == 0) {
                // Energy albedo from above and (transmitting stacks) below:
                // on the nodes, of the discrete system; along the extra
                // directions, as the table integrates their rows.
                double &worst = albedo_max[size_t(id)], &nodes_worst = albedo_nodes[size_t(id)];
                for (double e : layer_albedo(acc, q.weights))
                    nodes_worst = std::max(nodes_worst, e);
                const ExtraBlock none;
                std::vector<double> ex = extra_row_energy(acc.Rt_e, none, q, out_weights);
                if (!acc.opaque) {
                    ScatteringMatrices below;
                    below.n = acc.n;
                    below.Rt = acc.Rb;
                    below.Tt = acc.Tb;
                    for (double e : layer_albedo(below, q.weights))
                        nodes_worst = std::max(nodes_worst, e);
                    const std::vector<double> tt = extra_row_energy(acc.Tt_e, none, q, out_weights),
                                              rb = extra_row_energy(acc.Rb_e, none, q, out_weights),
                                              tb = extra_row_energy(acc.Tb_e, none, q, out_weights);
                    for (size_t k = 0; k < ne; ++k) {
                        const double up = (ex.empty() ? 0.0 : ex[k]) + (tt.empty() ? 0.0 : tt[k]);
                        const double down = (rb.empty() ? 0.0 : rb[k]) + (tb.empty() ? 0.0 : tb[k]);
                        worst = std::max(worst, std::max(up, down));
                    }
                } else {
                    for (double e : ex)
                        worst = std::max(worst, e);
                }
            }
            // The blocks' BSDF coefficients on the hemisphere's directions.
            const std::vector<double> *mats[4] = {&acc.Rt, &acc.Tt, &acc.Rb, &acc.Tb};
            const ExtraBlock *xs[4] = {&acc.Rt_e, &acc.Tt_e, &acc.Rb_e, &acc.Tb_e};
            for (size_t bl = 0; bl < blocks; ++bl) {
                double *r = result.data() + (size_t(rgb) * blocks + bl) * H * H;
                const ExtraBlock &x = *xs[bl];
                for (size_t a = 0; a < h; ++a)
                    for (size_t b = 0; b < h; ++b)
                        r[(ne + a) * H + ne + b] = (*mats[bl])[a * h + b] *
                                                   inv_sqrt_weight[ne + a] *
                                                   inv_sqrt_weight[ne + b] / w;
                for (size_t k = 0; k < ne; ++k) {
                    for (size_t b = 0; b < h && !x.from.empty(); ++b)
                        r[k * H + ne + b] = x.from[k * h + b] * inv_sqrt_weight[ne + b] / w;
                    for (size_t a = 0; a < h && !x.to.empty(); ++a)
                        r[(ne + a) * H + k] = x.to[a * ne + k] * inv_sqrt_weight[ne + a] / w;
                    for (size_t l = 0; l < ne && !x.both.empty(); ++l)
                        r[k * H + l] = x.both[k * ne + l] / w;
                }
            }
            sp[2] += detail::seconds_since(t0);
        }
        // Y (and R, B) into the order buffer.
        const size_t plane = blocks * H * H;
        for (size_t k = 0; k < plane; ++k) {
            const double r = result[k], g = C == 3 ? result[plane + k] : r,
                         b = C == 3 ? result[2 * plane + k] : r;
            float *out = dense.data() + k * per_pair + size_t(m);
            out[0] = float(luminance(r, g, b));
            if (Cout == 3) {
                out[size_t(M)] = float(r);
                out[2 * size_t(M)] = float(b);
            }
        }
    });
    rep.seconds_adding = detail::seconds_since(t_add);
    for (size_t t = 0; t < size_t(threads); ++t) {
        rep.max_albedo_nodes = std::max(rep.max_albedo_nodes, albedo_nodes[t]);
        rep.max_albedo = std::max(rep.max_albedo, std::max(albedo_max[t], albedo_nodes[t]));
        rep.doublings = std::max(rep.doublings, doublings[t]);
        rep.thread_seconds_layers += split[t][0];
        rep.thread_seconds_doubling += split[t][1];
        rep.thread_seconds_adding += split[t][2];
    }

    // Truncation per pair against its own reference, at least kReferenceFloor
    // of its lobe's (pair_references, docs/format.md section 7), as project
    // does: a weak lobe (the reflection of a coating over a transmitting
    // stack) keeps the orders it needs. A pair's peak is taken as the larger
    // of |F(phi_d = 0)| and |F(pi)|, a lower bound, so the bound holds.
    const auto t_out = std::chrono::steady_clock::now();
    TableData data;
    data.nodes = nodes;
    data.channels = Cout;
    data.eta = float(eta_bottom);
    for (const LayerSpec &s : stack.layers)
        if (s.kind == LayerKind::dielectric || s.kind == LayerKind::conductor) {
            data.alpha[0] = data.alpha[1] = float(s.alpha);
            break;
        }
    data.pairs.resize(nt * nt);
    // Block bl, row a, column b -> table pair; rows of the table -> (block, a).
    auto table_row = [&](size_t bl, size_t a) {
        return bl < 2 ? node_down(H, a) : node_up(H, a);
    };
    auto table_col = [&](size_t bl, size_t b) {
        return bl == 0 || bl == 3 ? node_up(H, b) : node_down(H, b);
    };
    std::vector<double> peaks(nt * nt * size_t(Cout), 0.0);
    for (size_t bl = 0; bl < blocks; ++bl)
        for (size_t a = 0; a < H; ++a)
            for (size_t b = 0; b < H; ++b) {
                const float *p = dense.data() + ((bl * H + a) * H + b) * per_pair;
                const size_t i = table_row(bl, a), o = table_col(bl, b);
                for (int c = 0; c < Cout; ++c) {
                    double s0 = 0.0, s1 = 0.0;
                    for (int d = 0; d < M; ++d) {
                        s0 += double(p[size_t(c) * size_t(M) + size_t(d)]);
                        s1 += (d % 2 ? -1.0 : 1.0) * double(p[size_t(c) * size_t(M) + size_t(d)]);
                    }
                    peaks[(i * nt + o) * size_t(Cout) + size_t(c)] =
                        std::max(std::fabs(s0), std::fabs(s1));
                }
            }
    std::vector<double> refs(nt * nt * size_t(Cout), 0.0);
    for (size_t i = 0; i < nt; ++i)
        pair_references(peaks.data() + i * nt * size_t(Cout), data.nodes.data(), int(nt), Cout,
                        kReferenceFloor, refs.data() + i * nt * size_t(Cout));
    for (size_t bl = 0; bl < blocks; ++bl)
        for (size_t a = 0; a < H; ++a)
            for (size_t b = 0; b < H; ++b) {
                const float *p = dense.data() + ((bl * H + a) * H + b) * per_pair;
                const size_t i = table_row(bl, a), o = table_col(bl, b);
                PairTruncation keep = truncate_pair(p, Cout, 0, M,
                                                    &refs[(i * nt + o) * size_t(Cout)],
                                                    opt.tolerance, 0, M);
                rep.max_truncation_error = std::max(rep.max_truncation_error, keep.error);
                if (keep.md == 0)
                    continue;
                TableData::Pair &pr = data.pairs[i * nt + o];
                if (data.coeffs.size() > UINT32_MAX - per_pair)
                    FBSDF_THROW Error("layered: the table exceeds 2^32 coefficients");
                pr.offset = uint32_t(data.coeffs.size());
                pr.ms = 1;
                pr.md = uint16_t(keep.md);
                append_block(p, Cout, 0, M, keep, data.coeffs);
                // A pair the order cap holds short of the tolerance (its
                // last order above it: a lobe narrower in azimuth than the
                // orders resolve, both directions grazing) is tapered as
                // project tapers it, so that its series does not ring
                // (docs/layered.md section 5).
                if (opt.taper && M >= cap && keep.md == M)
                    taper_block(data.coeffs.data() + pr.offset, Cout, keep,
                                &refs[(i * nt + o) * size_t(Cout)]);
                rep.max_order_d = std::max(rep.max_order_d, keep.md);
            }
    rep.coefficients = data.coeffs.size();
    rep.seconds_output = detail::seconds_since(t_out);
    uint64_t bytes = uint64_t(dense.size()) * sizeof(float) +
                     uint64_t(threads) * (src.size() + 6) * 4 * H * H * sizeof(double);
    for (const detail::LayerSource &L : src)
        bytes += uint64_t(L.table.coeffs.size()) * sizeof(float) +
                 uint64_t(L.table.pairs.size()) * sizeof(TableData::Pair);
    rep.working_bytes = bytes;

    std::ostringstream meta;
    meta.precision(9);
    meta << "{\"generator\": \"fbsdf make layered\", \"version\": \"" << version_string
         << "\", \"layers\": " << describe_stack(stack) << ", \"quadrature_nodes\": " << n
         << ", \"grazing_nodes\": " << ne << ", \"orders\": " << M
         << ", \"tolerance\": " << opt.tolerance
         << ", \"channels\": " << Cout << ", \"energy_compensation\": "
         << (opt.energy_compensation ? "true" : "false")
         << ", \"max_truncation_error\": " << rep.max_truncation_error
         << ", \"max_albedo\": " << rep.max_albedo << "}";
    data.metadata = meta.str();
    rep.seconds_total = detail::seconds_since(t_start);
    if (report)
        *report = rep;
    if (rep.max_albedo > 1.005)
        FBSDF_THROW Error("layered: the stack's albedo reaches " + std::to_string(rep.max_albedo) +
                          " (above 1.005): the quadrature does not resolve it, try more --nodes");
    return data;
}

}  // namespace fbsdf
