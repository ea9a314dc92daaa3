#pragma once

// Truncation of a pair's Fourier series to a tolerance (docs/format.md
// section 7). For one node pair and channel c the series
//   F_c(phi_s, phi_d) = sum_{s=-K..K} sum_{d=0..md-1} A_c[s,d] cos(s phi_s + d phi_d)
// is cut to the rows |s| <= K' and columns d < m'. Every dropped term moves
// F_c by at most its |A|, so the change is bounded everywhere by
//   E_c = sum over dropped terms of |A_c[s,d]|.
// The truncation error of the pair is max_c E_c / Q_c, with Q_c the pair's
// reference (pair_references): its own peak |F_c| (pair_peaks), but at least
// `floor` times the largest peak of its lobe (the pairs of its row whose
// outgoing node lies on the same side, reflection or transmission), in
// terms of f = F / |mu_o|.
// truncate_pair keeps the smallest block (2K'+1) m' with that error <=
// tolerance.

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <vector>

#include "../error.hpp"
#include "../detail/math/fft.hpp"
#include "../table.hpp"

namespace fbsdf {

struct PairTruncation {
    int K = 0;             // rows s = -K .. K kept
    int md = 0;            // columns d = 0 .. md-1 kept (0: empty pair)
    double error = 0.0;    // max over channels of E_c / Q_c (0 when nothing was dropped)
    double dropped[3] = {0.0, 0.0, 0.0};  // E_c (channels beyond the table's: 0)
};

// Peak |F_c| of one pair's series for each channel, taken over a uniform
// grid of azimuths with at least 4 points per period of the highest order
// (N_s = next_pow2(4K + 4) in phi_s, N_d = next_pow2(4 md + 4) in phi_d),
// evaluated by one FFT. `a` points at channel 0 of a [c][s+K][d] block.
inline void pair_peaks(const float *a, int channels, int K, int md, double *peak) {
    for (int c = 0; c < channels; ++c)
        peak[c] = 0.0;
    if (md <= 0)
        return;
    const size_t ns = K > 0 ? next_pow2(size_t(4 * K + 4)) : 1, nd = next_pow2(size_t(4 * md + 4));
    const FFT fs(ns), fd(nd);
    std::vector<std::complex<double>> x(ns * nd);
    const int ms = 2 * K + 1;
    for (int c = 0; c < channels; ++c) {
        std::fill(x.begin(), x.end(), std::complex<double>(0.0, 0.0));
        const float *ac = a + size_t(c) * size_t(ms) * size_t(md);
        // cos(u) = (e^{iu} + e^{-iu}) / 2: each term lands on (s, d) and (-s, -d).
        for (int s = -K; s <= K; ++s)
            for (int d = 0; d < md; ++d) {
                double h = 0.5 * double(ac[(s + K) * md + d]);
                size_t r0 = size_t((s + int(ns)) % int(ns)), r1 = size_t((int(ns) - s) % int(ns));
                size_t c0 = size_t(d), c1 = size_t((int(nd) - d) % int(nd));
                x[r0 * nd + c0] += h;
                x[r1 * nd + c1] += h;
            }
        fft2d(fd, fs, x.data());
        double p = 0.0;
        for (const auto &v : x)
            p = std::max(p, std::abs(v.real()));
        peak[c] = p;
    }
}

// Chooses the block to keep. `a`: [c][s+K][d] for s = -K..K, d < md;
// `peak`: the reference Q_c per channel (pair_references); orders are capped by max_K and
// max_md (when the caps force a larger error than the tolerance, the error
// says so).
inline PairTruncation truncate_pair(const float *a, int channels, int K, int md,
                                    const double *peak, double tolerance, int max_K, int max_md,
                                    bool retry = true) {
    PairTruncation best;
    if (md <= 0)
        return best;
    const int ms = 2 * K + 1;
    max_K = std::max(0, std::min(max_K, K));
    max_md = std::max(0, std::min(max_md, md));
    // Row sums of |A| and the total per channel.
    std::vector<double> total(size_t(channels), 0.0), row(size_t(channels) * size_t(ms), 0.0);
    for (int c = 0; c < channels; ++c)
        for (int r = 0; r < ms; ++r) {
            double s = 0.0;
            for (int d = 0; d < md; ++d)
                s += std::abs(
                    double(a[(size_t(c) * size_t(ms) + size_t(r)) * size_t(md) + size_t(d)]));
            row[size_t(c) * size_t(ms) + size_t(r)] = s;
            total[size_t(c)] += s;
        }
    std::vector<double> kept_rows(size_t(channels), 0.0), col(size_t(channels) * size_t(md), 0.0);
    auto error_of = [&](int c, double dropped) {
        if (dropped <= 0.0)
            return 0.0;
        return peak[c] > 0.0 ? dropped / peak[c] : HUGE_VAL;
    };
    bool found = false;
    double best_area = 0.0;
    for (int k = 0; k <= max_K; ++k) {
        // Add rows s = -k and s = k to the kept set.
        auto add_row = [&](int r) {
            for (int c = 0; c < channels; ++c) {
                kept_rows[size_t(c)] += row[size_t(c) * size_t(ms) + size_t(r)];
                for (int d = 0; d < md; ++d)
                    col[size_t(c) * size_t(md) + size_t(d)] +=
                        std::abs(double(a[(size_t(c) * size_t(ms) + size_t(r)) * size_t(md) +
                                          size_t(d)]));
            }
        };
        add_row(K - k);
        if (k > 0)
            add_row(K + k);
        // Smallest m with every channel's dropped sum within tolerance.
        int m = max_md;
        std::vector<double> tail(size_t(channels), 0.0);  // sum over kept rows of columns >= m
        bool all_ok = true;
        for (int c = 0; c < channels; ++c) {
            for (int d = max_md; d < md; ++d)
                tail[size_t(c)] += col[size_t(c) * size_t(md) + size_t(d)];
            all_ok = all_ok && error_of(c, total[size_t(c)] - kept_rows[size_t(c)] +
                                               tail[size_t(c)]) <= tolerance;
        }
        if (all_ok) {
            while (m > 0) {
                bool next_ok = true;
                for (int c = 0; c < channels && next_ok; ++c) {
                    double t = tail[size_t(c)] + col[size_t(c) * size_t(md) + size_t(m) - 1];
                    next_ok = error_of(c, total[size_t(c)] - kept_rows[size_t(c)] + t) <= tolerance;
                }
                if (!next_ok)
                    break;
                --m;
                for (int c = 0; c < channels; ++c)
                    tail[size_t(c)] += col[size_t(c) * size_t(md) + size_t(m)];
            }
        }
        double err = 0.0;
        PairTruncation here;
        for (int c = 0; c < channels && c < 3; ++c) {
            here.dropped[c] =
                std::max(0.0, total[size_t(c)] - kept_rows[size_t(c)] + tail[size_t(c)]);
            err = std::max(err, error_of(c, here.dropped[c]));
        }
        here.K = m == 0 ? 0 : k;
        here.md = m;
        here.error = err;
        double area = m == 0 ? 0.0 : double(2 * k + 1) * m;
        if (all_ok && (!found || area < best_area)) {
            found = true;
            best_area = area;
            best = here;
        }
        if (found && best_area == 0.0)
            break;
        if (!found && k == max_K)
            best = here;  // the caps do not allow the tolerance
    }
    // The caps force a larger error: keep the smallest block that attains the
    // error of the whole capped block.
    if (!found && retry && std::isfinite(best.error))
        return truncate_pair(a, channels, K, md, peak, best.error * (1.0 + 1e-9), max_K, max_md,
                             false);
    if (best.md == 0)
        best.K = 0;
    return best;
}

// Copies the kept block (rows |s| <= keep.K, columns < keep.md) of a pair
// stored with K rows each side and md columns, appending to `out`.
inline void append_block(const float *a, int channels, int K, int md, const PairTruncation &keep,
                         std::vector<float> &out) {
    const int ms = 2 * K + 1;
    for (int c = 0; c < channels; ++c)
        for (int s = -keep.K; s <= keep.K; ++s)
            for (int d = 0; d < keep.md; ++d)
                out.push_back(a[(size_t(c) * size_t(ms) + size_t(s + K)) * size_t(md) + size_t(d)]);
}

// The taper of a capped projection (docs/format.md section 7; a conversion
// copies the coefficients it keeps and does not taper). When the order
// cap on d stops a pair short of its tolerance, the function has a feature
// the kept orders cannot resolve (the cusp where total internal reflection
// sets in, F ~ 1 - sqrt(cos - cos_c), whose coefficients fall as d^-1.5),
// and the plain partial sum rings across the whole azimuth with about the
// dropped sum's amplitude: at the weak end of the pair (the partial
// reflection next to the mirror direction, 1/25 of the totally reflected
// part) that ringing is larger than the value. An exponential filter
//   A'[s,d] = A[s,d] exp(-kTaperStrength (d / md)^kTaperPower)
// (spectral filtering of a truncated series) keeps the error local to the
// feature: the low orders keep their value (0.99 at d = md / 4) and the
// last ones fade out.
constexpr double kTaperStrength = 6.0, kTaperPower = 4.0;

// Applies the taper to a kept block ([c][s][d], keep.md columns, as
// append_block wrote it at `block`) and adds the change, sum |A - A'| per
// channel, to keep.dropped; keep.error becomes the bound of the whole change
// against the reference `ref` (the same measure as truncate_pair's).
inline void taper_block(float *block, int channels, PairTruncation &keep, const double *ref) {
    const size_t ms = size_t(2 * keep.K + 1), md = size_t(keep.md);
    double error = 0.0;
    for (int c = 0; c < channels; ++c) {
        double change = 0.0;
        for (size_t r = 0; r < ms; ++r)
            for (size_t d = 0; d < md; ++d) {
                float &a = block[(size_t(c) * ms + r) * md + d];
                const float w = float(
                    std::exp(-kTaperStrength * std::pow(double(d) / double(md), kTaperPower)));
                change += std::abs(double(a) - double(a * w));
                a *= w;
            }
        if (c < 3)
            keep.dropped[c] += change;
        const double total = c < 3 ? keep.dropped[c] : change;
        error = std::max(error, total > 0.0 ? (ref[c] > 0.0 ? total / ref[c] : HUGE_VAL) : 0.0);
    }
    keep.error = std::max(keep.error, error);
}

// Whether a kept block is one the taper is for: the cap on d (max_md, or
// the md of the full series when that is smaller) held it short of the
// tolerance.
inline bool capped_in_d(const PairTruncation &keep, double tolerance, int max_md, int md) {
    return keep.error > tolerance && keep.md > 0 && keep.md >= std::min(max_md, md);
}

// The floor of a pair's reference, as a share of its lobe's reference
// (docs/format.md section 7): pairs dimmer than this share of their lobe's
// brightest pair are cut to an error of `tolerance x floor` of that pair,
// not of their own peak (a lobe's far tail, the zeros beyond the horizon).
constexpr double kReferenceFloor = 1e-2;

// The side of node k: true for the lower one (mu < 0, and the first of a
// doubled mu = 0, the limit from below), false for the upper one.
inline bool node_below(const float *nodes, int n, int k) {
    return nodes[k] < 0.0f || (nodes[k] == 0.0f && k + 1 < n && nodes[k + 1] == 0.0f);
}

// The reference Q_c(i, o) of every pair of one row (docs/format.md section 7):
//   Q_c(i, o) = max(P_c(i, o), floor |mu_o| L_c(i, o)),
// P_c the pair's peak (pair_peaks) and L_c the lobe's reference, the largest
// P_c(i, o') / |mu_o'| over the columns o' on the side of o (mu_o < 0 or > 0;
// mu_o = -wo.z, so for an incidence from above those are reflection and
// transmission). The
// floor is a share of the BSDF value f = F / |wo.z|, not of F: pairs of a
// grazing column (F ~ |mu_o| f) are cut against what their f is worth.
// `row_peaks` and `refs`: [o][c] for the n pairs of the row.
inline void pair_references(const double *row_peaks, const float *nodes, int n, int channels,
                            double floor, double *refs) {
    double lobe[2][3] = {{0.0, 0.0, 0.0}, {0.0, 0.0, 0.0}};
    for (int o = 0; o < n; ++o) {
        const double mu = std::abs(double(nodes[o]));
        if (!(mu > 0.0))
            continue;  // a mu = 0 pair: F = 0 by its cosine
        for (int c = 0; c < channels && c < 3; ++c) {
            double &l = lobe[node_below(nodes, n, o) ? 1 : 0][c];
            l = std::max(l, row_peaks[size_t(o) * size_t(channels) + size_t(c)] / mu);
        }
    }
    for (int o = 0; o < n; ++o) {
        const double mu = std::abs(double(nodes[o]));
        for (int c = 0; c < channels; ++c) {
            const size_t k = size_t(o) * size_t(channels) + size_t(c);
            refs[k] = std::max(row_peaks[k], floor * mu *
                                                 lobe[node_below(nodes, n, o) ? 1 : 0][std::min(c, 2)]);
        }
    }
}

// Re-truncation of a whole table (`fbsdf convert`).
struct RetruncateOptions {
    double tolerance = 0.0;  // per-pair truncation error (relative to the pair's reference,
                             // pair_references); 0 keeps every non-zero term
    double floor = kReferenceFloor;  // floor of the reference, share of the lobe's
    int max_order_s = -1;    // cap on K (|s| <= K); -1: no cap
    int max_order_d = -1;    // cap on md (columns d < md); -1: no cap
    int channels = 0;        // 1: keep only Y; 0 or the table's count: keep all
};

// Peak |F_c| of every pair of a table (pair_peaks), [pair][channel].
inline std::vector<double> table_peaks(const Table &t) {
    const int n = t.node_count(), C = t.channels();
    std::vector<double> peaks(size_t(n) * size_t(n) * size_t(C), 0.0);
    std::vector<float> scratch;
    for (int i = 0; i < n; ++i)
        for (int o = 0; o < n; ++o) {
            const auto &p = t.pair(i, o);
            if (p.md)
                pair_peaks(t.pair_coeffs(p, scratch), C, int(p.ms / 2), int(p.md),
                           peaks.data() + (size_t(i) * size_t(n) + size_t(o)) * size_t(C));
        }
    return peaks;
}

// Q_c(i, o) for every pair of row i, [o][c] (pair_references).
inline std::vector<double> row_pair_references(const std::vector<double> &peaks,
                                               const float *nodes, int n, int channels, int i,
                                               double floor) {
    std::vector<double> refs(size_t(n) * size_t(channels), 0.0);
    pair_references(peaks.data() + size_t(i) * size_t(n) * size_t(channels), nodes, n, channels,
                    floor, refs.data());
    return refs;
}

// R_c(i): the largest pair peak of row i, per channel.
inline std::vector<double> row_references(const std::vector<double> &peaks, int n, int channels,
                                          int i) {
    std::vector<double> ref(size_t(channels), 0.0);
    for (int o = 0; o < n; ++o)
        for (int c = 0; c < channels; ++c)
            ref[size_t(c)] = std::max(ref[size_t(c)], peaks[(size_t(i) * size_t(n) + size_t(o)) *
                                                                size_t(channels) + size_t(c)]);
    return ref;
}

// The table cut to the options. `peaks` from table_peaks(t).
inline TableData retruncate(const Table &t, const RetruncateOptions &opt,
                            const std::vector<double> &peaks) {
    const int n = t.node_count(), C = t.channels();
    const int Cout = opt.channels == 1 ? 1 : C;
    if (opt.channels != 0 && opt.channels != 1 && opt.channels != C)
        FBSDF_THROW Error(t.name() + ": channels: can keep 1 (Y) or all " + std::to_string(C) +
                          ", not " + std::to_string(opt.channels));
    if (!(opt.tolerance >= 0.0 && opt.tolerance < 1.0))
        FBSDF_THROW Error("tolerance: expected a value in [0, 1)");
    TableData d;
    d.nodes = t.data().nodes;
    d.channels = Cout;
    d.eta = t.eta();
    d.alpha[0] = t.data().alpha[0];
    d.alpha[1] = t.data().alpha[1];
    d.metadata = t.metadata();
    d.pairs.resize(size_t(n) * size_t(n));
    std::vector<float> scratch;
    if (!(opt.floor >= 0.0 && opt.floor <= 1.0))
        FBSDF_THROW Error("floor: expected a value in [0, 1]");
    for (int i = 0; i < n; ++i) {
        const std::vector<double> refs =
            row_pair_references(peaks, t.nodes(), n, C, i, opt.floor);
        for (int o = 0; o < n; ++o) {
            const auto &p = t.pair(i, o);
            if (!p.md)
                continue;
            const int K = int(p.ms / 2), md = int(p.md);
            const int capK = opt.max_order_s < 0 ? K : opt.max_order_s;
            const int capD = opt.max_order_d < 0 ? md : opt.max_order_d;
            // Channels beyond Cout are dropped, so only the first Cout decide.
            const float *c = t.pair_coeffs(p, scratch);
            PairTruncation keep = truncate_pair(c, Cout, K, md,
                                                refs.data() + size_t(o) * size_t(C),
                                                opt.tolerance, capK, capD);
            if (!keep.md)
                continue;
            TableData::Pair &q = d.pairs[size_t(i) * size_t(n) + size_t(o)];
            q.offset = uint32_t(d.coeffs.size());
            q.ms = uint16_t(2 * keep.K + 1);
            q.md = uint16_t(keep.md);
            append_block(c, Cout, K, md, keep, d.coeffs);
        }
    }
    return d;
}

// What a conversion changed (docs/format.md section 7): for every node pair
// and kept channel, sum over all terms of |A_in - A_out| (A_out = 0 where a
// term was dropped), which bounds |F_in - F_out| at every azimuth of that
// pair; `max_relative` divides by the input pair's reference Q_c(i, o)
// (pair_references with the given floor, that of the conversion).
struct ConversionError {
    double max_relative = 0.0;
    double max_absolute = 0.0;
};

inline ConversionError conversion_error(const Table &in, const Table &out,
                                        const std::vector<double> &peaks_in,
                                        double floor = kReferenceFloor) {
    ConversionError e;
    const int n = in.node_count(), C = out.channels(), Cin = in.channels();
    if (out.node_count() != n || C > Cin)
        FBSDF_THROW Error("conversion_error: tables do not correspond");
    std::vector<float> scratch_in, scratch_out;
    for (int i = 0; i < n; ++i) {
        const std::vector<double> refs =
            row_pair_references(peaks_in, in.nodes(), n, Cin, i, floor);
        for (int o = 0; o < n; ++o) {
            const auto &p = in.pair(i, o), &q = out.pair(i, o);
            const double *ref = refs.data() + size_t(o) * size_t(Cin);
            const int K = int(p.ms / 2), md = int(p.md), Kq = int(q.ms / 2), mdq = int(q.md);
            const float *cin = in.pair_coeffs(p, scratch_in);
            const float *cout = out.pair_coeffs(q, scratch_out);
            for (int c = 0; c < C; ++c) {
                double sum = 0.0;
                for (int s = -std::max(K, Kq); s <= std::max(K, Kq); ++s)
                    for (int dd = 0; dd < std::max(md, mdq); ++dd) {
                        double a = (std::abs(s) <= K && dd < md)
                                       ? double(cin[(size_t(c) * p.ms + size_t(s + K)) *
                                                        size_t(md) + size_t(dd)])
                                       : 0.0;
                        double b = (std::abs(s) <= Kq && dd < mdq)
                                       ? double(cout[(size_t(c) * q.ms + size_t(s + Kq)) *
                                                         size_t(mdq) + size_t(dd)])
                                       : 0.0;
                        sum += std::abs(a - b);
                    }
                e.max_absolute = std::max(e.max_absolute, sum);
                if (sum > 0.0)
                    e.max_relative =
                        std::max(e.max_relative,
                                 ref[c] > 0.0 ? sum / ref[c] : HUGE_VAL);
            }
        }
    }
    return e;
}

}  // namespace fbsdf
