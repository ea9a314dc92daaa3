#pragma once

// Tables built in code for the tests, from closed forms whose Fourier series
// is finite, so that the table holds the lobe exactly (no truncation):
//
//   F(mu_i, phi_i, mu_o, phi_o) = R(i, o) * P(phi_s, phi_d)      (table convention, docs/api.md)
//
// R is given per node pair (so the doubled mu = 0 node has a side), P is a
// trigonometric polynomial sum_t amp_t cos(s_t phi_s + d_t phi_d). With R >= 0
// and P >= 0 (e.g. a Fejer kernel) the table is non-negative at the nodes.
//
// The tables of the core tests also vanish at mu_i = 0 and mu_o = 0 (R carries
// a factor |mu_i| |mu_o|): then the Catmull-Rom blend never mixes the two
// sides of the doubled zero node into a negative value, so the interpolated
// table is non-negative everywhere and sampling must match pdf exactly.
// Tables that ring are built in the ringing tests.

#include <cmath>
#include <functional>
#include <map>
#include <random>
#include <utility>
#include <vector>

#include <fourierbsdf/fourierbsdf.hpp>

namespace fbsdf_test {

using fbsdf::kPi;

struct Term {
    int s, d;    // cos(s phi_s + d phi_d); d may be negative
    double amp;
};

// Node positions: m nodes on [0, 1] (denser towards 1, where lobes are
// sharp), mirrored to [-1, 0] with 0 doubled when `both_sides`.
inline std::vector<float> make_nodes(int m, bool both_sides) {
    std::vector<float> pos(m);
    for (int k = 0; k < m; ++k) {
        double t = double(k) / (m - 1);
        pos[k] = float(std::sin(0.5 * kPi * t));
    }
    pos[0] = 0.0f;
    pos[m - 1] = 1.0f;
    if (!both_sides)
        return pos;
    std::vector<float> all;
    for (int k = m - 1; k >= 0; --k)
        all.push_back(-pos[k]);
    for (int k = 0; k < m; ++k)
        all.push_back(pos[k]);
    all[m - 1] = 0.0f;  // -0 -> 0: the doubled node
    return all;
}

// Side of node k: -1 for nodes < 0 and the first copy of a doubled 0, +1 otherwise.
inline int node_side(const std::vector<float> &nodes, size_t k) {
    if (nodes[k] < 0.0f)
        return -1;
    if (nodes[k] > 0.0f)
        return 1;
    return (k + 1 < nodes.size() && nodes[k + 1] == 0.0f) ? -1 : 1;
}

// Fejer kernel of order N in phi_d: 1 + sum_{d=1}^{N-1} 2 (1 - d/N) cos(d phi_d) >= 0.
inline std::vector<Term> fejer_terms(int N, double scale = 1.0) {
    std::vector<Term> t{{0, 0, scale}};
    for (int d = 1; d < N; ++d)
        t.push_back({0, d, scale * 2.0 * (1.0 - double(d) / N)});
    return t;
}

// Product of two term lists (cos a cos b = (cos(a+b) + cos(a-b)) / 2).
inline std::vector<Term> multiply(const std::vector<Term> &a, const std::vector<Term> &b) {
    std::vector<Term> r;
    for (const Term &x : a)
        for (const Term &y : b) {
            r.push_back({x.s + y.s, x.d + y.d, 0.5 * x.amp * y.amp});
            r.push_back({x.s - y.s, x.d - y.d, 0.5 * x.amp * y.amp});
        }
    return r;
}

inline double eval_terms(const std::vector<Term> &terms, double phi_s, double phi_d) {
    double v = 0;
    for (const Term &t : terms)
        v += t.amp * std::cos(t.s * phi_s + t.d * phi_d);
    return v;
}

struct LobeTable {
    std::vector<float> nodes;
    std::function<double(int i, int o)> radial;  // R at node pair (i, o), >= 0
    std::vector<Term> terms;                     // P
    int channels = 1;
    double r_over_y = 0.8, b_over_y = 0.3;       // 3-channel tables: R and B as multiples of Y
    float eta = 1.0f;

