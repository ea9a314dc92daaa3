#pragma once

// The sampling tables of a TableState (TableState::build_query_tables and
// build_ringing, called by Table::from_data once the arrays are checked):
// the pair slots per row, the marginal and its CDF per slot
// (docs/representation.md section 3.1), the node buckets and spline scales,
// the full cells, then the ringing certificates and envelopes
// (detail/ringing/build.hpp).

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "../../error.hpp"
#include "../fp_contract.hpp"
#include "../ringing/build.hpp"
#include "state.hpp"

FBSDF_NO_CONTRACT_BEGIN
namespace fbsdf {
namespace detail {

inline void TableState::build_query_tables() {
    const int nm = max_k_ + 1;
    const size_t n = size_t(n_), w = size_t(nm);
    // Row i's marginal (integrating over phi_d keeps the terms with s + d =
    // 0: A[-j, j]) and its CDF along mu_o, dense, for the slots.
    std::vector<float> mrow(n * w), crow(n * w);
    std::vector<double> values(n), cum(n);
    // (The dense entries in the first pass, the slots in the second.)
    auto pair_of = [&](int i, size_t o) -> const TableData::Pair & {
        return pairs_.empty() ? d_.pairs[size_t(i) * n + o] : pair(i, int(o));
    };
    auto row_tables = [&](int i) {
        std::fill(mrow.begin(), mrow.end(), 0.0f);
        for (size_t o = 0; o < n; ++o) {
            const auto &p = pair_of(i, o);
            const int K = int(p.ms / 2), md = int(p.md);
            for (int j = 0; j <= K && j < md; ++j) {
                const size_t at = p.offset + size_t(K - j) * size_t(md) + size_t(j);
                mrow[o * w + size_t(j)] =
                    d_.f16() ? half_to_float(d_.coeffs_f16[at]) : d_.coeffs[at];
            }
        }
        for (size_t j = 0; j < w; ++j) {
            for (size_t o = 0; o < n; ++o)
                values[o] = double(mrow[o * w + j]);
            integrate_catmull_rom(nodes(), n_, values.data(), cum.data());
            for (size_t o = 0; o < n; ++o)
                crow[o * w + j] = float(cum[o]);
        }
    };
    // Slots a and b of row i read alike (bit for bit).
    auto same = [&](int i, size_t a, size_t b) {
        return d_.pairs[size_t(i) * n + a].ms == 0 && d_.pairs[size_t(i) * n + b].ms == 0 &&
               std::memcmp(&mrow[a * w], &mrow[b * w], w * sizeof(float)) == 0 &&
               std::memcmp(&crow[a * w], &crow[b * w], w * sizeof(float)) == 0;
    };
    // First pass: the row ranges; then the entries move to their slots, in
    // place (slot (i, o) <= i n + o); second pass: the marginals and CDFs,
    // sized exactly (growing vectors would copy at the load's peak).
    rows_.assign(n, RowSlots());
    uint64_t slots = 0;
    for (int i = 0; i < n_; ++i) {
        row_tables(i);
        size_t lo = 0, hi = n - 1;
        while (lo < hi && same(i, lo, lo + 1))
            ++lo;
        while (hi > lo && same(i, hi - 1, hi))
            --hi;
        rows_[size_t(i)] = {uint32_t(slots), uint16_t(lo), uint16_t(hi)};
        slots += hi - lo + 1;
        if (slots > 0x7fffffffu)  // (queries index slots with an int)
            FBSDF_THROW Error("fbsdf: more than 2^31 pair slots");
    }
    for (int i = 0; i < n_; ++i) {
        const RowSlots &r = rows_[size_t(i)];
        for (size_t o = r.lo; o <= r.hi; ++o)
            d_.pairs[r.base + (o - r.lo)] = d_.pairs[size_t(i) * n + o];
    }
    d_.pairs.resize(size_t(slots));
    if (slots < uint64_t(n) * n)
        d_.pairs.shrink_to_fit();
    pairs_.swap(d_.pairs);  // (pairs_ was empty: d_.pairs is now)
    marg_.resize(size_t(slots) * w + kRowPad);
    cdf_.resize(size_t(slots) * w + kRowPad);
    for (int i = 0; i < n_; ++i) {
        row_tables(i);
        const RowSlots &r = rows_[size_t(i)];
        for (size_t o = r.lo; o <= r.hi; ++o) {
            const size_t k = r.base + (o - r.lo);
            std::memcpy(&marg_[k * w], &mrow[o * w], w * sizeof(float));
            std::memcpy(&cdf_[k * w], &crow[o * w], w * sizeof(float));
        }
    }
    row_total_.resize(n);
    for (int i = 0; i < n_; ++i)
        row_total_[size_t(i)] = cdf(i, n_ - 1)[0];
    int nq = max_k_ + max_md_;
    recip_.assign(size_t((nq + 7) / 8 * 8 + 8), 0.0);
    for (int q = 1; q < nq; ++q)
        recip_[size_t(q)] = 1.0 / q;
    recip_f_.assign(recip_.begin(), recip_.end());
    // Segment lookup: a power of two of buckets, at least 4 per node (and
    // 64), doubled (up to 2^14) until no two neighbouring buckets hold more
    // than two nodes, so that segment() finds the node in two steps.
    size_t nb = 64;
    while (nb < size_t(4) * size_t(n_))
        nb *= 2;
    for (;; nb *= 2) {
        std::vector<int> count(nb + 1, 0);
        for (float x : d_.nodes)
            ++count[std::min(nb - 1, size_t((double(x) + 1.0) * 0.5 * double(nb)))];
        int most = 0;
        for (size_t b = 0; b < nb; ++b)
            most = std::max(most, count[b] + count[b + 1]);
        if (most <= 2 || nb >= (size_t(1) << 14))
            break;
    }
    bucket_.assign(nb, 0);
    for (size_t b = 0, k = 0; b < nb; ++b) {
        const double edge = -1.0 + 2.0 * double(b) / double(nb);
        while (k + 1 < size_t(n_ - 1) && double(d_.nodes[k + 1]) <= edge)
            ++k;
        bucket_[b] = uint16_t(k);
    }
    bucket_half_ = float(0.5 * double(nb));
    const int segs = std::max(0, n_ - 1);
    scales_.resize(size_t(segs));
    scales_f_.resize(size_t(segs));
    for (int k = 0; k < segs; ++k) {
        scales_[size_t(k)] = catmull_rom_scales<double>(nodes(), n_, k);
        scales_f_[size_t(k)] = catmull_rom_scales<float>(nodes(), n_, k);
    }
    full_.assign(size_t(segs), size_t(segs));
    cell_blocks_.assign(size_t(segs) * size_t(segs), 0);
    for (int ki = 1; ki + 2 < n_; ++ki)
        for (int ko = 1; ko + 2 < n_; ++ko) {
            bool full = true, low = false;
            int md = 0;
            for (int i = ki - 1; i <= ki + 2 && full; ++i) {
                const RowSlots &r = rows_[size_t(i)];
                full = r.lo + 1 <= ko && ko + 2 <= r.hi;
                for (int o = ko - 1; o <= ko + 2 && full; ++o) {
                    const TableData::Pair &p = pairs_[r.base + size_t(o - r.lo)];
                    full = p.ms != 0;
                    md = std::max(md, int(p.md));
                    low = low || p.offset < 8;
                }
            }
            full_.set(ki, ko, full);
            const int blocks = (md + 7) / 8;
            if (full && !low && max_k_ == 0 && blocks <= 255)
                cell_blocks_[size_t(ki) * size_t(segs) + size_t(ko)] = uint8_t(blocks);
        }
}

inline void TableState::build_ringing() {
    ring_ = build_ringing_data(*this, max_k_);
    edges_.assign(size_t(std::max(1, ring_.bins)), 0.0);
    for (int k = 1; k < ring_.bins; ++k)
        edges_[size_t(k - 1)] = std::cos(kPi * k / ring_.bins);
    edges_f_.assign(edges_.begin(), edges_.end());
}

}  // namespace detail
}  // namespace fbsdf
FBSDF_NO_CONTRACT_END
