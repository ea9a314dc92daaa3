#pragma once

// Projection of an analytic BSDF (analytic.hpp) onto the Fourier basis of
// docs/api.md: for every node pair (mu_i, mu_o) the model is sampled on a
// uniform azimuthal grid, transformed by FFT, and the series is cut to the
// tolerance (truncate.hpp). docs/make.md describes the choices.
//
//   fbsdf::ProjectOptions opt;            // automatic nodes and orders, tolerance 1e-3, RGB
//   fbsdf::analytic::Conductor gold;      // ... set parameters
//   fbsdf::Table t = fbsdf::Table::from_data(fbsdf::project(gold, opt));

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <cstdint>
#include <sstream>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "../error.hpp"
#include "../detail/math/fft.hpp"
#include "../table.hpp"
#include "truncate.hpp"
#include "../version.hpp"

namespace fbsdf {

struct ProjectOptions {
    int nodes = 0;            // total node count incl. the doubled 0 and the grazing guards
                              // (even, >= 4); 0 = automatic
    int max_order_d = 0;      // cap on md (columns d < md); 0 = automatic (kMaxOrderD)
    int max_order_s = 0;      // cap on K (|s| <= K) of anisotropic models; 0 = automatic
    double tolerance = 0.0;   // truncation error per pair, relative to the pair's reference
                              // (truncate.hpp, docs/format.md section 7); 0 = automatic
                              // (automatic_tolerance: 1e-3, 1e-4 for a dielectric)
    double floor = -1.0;      // floor of a pair's reference, share of its lobe's, in [0, 1];
                              // < 0 = automatic (automatic_floor: kReferenceFloor, 1e-4 for
                              // a dielectric)
    bool grazing_guards = true;  // nodes at mu = +-kGrazingGuard next to the doubled 0
                                 // (docs/make.md); false: the layout of fbsdf 1.x before it
    bool taper = true;  // pairs the order cap holds short of the tolerance are tapered
                        // (truncate.hpp, docs/format.md section 7); false: plain partial sums
    bool continuation = true;  // a model's eval_continued next to the jump where it ends
                               // (project(); docs/make.md, "What a table cannot follow");
                               // not with node_list
    int channels = 3;         // 3: Y, R, B; 1: Y
    // Explicit nodes (ascending in [-1, 1], 0 twice, docs/representation.md
    // section 5), overriding `nodes`: what the layering code (layered.hpp)
    // passes so that every interface of a stack shares its quadrature. A
    // projection on them is the layering's own (layer_projection.hpp): the
    // automatic floor is kReferenceFloor and there is no continuation, which
    // would add energy beyond the horizon to every interface of a stack.
    std::vector<float> node_list;
};

struct ProjectReport {
    double tolerance = 0.0;  // the tolerance used (ProjectOptions::tolerance or automatic)
    double floor = 0.0;      // the reference floor used (ProjectOptions::floor or automatic)
    int nodes = 0;
    int max_order_s = 0, max_order_d = 0;
    uint64_t coefficients = 0;
    double max_truncation_error = 0.0;  // max over pairs of the kept series' error bound
    double max_alias_estimate = 0.0;    // max over pairs of the unresolved tail / reference
    uint64_t model_evaluations = 0;
};

// Luminance of linear sRGB / Rec. 709 primaries; the inverse of the
// G = 1.39829 Y - 0.100913 B - 0.297375 R of docs/representation.md section 2.
inline double luminance(double r, double g, double b) {
    return 0.212671 * r + 0.715160 * g + 0.072169 * b;
}

// The automatic tolerance and reference floor (ProjectOptions::tolerance = 0,
// floor < 0, the defaults of `fbsdf make`): 1e-3 and kReferenceFloor for
// models without transmission; 2e-5 and 1e-4 for a dielectric (table_eta()
// != 1), whose transmitted lobes are narrow in the azimuth and reach far
// below their peak within the pairs that hold them (a narrow lobe's tails,
// the onset where the microfacets' transmission sets in): a pair's error is
// bounded relative to its peak over the azimuth (at least the floor's share
// of its lobe's), and an outside check of |table - model| / model
// (check_lobes' plain measure) counts those pairs (docs/make.md, "Per
// lobe", has the measured figures). Its automatic order cap (below) keeps
// the table small at that tolerance.
template <class Model>
double automatic_tolerance(const Model &model) {
    return model.table_eta() != 1.0 ? 2e-5 : 1e-3;
}
template <class Model>
double automatic_floor(const Model &model) {
    return model.table_eta() != 1.0 ? 1e-4 : kReferenceFloor;
}

// Nodes per hemisphere for a lobe of angular width `width` (radians, about
// alpha for reflection): about 7 nodes per width of polar angle (the node
// spacing is uniform in theta; docs/make.md has the measured errors). At
// least 32, so that the segments next to mu = 0, where the table falls to 0,
// stay within |mu| < 0.1; at most 200. A dielectric's at least
// kDielectricMinNodes: its transmitted lobes end at edges across mu (the
// microfacet horizon, where the model jumps to 0, and total internal
// reflection) that the node spline interpolates, and at alpha 0.5 a
// Beckmann interface's transmission needs them (docs/make.md, "Accuracy").
constexpr int kDielectricMinNodes = 40;
inline int automatic_nodes_per_hemisphere(double width, int minimum = 32) {
    double w = std::isfinite(width) && width > 0.0 ? width : 1.0;
    // (In double first: 11 / w overflows an int for w below 5e-9.)
    const double m = std::ceil(11.0 / w) + 1.0;
    return std::max(minimum, int(std::min(m, 200.0)));
}

// Anisotropic tables cost (2K + 1) md per pair and a 2D grid per pair, so
// their automatic choices are a budget (docs/make.md, "Cost"): nodes from the
// geometric mean roughness g (m = 11 / g + 1 as for isotropic lobes), at most
// 32 per hemisphere, and orders capped at K <= 24, md <= 192. Ask for more
// with ProjectOptions.
constexpr int kAnisotropicAutoMaxK = 24, kAnisotropicAutoMaxD = 192;
inline int automatic_nodes_per_hemisphere_anisotropic(const std::array<double, 2> &alpha) {
    double g = std::sqrt(std::max(1e-6, alpha[0]) * std::max(1e-6, alpha[1]));
    int m = int(std::ceil(11.0 / g)) + 1;
    return std::max(16, std::min(m, 32));
}

// The grazing guards (docs/make.md, "Grazing incidence"): two nodes on each
// side next to the doubled mu = 0, at kGrazingGuard and kGrazingGuard (1 +
// kGrazingGuardGap). The pairs on mu = 0 stay empty (SCATFUN's convention,
// which every reader's spline expects), so the table still falls to 0 next
// to the horizon, but only within |mu| < kGrazingGuard; and the narrow
// segment between the two guards keeps the spline on each side from seeing
// the other: the end derivative it takes across the doubled zero is scaled
// by the segment's width over the distance to the far guard (about
// kGrazingGuardGap), where without guards it is the full difference
// between the first node's value and 0.
constexpr double kGrazingGuard = 1e-4, kGrazingGuardGap = 1e-2;
// And a ladder of kGrazingLadder nodes halving the smallest Lobatto node
// (s/2, s/4, s/8): F carries |mu_o| and a spline segment from the guard to
// s interpolates F = |mu| f(mu) nearly by its chord, which makes f
// everywhere in it about f(s); with the ladder each segment is half the
// next one, and the error falls with the width (docs/make.md).
constexpr int kGrazingLadder = 3;

// Chebyshev-Lobatto nodes on each hemisphere: mu = cos(theta) with theta
// uniform in [0, pi/2] (dense near the pole, where a lobe is narrow in mu),
// so the node set is ascending with 0 twice (docs/representation.md section 5). With
// `grazing_guards` (and at least 4 nodes per hemisphere) the two nodes of
// each side nearest to 0 are the guards above, and the other
// per_hemisphere - 2 are Chebyshev-Lobatto nodes on per_hemisphere - 3
// intervals (the zero node among them).
inline std::vector<float> hemisphere_nodes(int per_hemisphere, bool grazing_guards = false) {
    const int m = std::max(2, per_hemisphere);
    const bool guards = grazing_guards && m >= 5 + kGrazingLadder;
    std::vector<float> pos(static_cast<size_t>(m));
    // Lobatto intervals (the zero among their nodes when there are no guards).
    const int intervals = guards ? m - 3 - kGrazingLadder : m - 1;
    for (int k = 0; k <= intervals && k < m; ++k)
        pos[size_t(k)] =
            k == intervals ? 0.0f : float(std::cos(0.5 * kPi * double(k) / double(intervals)));
    if (guards) {
        // Replacing the Lobatto zero: the ladder below the smallest Lobatto
        // node, the two guards, the zero.
        const double smallest = std::cos(0.5 * kPi * double(intervals - 1) / double(intervals));
        for (int k = 1; k <= kGrazingLadder; ++k)
            pos[size_t(intervals - 1 + k)] = float(std::ldexp(smallest, -k));
        pos[size_t(m - 3)] = float(kGrazingGuard * (1.0 + kGrazingGuardGap));
        pos[size_t(m - 2)] = float(kGrazingGuard);
        pos[size_t(m - 1)] = 0.0f;
    }
    std::vector<float> nodes;
    nodes.reserve(size_t(2 * m));
    for (int k = 0; k < m; ++k)
        nodes.push_back(-pos[size_t(k)]);
    for (int k = m - 1; k >= 0; --k)
        nodes.push_back(pos[size_t(k)]);
    nodes[size_t(m - 1)] = 0.0f;  // -0.0f -> 0.0f
    return nodes;
}

namespace detail {

struct Dir {
    double x, y, z;
};

// Azimuthal grids: cos and sin of the half angles pi j / N (the 2D grid
// needs (phi_s -+ phi_d) / 2) and of the full angles 2 pi j / N.
struct AngleGrid {
    std::vector<double> ch, sh, cf, sf;
    explicit AngleGrid(size_t n) : ch(n), sh(n), cf(n), sf(n) {
        for (size_t j = 0; j < n; ++j) {
            ch[j] = std::cos(kPi * double(j) / double(n));
            sh[j] = std::sin(kPi * double(j) / double(n));
            cf[j] = std::cos(kTwoPi * double(j) / double(n));
            sf[j] = std::sin(kTwoPi * double(j) / double(n));
        }
    }
};

// Caches of FFT plans and angle grids by log2 of the size. Both vectors are
// reserved for every size up front, so references stay valid as they grow.
class Projector {
public:
    Projector() {
        ffts_.reserve(64);
        grids_.reserve(64);
    }
    const FFT &fft(size_t n) {
        size_t k = 0;
        while ((size_t(1) << k) < n)
            ++k;
        if (ffts_.size() <= k)
            ffts_.resize(k + 1);
        if (ffts_[k].size() != n)
            ffts_[k] = FFT(n);
        return ffts_[k];
    }
    const AngleGrid &grid(size_t n) {
        size_t k = 0;
        while ((size_t(1) << k) < n)
            ++k;
        while (grids_.size() <= k)
            grids_.emplace_back(size_t(1) << grids_.size());
        return grids_[k];
    }

private:
    std::vector<FFT> ffts_;
    std::vector<AngleGrid> grids_;
};

// Models whose value ends at a jump that the table may blur on the side
// where they are 0 provide eval_continued (analytic::Dielectric: the horizon
// of a transmission's generalized half vector); others evaluate eval.
template <class Model, class = void>
struct HasContinuation : std::false_type {};
template <class Model>
struct HasContinuation<Model, decltype(void(std::declval<const Model &>().eval_continued(
                                  std::declval<const Dir &>(), std::declval<const Dir &>())))>
    : std::true_type {};

template <class Model>
inline std::array<double, 3> eval_model(const Model &model, const Dir &wi, const Dir &wo,
                                        bool continued) {
    if constexpr (HasContinuation<Model>::value) {
        if (continued)
            return model.eval_continued(wi, wo);
    }
    return model.eval(wi, wo);
}

// Table-convention angles to API-convention directions (docs/api.md):
// wi = (sin_i cos phi_i, sin_i sin phi_i, mu_i), wo = -(sin_o cos phi_o, ...).
template <class Model>
inline void eval_channels(const Model &model, double mu_i, double si, double ci_phi,
                          double si_phi, double mu_o, double so, double co_phi, double so_phi,
                          int channels, double *out, bool continued = false) {
    Dir wi{si * ci_phi, si * si_phi, mu_i};
    Dir wo{-so * co_phi, -so * so_phi, -mu_o};
    std::array<double, 3> rgb = eval_model(model, wi, wo, continued);
    out[0] = luminance(rgb[0], rgb[1], rgb[2]);
    if (channels == 3) {
        out[1] = rgb[0];
        out[2] = rgb[2];
    }
}

// kContinuedNodes: see project(). The test for 0 at every azimuth: 64
// azimuths of phi_d in [0, pi] (the model is even in phi_d).
constexpr int kContinuedNodes = 1;
template <class Model>
std::vector<char> continued_pairs(const Model &model, const std::vector<float> &nodes,
                                  uint64_t &evaluations) {
    const int n = int(nodes.size()), azimuths = 64;
    std::vector<char> nonzero(size_t(n) * size_t(n), 0), out(size_t(n) * size_t(n), 0);
    for (int i = 0; i < n; ++i)
        for (int o = 0; o < n; ++o) {
            const double mu_i = double(nodes[size_t(i)]), mu_o = double(nodes[size_t(o)]);
            if (mu_i == 0.0 || mu_o == 0.0)
                continue;
            const double s_i = std::sqrt(std::max(0.0, 1.0 - mu_i * mu_i)),
                         s_o = std::sqrt(std::max(0.0, 1.0 - mu_o * mu_o));
            for (int b = 0; b < azimuths && !nonzero[size_t(i) * size_t(n) + size_t(o)]; ++b) {
                const double phi = kPi * double(b) / double(azimuths - 1);
                double v[3];
                eval_channels(model, mu_i, s_i, 1.0, 0.0, mu_o, s_o, std::cos(phi),
                              std::sin(phi), 3, v);
                ++evaluations;
                nonzero[size_t(i) * size_t(n) + size_t(o)] = v[0] != 0.0 || v[1] != 0.0 ||
                                                             v[2] != 0.0;
            }
        }
    auto side = [&](int k) { return node_below(nodes.data(), n, k); };
    for (int i = 0; i < n; ++i)
        for (int o = 0; o < n; ++o) {
            if (nonzero[size_t(i) * size_t(n) + size_t(o)] || nodes[size_t(i)] == 0.0f ||
                nodes[size_t(o)] == 0.0f)
                continue;
            bool near = false;
            for (int k = -kContinuedNodes; k <= kContinuedNodes && !near; ++k) {
                const int o2 = o + k, i2 = i + k;
                near = (o2 >= 0 && o2 < n && side(o2) == side(o) &&
                        nonzero[size_t(i) * size_t(n) + size_t(o2)]) ||
                       (i2 >= 0 && i2 < n && side(i2) == side(i) &&
                        nonzero[size_t(i2) * size_t(n) + size_t(o)]);
            }
            out[size_t(i) * size_t(n) + size_t(o)] = near;
        }
    return out;
}

}  // namespace detail

// Projects `model` onto the basis. The model's eval(wi, wo) returns
// f * |wo.z| as RGB in the API convention; isotropic() says whether it
// depends on the azimuths only through their difference; table_eta(),
// roughness(), lobe_width() and describe() fill the table's fields.
template <class Model>
TableData project(const Model &model, const ProjectOptions &opt, ProjectReport *report = nullptr) {
    if (opt.channels != 1 && opt.channels != 3)
        FBSDF_THROW Error("project: channels: expected 1 or 3, got " +
                          std::to_string(opt.channels));
    if (!(opt.tolerance >= 0.0 && opt.tolerance < 1.0))
        FBSDF_THROW Error("project: tolerance: expected a value in (0, 1), or 0: automatic");
    const double tolerance = opt.tolerance > 0.0 ? opt.tolerance : automatic_tolerance(model);
    if (opt.nodes != 0 && (opt.nodes < 4 || opt.nodes % 2 != 0 || opt.nodes > 1024))
        FBSDF_THROW Error(
            "project: nodes: expected an even count in 4 .. 1024 (or 0: automatic), got " +
            std::to_string(opt.nodes));
    if (opt.max_order_d < 0 || opt.max_order_d > kMaxOrderD || opt.max_order_s < 0 ||
        opt.max_order_s > kMaxOrderS)
        FBSDF_THROW Error("project: max orders: expected 0 .. " + std::to_string(kMaxOrderS) +
                          " (phi_s) and 0 .. " + std::to_string(kMaxOrderD) + " (phi_d)");
    if (!(opt.floor <= 1.0))
        FBSDF_THROW Error("project: floor: expected a value in [0, 1], or < 0: automatic");
    const double floor = opt.floor >= 0.0        ? opt.floor
                         : opt.node_list.empty() ? automatic_floor(model)
                                                 : kReferenceFloor;
    if (!opt.node_list.empty()) {
        const std::vector<float> &v = opt.node_list;
        int zeros = 0;
        bool ok = v.size() >= 4 && v.size() <= 2048 && v.front() >= -1.0f && v.back() <= 1.0f;
        for (size_t k = 0; ok && k < v.size(); ++k) {
            zeros += v[k] == 0.0f ? 1 : 0;
            ok = k == 0 || v[k] > v[k - 1] || (v[k] == 0.0f && v[k - 1] == 0.0f);
        }
        if (!ok || zeros != 2)
            FBSDF_THROW Error("project: node_list: expected 4 .. 2048 ascending nodes in [-1, 1] "
                              "with 0 twice");
    }
    const int C = opt.channels;
    const bool iso = model.isotropic();
    // Automatic counts are of Lobatto nodes; the guards come on top.
    const int per_h =
        opt.nodes ? opt.nodes / 2
                  : (iso ? automatic_nodes_per_hemisphere(
                                   model.lobe_width(),
                                   model.table_eta() != 1.0 ? kDielectricMinNodes : 32)
                         : automatic_nodes_per_hemisphere_anisotropic(model.roughness())) +
                        (opt.grazing_guards ? 2 + kGrazingLadder : 0);
    TableData data;
    data.nodes =
        opt.node_list.empty() ? hemisphere_nodes(per_h, opt.grazing_guards) : opt.node_list;
    data.channels = C;
    data.eta = float(model.table_eta());
    data.alpha[0] = float(model.roughness()[0]);
    data.alpha[1] = float(model.roughness()[1]);
    const int n = int(data.nodes.size());
    data.pairs.resize(size_t(n) * size_t(n));

    // Automatic cap: the narrowest lobes (grazing pairs, order ~ 1 / (alpha mu))
    // and the kinks of total internal reflection (coefficients ~ d^-1.5) would
    // otherwise grow the grid to kMaxOrderD for little energy. 32 / alpha for
    // isotropic models: the pairs that need more (a dielectric's TIR kink and
    // the horizon of its transmission, which never converge in the L1 bound,
    // and a conductor's pairs with both directions grazing) run to the cap
    // whatever it is, and the taper of capped pairs (truncate.hpp) keeps
    // their error local; against each pair's own reference those pairs are
    // most of the table (a dielectric's 90 % at 256 / alpha, 128 / alpha
    // cost rough gold 0.2 a third more bytes) for per-lobe errors the lower
    // cap leaves unchanged (docs/make.md). Anisotropic budgets: below.
    const double width = std::isfinite(model.lobe_width()) && model.lobe_width() > 0.0
                             ? model.lobe_width()
                             : 1.0;
    const double cap_scale = iso ? 32.0 : 128.0;
    const int auto_md = int(std::min<double>(kMaxOrderD, std::ceil(cap_scale / width)));
    const int cap_md = opt.max_order_d ? opt.max_order_d
                       : iso           ? std::max(64, auto_md)
                                       : std::min(kAnisotropicAutoMaxD, std::max(64, auto_md));
    const int cap_K = iso ? 0 : (opt.max_order_s ? opt.max_order_s : kAnisotropicAutoMaxK);
    // Grids hold orders up to N/2 - 1; the largest are 2 (cap + 1) rounded up.
    const size_t max_nd = next_pow2(size_t(2 * cap_md + 2));
    const size_t max_ns = iso ? 1 : next_pow2(size_t(2 * cap_K + 2));
    // A grid resolves the series when the upper half of its orders holds
    // less than this share of the truncation budget (the aliased remainder
    // is smaller still for a decaying spectrum).
    const double resolve = 0.1 * tolerance;

    // The pairs sampled from eval_continued (a model with a continuation,
    // isotropic): those where the model is 0 at every azimuth but within
    // kContinuedNodes nodes, along their row or column on the same side, of a
    // pair where it is not. The Catmull-Rom segment across the jump then
    // ends at the model's continuation, so the model's side keeps its value
    // and the blur of the jump falls beyond it, where it adds about a node
    // segment's width of the value at the jump to the transmission (one
    // continued node, not two: half that energy for a little less accuracy
    // on the model's side; docs/make.md, "What a table cannot follow", has
    // the figures).
    detail::Projector proj;
    ProjectReport rep;
    std::vector<char> continued;
    if (iso && opt.continuation && opt.node_list.empty() && detail::HasContinuation<Model>::value)
        continued = detail::continued_pairs(model, data.nodes, rep.model_evaluations);
    rep.tolerance = tolerance;
    rep.floor = floor;
    rep.nodes = n;
    std::vector<std::complex<double>> x;
    std::vector<double> values;  // [c][a][b]
    std::vector<float> dense;    // [c][s+K][d]
    double peak[3], tail_s[3], tail_d[3];
    // Pairs on a mu = 0 node stay empty (value 0), the convention of SCATFUN
    // files: a spline segment next to 0 takes its end derivative across the
    // doubled node, so a value there that differs from the other side's
    // (reflection vs. transmission at mu_i = 0) would ring into both
    // hemispheres. F carries |wo.z| and vanishes at mu_o = 0 anyway. (The
    // grazing guards keep that fall to 0 within |mu| < kGrazingGuard.)
    //
    // Each row is projected first, every pair's full series kept; then the
    // pairs' references Q_c (pair_references: the pair's own peak, at least
    // `floor` of its lobe's) are exact, and each pair is cut against its own.
    struct Projected {
        int K = 0, D = 0;
        std::vector<float> a;  // [c][s+K][d]
    };
    std::vector<Projected> row(static_cast<size_t>(n));
    std::vector<double> row_peaks(size_t(n) * size_t(C)), refs(size_t(n) * size_t(C));
    for (int i = 0; i < n; ++i) {
        const double mu_i = double(data.nodes[size_t(i)]),
                     s_i = std::sqrt(std::max(0.0, 1.0 - mu_i * mu_i));
        size_t ns = iso ? 1 : 8, nd = 32;
        // While the row is projected the grids are resolved against an
        // estimate of each pair's reference: its grid's peak, at least
        // `floor |mu_o|` of its lobe's reference L (of F / |mu_o|) estimated
        // from below (the model at phi_d = 0, pi of every pair of the side
        // first, where lobes peak, then the peaks of the pairs projected so
        // far).
        double lobe_ref[2][3] = {{0.0, 0.0, 0.0}, {0.0, 0.0, 0.0}};
        for (int o = 0; o < n && mu_i != 0.0; ++o) {
            const double mu_o = double(data.nodes[size_t(o)]),
                         s_o = std::sqrt(std::max(0.0, 1.0 - mu_o * mu_o));
            if (mu_o == 0.0)
                continue;
            double *ref = lobe_ref[node_below(data.nodes.data(), n, o) ? 1 : 0];
            for (int a = 0; a < (iso ? 1 : 4); ++a)
                for (int b = 0; b < 2; ++b) {
                    const double hs = 0.25 * kPi * a, hd = 0.5 * kPi * b;  // half angles
                    double v[3];
                    detail::eval_channels(model, mu_i, s_i, std::cos(hs - hd), std::sin(hs - hd),
                                          mu_o, s_o, std::cos(hs + hd), std::sin(hs + hd), C, v);
                    ++rep.model_evaluations;
                    for (int c = 0; c < C; ++c)
                        ref[c] = std::max(ref[c], std::abs(v[c]) / std::abs(mu_o));
                }
        }
        std::fill(row_peaks.begin(), row_peaks.end(), 0.0);
        for (int o = 0; o < n; ++o) {
            Projected &pr = row[size_t(o)];
            pr.K = pr.D = 0;
            pr.a.clear();
            if (mu_i == 0.0 || data.nodes[size_t(o)] == 0.0f)
                continue;
            const double mu_o = double(data.nodes[size_t(o)]),
                         s_o = std::sqrt(std::max(0.0, 1.0 - mu_o * mu_o));
            double *ref = lobe_ref[node_below(data.nodes.data(), n, o) ? 1 : 0];
            const bool pair_continued =
                !continued.empty() && continued[size_t(i) * size_t(n) + size_t(o)];
            // Start from the previous pair's grid (neighbours are alike), halved
            // where that pair kept less than an eighth of it.
            for (;;) {
                values.assign(size_t(C) * ns * nd, 0.0);
                const detail::AngleGrid &gs = proj.grid(ns), &gd = proj.grid(nd);
                double v[3];
                // F(-phi_s, -phi_d) = F(phi_s, phi_d) (mirror symmetry): evaluate
                // one of each mirrored pair of grid points.
                for (size_t a = 0; a < ns; ++a)
                    for (size_t b = 0; b < nd; ++b) {
                        size_t ma = (ns - a) % ns, mb = (nd - b) % nd;
                        if (ma * nd + mb < a * nd + b)
                            continue;
                        double cpi, spi, cpo, spo;
                        if (iso) {
                            cpi = 1.0;
                            spi = 0.0;
                            cpo = gd.cf[b];
                            spo = gd.sf[b];
                        } else {
                            // phi_i = (phi_s - phi_d) / 2, phi_o = (phi_s + phi_d) / 2
                            double cs = gs.ch[a], ss = gs.sh[a], cd = gd.ch[b], sd = gd.sh[b];
                            cpi = cs * cd + ss * sd;
                            spi = ss * cd - cs * sd;
                            cpo = cs * cd - ss * sd;
                            spo = ss * cd + cs * sd;
                        }
                        detail::eval_channels(model, mu_i, s_i, cpi, spi, mu_o, s_o, cpo, spo, C,
                                              v, pair_continued);
                        ++rep.model_evaluations;
                        for (int c = 0; c < C; ++c) {
                            values[(size_t(c) * ns + a) * nd + b] = v[c];
                            values[(size_t(c) * ns + ma) * nd + mb] = v[c];
                        }
                    }
                const int K = int(ns / 2) - (iso ? 0 : 1), D = int(nd / 2);
                const int ms = 2 * K + 1;
                dense.assign(size_t(C) * size_t(ms) * size_t(D), 0.0f);
                const FFT &fs = proj.fft(ns), &fd = proj.fft(nd);
                const double norm = 1.0 / double(ns * nd);
                // Two channels per transform: the samples are real and mirror
                // symmetric, so the spectrum of each is real and even, and the
                // spectrum of u + i v has Re = U, Im = V.
                for (int c0 = 0; c0 < C; c0 += 2) {
                    const int nc = std::min(2, C - c0);
                    x.resize(ns * nd);
                    const double *u = values.data() + size_t(c0) * ns * nd;
                    const double *w = nc == 2 ? u + ns * nd : nullptr;
                    for (int c = c0; c < c0 + nc; ++c)
                        peak[c] = 0.0;
                    for (size_t k = 0; k < ns * nd; ++k) {
                        x[k] = std::complex<double>(u[k], w ? w[k] : 0.0);
                        peak[c0] = std::max(peak[c0], std::abs(u[k]));
                        if (w)
                            peak[c0 + 1] = std::max(peak[c0 + 1], std::abs(w[k]));
                    }
                    fft2d(fd, fs, x.data(), size_t(D));
                    for (int c = c0; c < c0 + nc; ++c) {
                        tail_s[c] = tail_d[c] = 0.0;
                        for (int s = -K; s <= K; ++s)
                            for (int d = 0; d < D; ++d) {
                                size_t r = size_t((s + int(ns)) % int(ns));
                                const std::complex<double> X = x[r * nd + size_t(d)];
                                // A[s,0] = c[s,0]; A[s,d>0] = 2 c[s,d] (the (-s,-d) twin).
                                double val =
                                    (c == c0 ? X.real() : X.imag()) * norm * (d ? 2.0 : 1.0);
                                dense[(size_t(c) * size_t(ms) + size_t(s + K)) * size_t(D) +
                                      size_t(d)] = float(val);
                                if (!iso && 2 * std::abs(s) >= int(ns / 2))
                                    tail_s[c] += std::abs(val);
                                if (2 * d >= int(nd / 2))
                                    tail_d[c] += std::abs(val);
                            }
                    }
                }
                // The pair's reference estimate (from below where it is the
                // lobe's share).
                double q[3] = {0.0, 0.0, 0.0};
                bool grow_s = false, grow_d = false;
                for (int c = 0; c < C; ++c) {
                    ref[c] = std::max(ref[c], peak[c] / std::abs(mu_o));
                    q[c] = std::max(peak[c], floor * std::abs(mu_o) * ref[c]);
                    grow_s = grow_s || tail_s[c] > resolve * q[c];
                    grow_d = grow_d || tail_d[c] > resolve * q[c];
                }
                grow_s = grow_s && ns < max_ns;
                grow_d = grow_d && nd < max_nd;
                if (!grow_s && !grow_d) {
                    for (int c = 0; c < C; ++c)
                        if (q[c] > 0.0)
                            rep.max_alias_estimate = std::max(
                                rep.max_alias_estimate, std::max(tail_s[c], tail_d[c]) / q[c]);
                    pr.K = K;
                    pr.D = D;
                    pr.a = dense;
                    pair_peaks(dense.data(), C, K, D,
                               row_peaks.data() + size_t(o) * size_t(C));
                    // The next pair's grid: from this one's block cut against
                    // the estimate.
                    PairTruncation keep =
                        truncate_pair(dense.data(), C, K, D, q, tolerance, cap_K, cap_md);
                    if (!iso && size_t(8 * (keep.K + 1)) < ns && ns > 8)
                        ns /= 2;
                    if (size_t(8 * keep.md) < nd && nd > 32)
                        nd /= 2;
                    break;
                }
                if (grow_s)
                    ns *= 2;
                if (grow_d)
                    nd *= 2;
            }
        }
        // Cut every pair against its exact reference Q_c(i, o).
        pair_references(row_peaks.data(), data.nodes.data(), n, C, floor, refs.data());
        for (int o = 0; o < n; ++o) {
            const Projected &pr = row[size_t(o)];
            if (pr.D == 0)
                continue;
            const double *ref = refs.data() + size_t(o) * size_t(C);
            PairTruncation keep =
                truncate_pair(pr.a.data(), C, pr.K, pr.D, ref, tolerance, cap_K, cap_md);
            TableData::Pair &p = data.pairs[size_t(i) * size_t(n) + size_t(o)];
            if (keep.md > 0) {
                if (data.coeffs.size() >
                    UINT32_MAX - uint64_t(C) * uint64_t(2 * keep.K + 1) * uint64_t(keep.md))
                    FBSDF_THROW Error("project: the table exceeds 2^32 coefficients");
                p.offset = uint32_t(data.coeffs.size());
                p.ms = uint16_t(2 * keep.K + 1);
                p.md = uint16_t(keep.md);
                append_block(pr.a.data(), C, pr.K, pr.D, keep, data.coeffs);
                if (opt.taper && capped_in_d(keep, tolerance, cap_md, pr.D))
                    taper_block(data.coeffs.data() + p.offset, C, keep, ref);
                rep.max_order_s = std::max(rep.max_order_s, keep.K);
                rep.max_order_d = std::max(rep.max_order_d, keep.md);
            }
            if (std::isfinite(keep.error))
                rep.max_truncation_error = std::max(rep.max_truncation_error, keep.error);
        }
    }
    rep.coefficients = data.coeffs.size();
    std::ostringstream meta;
    meta.precision(9);
    meta << "{\"generator\": \"fbsdf make\", \"version\": \"" << version_string
         << "\", \"model\": " << model.describe() << ", \"tolerance\": " << tolerance
         << ", \"reference_floor\": " << floor << ", \"grazing_guard\": "
         << (opt.grazing_guards && per_h >= 5 + kGrazingLadder ? kGrazingGuard : 0.0)
         << ", \"nodes\": " << n << ", \"channels\": " << C
         << ", \"max_truncation_error\": " << rep.max_truncation_error << "}";
    data.metadata = meta.str();
    if (report)
        *report = rep;
    return data;
}

}  // namespace fbsdf
