#pragma once

// detail::TableState: everything a Table holds, the checked arrays and the
// tables that the queries and the sampler read (the marginal and its CDF per
// slot, the ringing certificates and envelopes, the node buckets and spline
// scales, the default sampling grid; docs/representation.md sections 2-4,
// docs/sampling.md). Table
// (table.hpp) shows users the accessors they need; the kernels, the grid
// build, the ringing build and the writers read this through
// detail::table_state(table). Immutable after the build; every const member
// is thread-safe.

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>
#include <vector>

#include "../../table_data.hpp"
#include "../fp_contract.hpp"
#include "../math/half.hpp"
#include "../math/spline.hpp"
#include "../ringing/data.hpp"
#include "grid.hpp"

FBSDF_NO_CONTRACT_BEGIN
namespace fbsdf {
namespace detail {

struct TableState {

    // The arrays it was built from, but for the pair entries, which pair(i,
    // o) gives (data().pairs is empty; copy_data() and float_data() fill it).
    const TableData &data() const noexcept { return d_; }
    const std::string &name() const noexcept { return name_; }
    int node_count() const noexcept { return n_; }
    const float *nodes() const noexcept { return d_.nodes.data(); }
    int channels() const noexcept { return d_.channels; }
    float eta() const noexcept { return d_.eta; }
    bool anisotropic() const noexcept { return max_k_ > 0; }
    int max_order_s() const noexcept { return max_k_; }  // K: |s| <= K
    int max_order_d() const noexcept { return max_md_; }  // columns d < max_order_d
    size_t coeff_count() const noexcept { return d_.coeff_count(); }
    bool f16() const noexcept { return d_.f16(); }  // coefficients held as binary16
    const std::string &metadata() const noexcept { return d_.metadata; }

    // Pair entries, marginals, CDFs and envelopes are kept per slot: row i
    // holds the o in [lo, hi] only, and every o outside is bit for bit like
    // the end slot it clamps to (an empty pair, the same marginal and CDF
    // values), so a clamped o reads it. A table whose pairs are half empty
    // (reflection only) or of a few orders would, kept dense, weigh twice its
    // file (a loaded table stays near its file's size).
    struct RowSlots {
        uint32_t base = 0;     // slot of (i, lo)
        uint16_t lo = 0, hi = 0;
    };
    const RowSlots &row_slots(int i) const noexcept { return rows_[size_t(i)]; }
    size_t slot(int i, int o) const noexcept {
        const RowSlots &r = rows_[size_t(i)];
        const int c = o < r.lo ? r.lo : (o > r.hi ? r.hi : o);
        return r.base + size_t(c - r.lo);
    }
    size_t slot_count() const noexcept { return pairs_.size(); }
    const RowSlots *row_slot_data() const noexcept { return rows_.data(); }
    const TableData::Pair *pair_slot_data() const noexcept { return pairs_.data(); }
    const TableData::Pair &pair_at(size_t slot) const noexcept { return pairs_[slot]; }
    // Whether spline cell (ki, ko), segments ki and ko, has all sixteen
    // neighbouring pairs (nodes ki - 1 .. ki + 2 by ko - 1 .. ko + 2) stored
    // and not empty: the queries then take them without a test per pair.
    bool full_cell(int ki, int ko) const noexcept {
        return full_.cell(ki, ko);
    }
    // For a full cell of an isotropic table whose sixteen pairs all start
    // at least eight coefficients into the table: the 8-order blocks of
    // cos(d phi_d) the longest of them needs (ceil(md / 8), at most 255);
    // 0 elsewhere. eval then takes the cell's pairs with no test per pair
    // and its cosines at once (Kernels::cosine_cell).
    int cell_blocks(int ki, int ko) const noexcept {
        return cell_blocks_[size_t(ki) * size_t(n_ > 1 ? n_ - 1 : 0) + size_t(ko)];
    }
    const TableData::Pair &pair(int i, int o) const noexcept { return pairs_[slot(i, o)]; }
    // Pair p's float coefficients; nullptr for a table held as binary16
    // (f16()), whose values pair_coeffs decodes.
    const float *coeffs(const TableData::Pair &p) const noexcept {
        return f16() ? nullptr : d_.coeffs.data() + p.offset;
    }
    const float *pair_coeffs(const TableData::Pair &p, std::vector<float> &scratch) const {
        return d_.pair_coeffs(p, scratch);
    }
    // The binary16 coefficients of pair p (f16() tables only, else nullptr).
    const uint16_t *coeffs_f16(const TableData::Pair &p) const noexcept {
        return f16() ? d_.coeffs_f16.data() + p.offset : nullptr;
    }
    // A copy of the arrays, pair entries included (from_data of it builds
    // this table again); float_data() with float coefficients (f16 ones
    // widened).
    TableData copy_data() const;
    TableData float_data() const;