    // The TableData holding exactly R * P at every node pair.
    fbsdf::TableData data() const {
        // Fold the terms onto the stored half: d >= 0, and for d = 0 keep both s and -s.
        std::map<std::pair<int, int>, double> a;
        int K = 0, md = 1;
        for (const Term &t : terms) {
            int s = t.s, d = t.d;
            if (d < 0) {
                s = -s;
                d = -d;
            }
            a[{s, d}] += t.amp;
            K = std::max(K, std::abs(s));
            md = std::max(md, d + 1);
        }
        const int n = int(nodes.size()), ms = 2 * K + 1;
        fbsdf::TableData td;
        td.nodes = nodes;
        td.channels = channels;
        td.eta = eta;
        td.pairs.resize(size_t(n) * n);
        for (int i = 0; i < n; ++i)
            for (int o = 0; o < n; ++o) {
                double r = radial(i, o);
                if (r == 0.0)
                    continue;
                auto &p = td.pairs[size_t(i) * n + o];
                p.offset = uint32_t(td.coeffs.size());
                p.ms = uint32_t(ms);
                p.md = uint32_t(md);
                td.coeffs.resize(td.coeffs.size() + size_t(channels) * ms * md, 0.0f);
                float *c = td.coeffs.data() + p.offset;
                const double scale[3] = {1.0, r_over_y, b_over_y};
                for (int ch = 0; ch < channels; ++ch)
                    for (const auto &kv : a)
                        c[size_t(ch) * ms * md + size_t(kv.first.first + K) * md + kv.first.second] =
                            float(r * scale[ch] * kv.second);
            }
        return td;
    }
    fbsdf::Table table() const { return fbsdf::Table::from_data(data(), "<test table>"); }
};

// Reflection only, isotropic: a Gaussian ridge around the mirror cosine
// mu_o = -mu_i over a floor, times a Fejer kernel in phi_d.
inline LobeTable iso_reflection_table(int channels = 1, int order = 24) {
    LobeTable t;
    t.nodes = make_nodes(16, true);
    t.channels = channels;
    std::vector<float> x = t.nodes;
    t.radial = [x](int i, int o) {
        int si = node_side(x, i), so = node_side(x, o);
        if (si == so)
            return 0.0;  // transmission
        double d = double(x[o]) + double(x[i]);
        return std::fabs(x[i] * x[o]) * (0.1 + std::exp(-d * d / (2 * 0.2 * 0.2)));
    };
    t.terms = fejer_terms(order, 1.0 / order);
    return t;
}

// Reflection only, anisotropic: depends on phi_i and phi_o separately through
// (1 + b cos 2 phi_i) (1 + c cos 2 phi_o) times a Fejer kernel in phi_d.
inline LobeTable aniso_reflection_table(int channels = 3, int order = 16) {
    LobeTable t = iso_reflection_table(channels, order);
    // cos 2 phi_i = cos(phi_s - phi_d), cos 2 phi_o = cos(phi_s + phi_d).
    std::vector<Term> in{{0, 0, 1.0}, {1, -1, 0.5}};
    std::vector<Term> out{{0, 0, 1.0}, {1, 1, 0.4}};
    t.terms = multiply(multiply(in, out), fejer_terms(order, 1.0 / order));
    return t;
}

// Anisotropic with the largest order in phi_s a table may hold (|s| <=
// kMaxOrderS) on few nodes: (1 + 0.2 cos(kMaxOrderS phi_s)) times a Fejer
// kernel of order 8 in phi_d, so that the queries' per-s blocks hold
// 2 kMaxOrderS + 1 rows.
inline LobeTable max_order_s_table() {
    LobeTable t;
    t.nodes = make_nodes(4, true);
    std::vector<float> x = t.nodes;
    t.radial = [x](int i, int o) {
        return node_side(x, i) == node_side(x, o) ? 0.0 : std::fabs(x[i] * x[o]) + 0.1;
    };
    t.terms = multiply({{0, 0, 1.0}, {fbsdf::kMaxOrderS, 0, 0.2}}, fejer_terms(8, 1.0 / 8));
    return t;
}

// Reflection and transmission (eta = 1.5): a reflected and a refracted ridge,
// the refracted one weaker, times a Fejer kernel in phi_d.
inline LobeTable transmissive_table(int channels = 1, int order = 12) {
    LobeTable t;
    t.nodes = make_nodes(16, true);
    t.channels = channels;
    t.eta = 1.5f;
    std::vector<float> x = t.nodes;
    t.radial = [x](int i, int o) {
        int si = node_side(x, i), so = node_side(x, o);
        double mi = x[i], mo = x[o];
        if (si != so) {
            double d = mo + mi;
            return std::fabs(mi * mo) * (0.05 + 0.6 * std::exp(-d * d / (2 * 0.25 * 0.25)));
        }
        // Transmission: mu_o has the sign of mu_i; a ridge at the refracted cosine.
        double eta = si > 0 ? 1.5 : 1.0 / 1.5;
        double sin_t2 = (1 - mi * mi) / (eta * eta);
        double mt = sin_t2 < 1 ? std::sqrt(1 - sin_t2) * si : 0.0;
        double d = mo - mt;
        return std::fabs(mi * mo) * (0.02 + 0.4 * std::exp(-d * d / (2 * 0.25 * 0.25)));
    };
    t.terms = fejer_terms(order, 1.0 / order);
    return t;
}

inline double bilinear(double mu_i, double mu_o) {
    return 0.6 + 0.05 * mu_i + 0.1 * mu_o - 0.35 * mu_i * mu_o;
}

// Globally bilinear R (no doubled node), which the Catmull-Rom spline
// reproduces exactly: eval must equal the closed form between nodes too.
inline LobeTable bilinear_table(int channels = 1) {
    LobeTable t;
    t.nodes.clear();
    for (int k = 0; k < 13; ++k)
        t.nodes.push_back(float(-1.0 + 2.0 * k / 12.0 + (k % 3 == 1 ? 0.03 : 0.0)));
    t.nodes.front() = -1.0f;
    t.nodes.back() = 1.0f;
    t.channels = channels;
    std::vector<float> x = t.nodes;
    t.radial = [x](int i, int o) { return bilinear(x[i], x[o]); };
    std::vector<Term> in{{0, 0, 1.0}, {1, -1, 0.3}};
    t.terms = multiply(in, fejer_terms(6, 1.0 / 6));
    return t;
}

// The table as an f16 file holds it, kept as binary16 (LoadOptions), and the
// same values widened to float for the plain reference.
inline std::pair<fbsdf::Table, fbsdf::Table> as_f16(const fbsdf::Table &t) {
    fbsdf::FbsdfOptions o;
    o.precision = fbsdf::Precision::f16;
    const std::vector<unsigned char> b = fbsdf::encode_fbsdf(t, o);
    fbsdf::LoadOptions widen;
    widen.keep_f16 = false;
    return {fbsdf::decode_fbsdf(b.data(), b.size(), "<f16>"),
            fbsdf::decode_fbsdf(b.data(), b.size(), "<f16 widened>", widen)};
}

// The test table with each pair's columns cut to a pseudo-random count, so
// that rows of every length mod 8 (and under 8) meet in one query.
inline fbsdf::Table ragged(fbsdf::TableData d, unsigned seed) {
    std::mt19937 rng(seed);
    fbsdf::TableData r = d;
    r.coeffs.clear();
    for (auto &p : r.pairs) {
        if (p.ms == 0)
            continue;
        const int md = int(p.md), keep = 1 + int(rng() % unsigned(md));
        const size_t old = p.offset;
        p.offset = uint32_t(r.coeffs.size());
        for (int c = 0; c < d.channels; ++c)
            for (int s = 0; s < int(p.ms); ++s)
                for (int j = 0; j < keep; ++j)
                    r.coeffs.push_back(d.coeffs[old + (size_t(c) * p.ms + s) * md + j]);
        p.md = uint16_t(keep);
    }
    return fbsdf::Table::from_data(r, "<ragged test table>");
}

// Dirichlet kernel 1 + 2 sum_{d=1}^{N} cos(d phi_d) plus an offset, scaled:
// negative between its lobes (minimum about -0.22 (2N + 1) + offset).
inline std::vector<Term> dirichlet_terms(int N, double offset, double scale) {
    std::vector<Term> t{{0, 0, scale * (1.0 + offset)}};
    for (int d = 1; d <= N; ++d)
        t.push_back({0, d, scale * 2.0});
    return t;
}

// A table that rings (tests/test_ringing.cpp): a ridge of width 0.06 (nodes
// are ~0.1 apart) around the mirror cosine, and a weaker one in transmission
// when `both`, times a Dirichlet kernel.
inline LobeTable ringing_table(bool aniso, bool both, int channels) {
    LobeTable t;
    t.nodes = make_nodes(12, true);
    t.channels = channels;
    t.eta = 1.3f;
    std::vector<float> x = t.nodes;
    t.radial = [x, both](int i, int o) {
        const int si = node_side(x, i), so = node_side(x, o);
        const double mi = x[i], mo = x[o];
        if (si == so) {
            if (!both)
                return 0.0;
            const double d = mo - 0.8 * mi;
            return 0.3 * std::fabs(mi * mo) * (0.02 + std::exp(-d * d / (2 * 0.06 * 0.06)));
        }
        const double d = mo + mi;
        return std::fabs(mi * mo) * (0.02 + std::exp(-d * d / (2 * 0.06 * 0.06)));
    };
    t.terms = dirichlet_terms(7, 1.5, 1.0 / 15.0);
    if (aniso) {
        std::vector<Term> in{{0, 0, 1.0}, {1, -1, 0.5}};  // 1 + 0.5 cos 2 phi_i
        t.terms = multiply(in, t.terms);
    }
    return t;
}

}  // namespace fbsdf_test
