#pragma once

// build_ringing_data: the envelopes and cell certificates of a table
// (data.hpp), by the cheap envelope rule first and the control series where
// it fails, holding at most a window of four pair rows' envelopes at once
// where the table would not keep them all (a loaded table stays near its
// file's size). ringing_envelopes: the envelopes alone.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "../../error.hpp"
#include "../fp_contract.hpp"
#include "../table/state.hpp"
#include "bounds.hpp"
#include "prover.hpp"
#include "series_minimum.hpp"

FBSDF_NO_CONTRACT_BEGIN
namespace fbsdf {
namespace detail {

// Envelope bins of a pair whose highest harmonic in phi_d is md: about 2
// per period (see pair_envelope), a power of two from `span` (1 bin per pi)
// up to the common count.
inline int pair_envelope_bins(int md, int common, int span) noexcept {
    int b = span;
    while (b < common && b < 2 * span * md)
        b *= 2;
    return b;
}

// Bytes of the envelope block of a pair of md columns.
inline size_t pair_block_bytes(int md, int common, bool symmetric) noexcept {
    return RingingData::block_bytes(pair_envelope_bins(md, common, symmetric ? 1 : 2));
}

// Writes the envelope block of pair p (RingingData, pb of the common `bins`)
// at out. `elo`, `ehi`, `scratch`, `grid`: the caller's scratch.
template <typename Pair>
inline void envelope_block(const TableState &table, const Pair &p, int bins, bool symmetric, int8_t *out,
                           std::vector<float> &elo, std::vector<float> &ehi,
                           std::vector<float> &scratch, SeriesMinimum &minimum) {
    const int span = symmetric ? 1 : 2;
    const int pb = pair_envelope_bins(int(p.md), bins, span);
    elo.resize(size_t(bins));
    ehi.resize(size_t(bins));
    const float *c = table.pair_coeffs(p, scratch);
    if (p.md >= 32)
        pair_envelope_fft(c, int(p.ms / 2), int(p.md), pb, symmetric, elo.data(), ehi.data(), minimum);
    else
        pair_envelope(c, int(p.ms / 2), int(p.md), pb, symmetric, elo.data(), ehi.data());
    int shift = 0;
    while ((bins >> shift) > pb)
        ++shift;
    quantize_envelope(elo.data(), ehi.data(), pb, shift, out);
}

// Bytes of the envelope blocks of the non-empty slots keep(k) holds, at the
// common bin count `common`.
template <typename Keep>
inline size_t envelope_bytes(const TableState &table, int common, bool symmetric, const Keep &keep) {
    size_t e = 0;
    for (size_t k = 0; k < table.slot_count(); ++k)
        if (table.pair_at(k).ms != 0 && keep(k))
            e += pair_block_bytes(int(table.pair_at(k).md), common, symmetric);
    return e;
}
inline bool every_slot(size_t) noexcept { return true; }

// The common bin count: the largest that keeps the envelopes of all
// non-empty pairs within kEnvelopeBudget of the coefficients' bytes (at
// least one bin); fewer bins only loosen the floor, the density stays
// exact. The budget counts 4 bytes of offset per pair (the offsets take
// about 2: the spare keeps the bin counts, and so the floors, that tables
// had with 32-bit offsets).
inline int envelope_bins(const TableState &table, bool symmetric) {
    const int span = symmetric ? 1 : 2;
    const size_t npairs = table.slot_count();
    auto entries = [&](int common) {
        return envelope_bytes(table, common, symmetric, every_slot);
    };
    const double budget = kEnvelopeBudget * double(table.data().coeff_bytes());
    int bins = span * kEnvelopeBinsPerPi;
    while (bins > span && double(entries(bins) + npairs * sizeof(uint32_t)) > budget)
        bins /= 2;
    return bins;
}

// A RingingData with its symmetry and common bin count only.
inline RingingData ringing_layout(const TableState &table, int max_k) {
    RingingData r;
    r.symmetric = max_k == 0;
    r.bins = envelope_bins(table, r.symmetric);
    return r;
}

// Stores the envelopes of the slots keep(k) holds (non-empty pairs only) in
// r.env, env_at, env_base; none at all leaves the three empty.
template <typename Keep>
inline void store_envelopes(const TableState &table, RingingData &r, const Keep &keep) {
    const size_t npairs = table.slot_count();
    constexpr size_t G = RingingData::kGroup;
    const size_t total = envelope_bytes(table, r.bins, r.symmetric, keep);
    r.env_at.clear();
    r.env_base.clear();
    r.env.clear();
    if (total == 0)
        return;
    // 32-bit group offsets: 7 bytes per pair at least, so only a table of
    // over 600 million stored pairs (7 GB of pair entries) could overflow.
    if (total >= 0xffffffffu)
        FBSDF_THROW Error("fbsdf: sampling envelopes exceed 4 GiB");
    r.env_at.assign(npairs, RingingData::kNoEnvelope);
    r.env_base.assign((npairs + G - 1) / G, 0);
    r.env.assign(total, 0);
    SeriesMinimum minimum;
    std::vector<float> elo, ehi, scratch;
    size_t at = 0;
    for (size_t k = 0; k < npairs; ++k) {
        if (k % G == 0)
            r.env_base[k / G] = uint32_t(at);
        const auto &p = table.pair_at(k);
        if (p.ms == 0 || !keep(k))
            continue;
        r.env_at[k] = uint16_t(at - r.env_base[k / G]);
        envelope_block(table, p, r.bins, r.symmetric, r.env.data() + at, elo, ehi, scratch, minimum);
        at += pair_block_bytes(int(p.md), r.bins, r.symmetric);
    }
}

// The envelopes of every non-empty pair of a table (bins, symmetric, env_at,
// env_base, env of RingingData; no certificates), by the table's pair slots.
inline RingingData ringing_envelopes(const TableState &table, int max_k) {
    RingingData r = ringing_layout(table, max_k);
    store_envelopes(table, r, every_slot);
    return r;
}

// The envelopes of four rows of pairs, for the cells of one row: cell row
// ki blends pair rows ki - 1 .. ki + 2, so each row's envelopes are made
// once, and the table's are never all held at once (a loaded table stays
// near its file's size, and they weigh as much as a few-order table's
// coefficients).
class EnvelopeWindow {
public:
    EnvelopeWindow(const TableState &table, int bins, bool symmetric, SeriesMinimum &minimum)
        : t_(table), bins_(bins), symmetric_(symmetric), minimum_(minimum) {}
    // Holds rows ki - 1 .. ki + 2 (those that exist).
    void rows_for(int ki) {
        for (int i = std::max(0, ki - 1); i <= std::min(t_.node_count() - 1, ki + 2); ++i)
            load(i);
    }
    void bounds(int i, int o, int bin, double &lo, double &hi) const noexcept {
        lo = hi = 0;
        const Row &w = rows_[i & 3];
        const auto &rs = t_.row_slots(i);
        if (o < rs.lo || o > rs.hi || w.at[size_t(o - rs.lo)] == kNone)
            return;
        RingingData::block_bounds(w.env.data() + w.at[size_t(o - rs.lo)], bins_, bin, lo, hi);
    }

private:
    static constexpr uint32_t kNone = 0xffffffffu;
    struct Row {
        int row = -1;
        std::vector<int8_t> env;
        std::vector<uint32_t> at;  // per slot of the row: its block, or kNone
    };
    void load(int i) {
        Row &w = rows_[i & 3];
        if (w.row == i)
            return;
        w.row = i;
        const auto &rs = t_.row_slots(i);
        w.at.assign(size_t(rs.hi - rs.lo) + 1, kNone);
        size_t total = 0;
        for (int o = rs.lo; o <= rs.hi; ++o) {
            const auto &p = t_.pair_at(size_t(rs.base) + size_t(o - rs.lo));
            if (p.ms == 0)
                continue;
            w.at[size_t(o - rs.lo)] = uint32_t(total);
            total += pair_block_bytes(int(p.md), bins_, symmetric_);
        }
        w.env.resize(total);
        for (int o = rs.lo; o <= rs.hi; ++o)
            if (w.at[size_t(o - rs.lo)] != kNone)
                envelope_block(t_, t_.pair_at(size_t(rs.base) + size_t(o - rs.lo)), bins_,
                               symmetric_, w.env.data() + w.at[size_t(o - rs.lo)], elo_, ehi_,
                               scratch_, minimum_);
    }
    const TableState &t_;
    int bins_;
    bool symmetric_;
    SeriesMinimum &minimum_;
    Row rows_[4];
    std::vector<float> elo_, ehi_, scratch_;
};

// The envelopes prove_cells reads, from r's store when it holds every
// pair's (build_ringing_data: made once, no window).
class StoredEnvelopes {
public:
    StoredEnvelopes(const TableState &table, const RingingData &r) : t_(table), r_(r) {}
    void rows_for(int) const noexcept {}
    void bounds(int i, int o, int bin, double &lo, double &hi) const noexcept {
        const auto &rs = t_.row_slots(i);
        if (o < rs.lo || o > rs.hi) {
            lo = hi = 0;
            return;
        }
        r_.envelope_bounds(size_t(rs.base) + size_t(o - rs.lo), bin, lo, hi);
    }

private:
    const TableState &t_;
    const RingingData &r_;
};

// The cell certificates of RingingData (r.bins and r.symmetric set), with
// the pairs' envelopes from `window` (EnvelopeWindow or StoredEnvelopes).
template <typename Window>
inline void prove_cells(const TableState &table, int max_k, RingingData &r, SeriesMinimum &minimum,
                        Window &window) {
    const int n = table.node_count(), ns = n - 1, nm = max_k + 1;
    const float *nodes = table.nodes();
    r.azimuth_ok.assign(size_t(ns), size_t(ns));
    r.marginal_ok.assign(size_t(ns), size_t(ns));
    r.marginal_row_ok.assign(size_t(ns), 0);
    CellProver prover(table, max_k, minimum);
    r.all_marginal_ok = true;
    // (Node counts are at most 65536, Table::from_data: ko fits 16 bits.)
    r.unproved_at.assign(size_t(ns) + 1, 0);
    r.unproved_ko.clear();
    r.unproved_floor.clear();
    r.unproved_cum.clear();
    for (int ki = 0; ki < ns; ++ki) {
        r.unproved_at[size_t(ki)] = uint32_t(r.unproved_ko.size());
        bool row_ok = true;
        double row_mass = 0;
        double bi[4][4], bo[4][4];
        weight_bernstein(nodes, n, ki, bi);
        window.rows_for(ki);
        for (int ko = 0; ko < ns; ++ko) {
            if (nodes[ki + 1] == nodes[ki] || nodes[ko + 1] == nodes[ko]) {
                // Zero-width segments are never interpolated on.
                r.azimuth_ok.set(ki, ko, true);
                r.marginal_ok.set(ki, ko, true);
                continue;
            }
            weight_bernstein(nodes, n, ko, bo);
            double lo[4][4], hi[4][4];
            neighbour_bounds(ki, ko, n, lo, hi, [&](int i, int o, double &l, double &h) {
                marginal_bounds(table.marginal(i, o), nm, l, h);
            });
            // The envelope bound first (cheap); for an isotropic table it is
            // already the Bernstein bound of the (constant) marginal, which
            // the prover then refines by subdivision.
            bool m_ok = cell_lower_bound(bi, bo, lo, hi) >= 0;
            if (!m_ok)
                m_ok = prover.marginal(ki, ko, bi, bo);
            r.marginal_ok.set(ki, ko, m_ok);
            if (!m_ok) {
                r.unproved_ko.push_back(uint16_t(ko));
                // (A float: the queries blend in float or double; rounded
                // up, so it still covers the bound.)
                const double low = prover.marginal_lower_bound(ki, ko, bi, bo);
                const float floor = low < 0 ? std::nextafter(float(-low), HUGE_VALF) : 0.0f;
                r.unproved_floor.push_back(floor);
                r.unproved_cum.push_back(float(row_mass));
                row_mass += double(floor) * (double(nodes[ko + 1]) - double(nodes[ko]));
            }
            row_ok = row_ok && m_ok;
            bool a_ok = true;
            for (int bin = 0; bin < r.bins && a_ok; ++bin) {
                neighbour_bounds(ki, ko, n, lo, hi, [&](int i, int o, double &l, double &h) {
                    window.bounds(i, o, bin, l, h);
                });
                a_ok = cell_lower_bound(bi, bo, lo, hi) >= 0;
            }
            if (!a_ok)
                a_ok = prover.azimuth(ki, ko, bi, bo);
            r.azimuth_ok.set(ki, ko, a_ok);
        }
        r.marginal_row_ok[size_t(ki)] = row_ok;
        r.unproved_cum.push_back(float(row_mass));
        r.all_marginal_ok = r.all_marginal_ok && row_ok;
    }
    r.unproved_at[size_t(ns)] = uint32_t(r.unproved_ko.size());
}

// Which slots' envelopes a query reads. The floor is built only on cells
// not proved (azimuth_ok), from the 16 pairs they blend (detail/query/pairs.inl), so the
// envelope of pair (i, o) is read only if a cell (ki, ko) with ki in
// [i - 2, i + 1], ko in [o - 2, o + 1] is not proved: tables of a few orders
// per pair whose cells are proved keep none (their envelopes would weigh as
// much as their coefficients; a loaded table stays near its file's size).
inline std::vector<uint8_t> read_envelopes(const TableState &table, const RingingData &r) {
    const int n = table.node_count(), ns = n - 1;
    // Slot k's (i, o): slots run row by row, row i holding o in [lo, hi].
    std::vector<uint8_t> read(table.slot_count(), 0);
    for (int i = 0, k = 0; i < n; ++i) {
        const auto &rs = table.row_slots(i);
        for (int o = rs.lo; o <= rs.hi; ++o, ++k) {
            bool any = false;
            for (int ki = std::max(0, i - 2); ki <= std::min(ns - 1, i + 1) && !any; ++ki)
                for (int ko = std::max(0, o - 2); ko <= std::min(ns - 1, o + 1) && !any; ++ko)
                    any = !r.azimuth_ok.cell(ki, ko);
            read[size_t(k)] = any;
        }
    }
    return read;
}

// Drops from r's store the envelopes of the slots keep(k) does not hold:
// the blocks move down in place, in slot order, so the store is the one
// store_envelopes(table, r, keep) makes, byte for byte.
template <typename Keep>
inline void keep_envelopes(const TableState &table, RingingData &r, const Keep &keep) {
    constexpr size_t G = RingingData::kGroup;
    const size_t npairs = r.env_at.size();
    size_t at = 0, old_base = 0;
    for (size_t k = 0; k < npairs; ++k) {
        if (k % G == 0) {
            old_base = r.env_base[k / G];
            r.env_base[k / G] = uint32_t(at);
        }
        if (r.env_at[k] == RingingData::kNoEnvelope)
            continue;
        const size_t from = old_base + r.env_at[k];
        if (!keep(k)) {
            r.env_at[k] = RingingData::kNoEnvelope;
            continue;
        }
        const size_t bytes = pair_block_bytes(int(table.pair_at(k).md), r.bins, r.symmetric);
        std::memmove(r.env.data() + at, r.env.data() + from, bytes);
        r.env_at[k] = uint16_t(at - r.env_base[k / G]);
        at += bytes;
    }
    if (at == 0) {
        std::vector<uint16_t>().swap(r.env_at);
        std::vector<uint32_t>().swap(r.env_base);
        std::vector<int8_t>().swap(r.env);
        return;
    }
    r.env.resize(at);
    r.env.shrink_to_fit();
}

// How build_ringing_data holds the envelopes while it proves the cells.
enum class EnvelopePass {
    automatic,
    window,  // four pair rows at a time, then the read ones made again
    stored   // every pair's made once and kept, then the unread dropped
};

// Builds the envelopes and cell certificates of a table from its pair slots,
// pair(i, o), marginal(i, o) (max_k + 1 coefficients) and pair_coeffs.
// Both passes give the same data. The window holds only four rows, but
// makes the envelopes a query reads twice, the larger part of a long
// table's load. Where every pair's envelopes weigh at most 15 % of the
// coefficients (long series), they are kept through the proofs and made once; the load
// peak grows by that share (loading still holds at most 1.5 x the file).
inline RingingData build_ringing_data(
    const TableState &table, int max_k,
    detail::EnvelopePass pass = detail::EnvelopePass::automatic) {
    using detail::EnvelopePass;
    RingingData r = detail::ringing_layout(table, max_k);
    if (pass == EnvelopePass::automatic) {
        const size_t all = detail::envelope_bytes(table, r.bins, r.symmetric, detail::every_slot);
        pass = double(all) <= kStoredEnvelopeShare * double(table.data().coeff_bytes())
                   ? EnvelopePass::stored
                   : EnvelopePass::window;
    }
    // (Each pass's scratch is freed before the next allocates its own.)
    if (pass == EnvelopePass::stored) {
        detail::store_envelopes(table, r, detail::every_slot);
        {
            detail::SeriesMinimum minimum;
            detail::StoredEnvelopes stored(table, r);
            detail::prove_cells(table, max_k, r, minimum, stored);
        }
        const std::vector<uint8_t> read = detail::read_envelopes(table, r);
        detail::keep_envelopes(table, r, [&](size_t k) { return read[k] != 0; });
    } else {
        {
            detail::SeriesMinimum minimum;
            detail::EnvelopeWindow window(table, r.bins, r.symmetric, minimum);
            detail::prove_cells(table, max_k, r, minimum, window);
        }
        const std::vector<uint8_t> read = detail::read_envelopes(table, r);
        detail::store_envelopes(table, r, [&](size_t k) { return read[k] != 0; });
    }
    return r;
}

}  // namespace detail
}  // namespace fbsdf
FBSDF_NO_CONTRACT_END