    // Marginal cosine series in 2 phi_i (docs/representation.md section 3.1):
    // g(mu_o) / 2 pi = sum_j M_j cos(2 j phi_i), M_j = A[-j, j]; and the
    // cumulative integral along mu_o of its spline, per incident node.
    int marginal_orders() const noexcept { return max_k_ + 1; }
    // (Float, like the marginal it integrates: a float query read it as
    // float already, a double one samples mu_o to float rounding of the
    // CDF; the density it reports is pdf() all the same.)
    const float *marginal(int i, int o) const noexcept { return marginal(slot(i, o)); }
    const float *marginal(size_t slot) const noexcept {
        return marg_.data() + slot * size_t(max_k_ + 1);
    }
    const float *cdf(int i, int o) const noexcept { return cdf(slot(i, o)); }
    const float *cdf(size_t slot) const noexcept { return cdf_.data() + slot * size_t(max_k_ + 1); }
    // Zeros after the last slot's marginal and CDF entries: eight floats
    // read from any slot stay inside (Kernels::blend_rows, detail/query/zenith.inl).
    static constexpr size_t kRowPad = 8;
    // cdf(i, last node)[0] per node i: at node i of an isotropic table, the
    // integral of the marginal over mu_o (rho / 2 pi, section 4).
    const float *row_totals() const noexcept { return row_total_.data(); }
    // catmull_rom_scales of every segment, in T.
    template <typename T>
    const SegmentScales<T> *spline_scales() const noexcept {
        return in_type<T>(scales_, scales_f_);
    }
    // recip[q] = 1/q (recip[0] = 0), zero padded, for the azimuthal CDF.
    template <typename T>
    const T *reciprocals() const noexcept;
    // cos(k pi / bins), k = 1 .. bins - 1, for a symmetric table's envelope
    // bins (detail/query/density.inl finds the bin of phi_d from its cosine).
    template <typename T>
    const T *floor_edges() const noexcept;
    // Envelopes and cell certificates for sampling ringing series
    // (detail/ringing/).
    const RingingData &ringing() const noexcept { return ring_; }
    // The default sampling density (grid.hpp): what BSDF(table) samples;
    // empty where the load skipped it (LoadOptions::sampling_grid) or the
    // table is beyond the grid's limits, and then the Fourier density.
    const GridData &grid() const noexcept { return grid_; }

    // The spline segment of x as catmull_rom_weights finds it (the last
    // node <= x, at most n - 2), or -1 when x is NaN or outside the nodes:
    // from uniform buckets over [-1, 1] (one bucket back against
    // rounding) and a short forward scan instead of a binary search.
    template <typename T>
    int segment(T x) const noexcept {
        const float *nd = nodes();
        // (A default-constructed Table has no nodes: no segment.)
        if (n_ < 2 || !(x >= T(nd[0]) && x <= T(nd[n_ - 1])))
            return -1;
        const int nb = int(bucket_.size());
        int b = int((x + T(1)) * T(bucket_half_)) - 1;
        b = b < 0 ? 0 : (b >= nb ? nb - 1 : b);
        int k = bucket_[size_t(b)];
        // Buckets are fine enough that two steps nearly always suffice:
        // taken without a branch, the loop only finishes rare cases.
        k += k + 1 < n_ - 1 && T(nd[k + 1]) <= x ? 1 : 0;
        k += k + 1 < n_ - 1 && T(nd[k + 1]) <= x ? 1 : 0;
        while (k + 1 < n_ - 1 && T(nd[k + 1]) <= x)
            ++k;
        return k;
    }

    // Bytes held in memory by this table.
    size_t memory_bytes() const noexcept {
        return d_.nodes.size() * sizeof(float) + pairs_.size() * sizeof(TableData::Pair) +
               rows_.size() * sizeof(RowSlots) + d_.coeff_bytes() + marg_.size() * sizeof(float) +
               cdf_.size() * sizeof(float) + row_total_.size() * sizeof(float) +
               recip_.size() * (sizeof(double) + sizeof(float)) +
               scales_.size() * (sizeof(SegmentScales<double>) + sizeof(SegmentScales<float>)) +
               edges_.size() * (sizeof(double) + sizeof(float)) + ring_.memory_bytes() +
               bucket_.size() * sizeof(uint16_t) + full_.bytes() + cell_blocks_.size() +
               d_.metadata.size() +
               grid_.memory_bytes();
    }

    // detail/table/build.hpp: what the queries read but the ringing data,
    // then the ringing certificates and envelopes, which read what the first
    // made and write nothing else (Table::from_data builds the grid's rows
    // beside them).
    void build_query_tables();
    void build_ringing();

    TableData d_;
    std::string name_;
    int n_ = 0, max_k_ = 0, max_md_ = 0;
    std::vector<RowSlots> rows_;
    std::vector<TableData::Pair> pairs_;  // per slot (d_.pairs is emptied)
    std::vector<float> marg_;
    std::vector<float> cdf_;
    std::vector<float> row_total_;
    std::vector<double> recip_;
    std::vector<float> recip_f_;
    RingingData ring_;
    GridData grid_;
    bool grid_stored_ = false;  // grid_ read from the file, not built
    std::vector<double> edges_;
    std::vector<float> edges_f_;
    CellBits full_;                 // full_cell
    std::vector<uint8_t> cell_blocks_;  // cell_blocks, segments x segments
    std::vector<uint16_t> bucket_;  // per bucket: last node <= its lower edge (n <= 65536)
    float bucket_half_ = 0.0f;  // half the bucket count (a power of two: exact in float)
    std::vector<SegmentScales<double>> scales_;  // spline_scales
    std::vector<SegmentScales<float>> scales_f_;

    // The double or the float copy of a table kept in both types.
    template <typename T, typename D, typename F>
    static const auto *in_type(const std::vector<D> &d, const std::vector<F> &f) noexcept {
        static_assert(std::is_same<T, double>::value || std::is_same<T, float>::value,
                      "float or double");
        if constexpr (std::is_same<T, double>::value)
            return d.data();
        else
            return f.data();
    }
};

template <typename T>
inline const T *TableState::reciprocals() const noexcept {
    return in_type<T>(recip_, recip_f_);
}
template <typename T>
inline const T *TableState::floor_edges() const noexcept {
    return in_type<T>(edges_, edges_f_);
}

inline TableData TableState::copy_data() const {
    TableData d = d_;
    d.pairs.resize(size_t(n_) * size_t(n_));
    for (int i = 0; i < n_; ++i)
        for (int o = 0; o < n_; ++o)
            d.pairs[size_t(i) * size_t(n_) + size_t(o)] = pair(i, o);
    return d;
}

inline TableData TableState::float_data() const {
    TableData d = copy_data();
    if (d.f16()) {
        d.coeffs.resize(d.coeffs_f16.size());
        for (size_t k = 0; k < d.coeffs.size(); ++k)
            d.coeffs[k] = half_to_float(d.coeffs_f16[k]);
        d.coeffs_f16 = std::vector<uint16_t>();
    }
    return d;
}

}  // namespace detail
}  // namespace fbsdf
FBSDF_NO_CONTRACT_END
