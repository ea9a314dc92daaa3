#pragma once

// The coefficient table: nodes, per-pair orders and offsets, channels, eta,
// and the marginal / CDF tables that sampling needs (DESIGN.md sections 1,
// 3, 4). Immutable after construction; every const member is thread-safe.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "error.hpp"
#include "detail/math/half.hpp"
#include "detail/ringing/ringing.hpp"
#include "detail/math/spline.hpp"

#include "detail/fp_contract.hpp"

FBSDF_NO_CONTRACT_BEGIN
namespace fbsdf {

// Limits of what the queries' stack buffers hold (see bsdf.hpp): orders in
// phi_d up to kMaxOrderD, in phi_s up to kMaxOrderS (|s| <= K).
constexpr int kMaxOrderD = 4096;
constexpr int kMaxOrderS = 255;
// Largest coefficient magnitude accepted. A very specular BSDF peaks near
// 1 / (pi alpha^2) (about 3e5 at alpha 0.001); the bound keeps a blend of 16
// arrays summed over 511 x 4096 orders (< 1e23) far from float overflow.
constexpr float kMaxCoefficient = 1e15f;
static_assert(2 * kMaxOrderS + 1 <= 0xffff && kMaxOrderD <= 0xffff,
              "TableData::Pair holds the orders in 16 bits");

// A table as plain arrays, in the table convention of docs/api.md:
//   F(mu_i, phi_i, mu_o, phi_o) = sum_{s=-K..K} sum_{d=0..md-1} A[s,d] cos(s phi_s + d phi_d)
struct TableData {
    // 8 bytes: on tables of a few orders per pair the pair entries weigh as
    // much as the coefficients (issue 6). The orders' limits (kMaxOrderS,
    // kMaxOrderD) fit 16 bits; the readers check a file's orders before
    // they are narrowed.
    struct Pair {
        uint32_t offset = 0;  // index into coeffs of channel 0, row s = -K, column 0
        uint16_t ms = 0;      // rows: 2K + 1 (odd), or 0 for an empty pair
        uint16_t md = 0;      // columns d = 0 .. md-1, or 0 for an empty pair
    };
    std::vector<float> nodes;    // ascending in [-1, 1]; only 0 may appear twice
    int channels = 1;            // 1 (Y) or 3 (Y, R, B)
    float eta = 1.0f;            // interior (z < 0) over exterior (z > 0) index
    float alpha[2] = {0.0f, 0.0f};  // informative roughness (SCATFUN header)
    std::vector<Pair> pairs;     // n * n, index i * n + o
    std::vector<float> coeffs;   // per pair: [channel][s + K][d]
    // The same coefficients as binary16 (half.hpp), for a table kept at the
    // precision of an f16 file: half the bytes (issue 6), decoded by the
    // queries as they read them. At most one of the two vectors is non-empty.
    std::vector<uint16_t> coeffs_f16;
    std::string metadata;

    bool f16() const noexcept { return !coeffs_f16.empty(); }
    size_t coeff_count() const noexcept { return f16() ? coeffs_f16.size() : coeffs.size(); }
    size_t coeff_bytes() const noexcept {
        return coeffs.size() * sizeof(float) + coeffs_f16.size() * sizeof(uint16_t);
    }
    // Pair p's coefficients as floats: in place, or decoded into `scratch`
    // (for code that reads a pair at a time: builders, writers, tools).
    const float *pair_coeffs(const Pair &p, std::vector<float> &scratch) const {
        if (!f16())
            return coeffs.data() + p.offset;
        const size_t count = size_t(channels) * p.ms * p.md;
        scratch.resize(count);
        const uint16_t *h = coeffs_f16.data() + p.offset;
        for (size_t k = 0; k < count; ++k)
            scratch[k] = half_to_float(h[k]);
        return scratch.data();
    }
};

// How Table::load keeps what it reads.
struct LoadOptions {
    // An f16 .fbsdf file's coefficients stay binary16 in memory (the table
    // weighs about what the file does; each query converts the values it
    // reads). false widens them to float at load: twice the bytes, the
    // speed of an f32 table, the same values.
    bool keep_f16 = true;
};

class Table {
public:
    Table() = default;

    // Validates `data` and builds the sampling tables. `name` is used in
    // error messages (a file name, or "<memory>").
    static Table from_data(TableData data, const std::string &name = "<memory>");

    // Reads a SCATFUN v1 / v2 or .fbsdf file, told apart by its magic bytes:
    // defined in io/load.hpp (the umbrella header includes it), so that this
    // header and the readers need not include each other.
    static inline Table load(const std::string &path, const LoadOptions &options = LoadOptions());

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
    // (reflection only) or of a few orders kept them dense at twice the
    // bytes of its file (issue 6).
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

    // Marginal cosine series in 2 phi_i (DESIGN.md section 3, step 1):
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
    // read from any slot stay inside (BSDF::blend_rows).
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
    // bins (bsdf.hpp finds the bin of phi_d from its cosine).
    template <typename T>
    const T *floor_edges() const noexcept;
    // Envelopes and cell certificates for sampling ringing series (sampling.hpp).
    const RingingData &ringing() const noexcept { return ring_; }

    // The spline segment of x as catmull_rom_weights finds it (the last
    // node <= x, at most n - 2), or -1 when x is NaN or outside the nodes:
    // from a uniform bucket grid over [-1, 1] (one bucket back against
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
               bucket_.size() * sizeof(uint16_t) + full_.bytes() + d_.metadata.size();
    }

private:
    void build_sampling_tables();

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
    std::vector<double> edges_;
    std::vector<float> edges_f_;
    CellBits full_;                 // full_cell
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
inline const T *Table::reciprocals() const noexcept {
    return in_type<T>(recip_, recip_f_);
}
template <typename T>
inline const T *Table::floor_edges() const noexcept {
    return in_type<T>(edges_, edges_f_);
}

inline Table Table::from_data(TableData data, const std::string &name) {
    auto fail = [&](const std::string &field, const std::string &msg) -> Error {
        return Error(name + ": " + field + ": " + msg);
    };
    const size_t n = data.nodes.size();
    if (n < 2 || n > 65536)
        FBSDF_THROW fail("nodes", "expected 2 .. 65536 nodes, got " + std::to_string(n));
    int zeros_doubled = 0;
    for (size_t k = 0; k < n; ++k) {
        float x = data.nodes[k];
        if (!std::isfinite(x) || x < -1.0f || x > 1.0f)
            FBSDF_THROW fail("nodes[" + std::to_string(k) + "]",
                             "expected a finite value in [-1, 1], got " + std::to_string(x));
        if (k > 0) {
            float p = data.nodes[k - 1];
            if (x < p || (x == p && (x != 0.0f || ++zeros_doubled > 1)))
                FBSDF_THROW fail("nodes[" + std::to_string(k) + "]",
                                 "expected ascending nodes (only 0 may appear twice)");
        }
    }
    if (data.channels != 1 && data.channels != 3)
        FBSDF_THROW fail("channels", "expected 1 or 3, got " + std::to_string(data.channels));
    if (!(std::isfinite(data.eta) && data.eta > 0.0f))
        FBSDF_THROW fail("eta", "expected a finite positive value");
    if (data.pairs.size() != n * n)
        FBSDF_THROW fail("pairs", "expected " + std::to_string(n * n) + " entries (nodes^2), got " +
                                      std::to_string(data.pairs.size()));
    if (!data.coeffs.empty() && !data.coeffs_f16.empty())
        FBSDF_THROW fail("coeffs", "both the float and the binary16 arrays hold coefficients");
    const uint64_t ncoeffs = data.coeff_count();
    for (size_t k = 0; k < data.pairs.size(); ++k) {
        const auto &p = data.pairs[k];
        auto where = [&] {
            return "pair (" + std::to_string(k / n) + ", " + std::to_string(k % n) + ")";
        };
        if ((p.ms == 0) != (p.md == 0))
            FBSDF_THROW fail(where(), "ms and md must both be zero or both positive");
        if (p.ms == 0)
            continue;
        if (p.ms % 2 != 1 || p.ms > uint32_t(2 * kMaxOrderS + 1))
            FBSDF_THROW fail(where(), "ms = " + std::to_string(p.ms) +
                                          ": expected an odd count <= " +
                                          std::to_string(2 * kMaxOrderS + 1));
        if (p.md > uint32_t(kMaxOrderD))
            FBSDF_THROW fail(where(), "md = " + std::to_string(p.md) + ": expected at most " +
                                          std::to_string(kMaxOrderD));
        uint64_t end = uint64_t(p.offset) + uint64_t(data.channels) * p.ms * p.md;
        if (end > ncoeffs)
            FBSDF_THROW fail(where(), "coefficients [" + std::to_string(p.offset) + ", " +
                                          std::to_string(end) + ") run past the " +
                                          std::to_string(ncoeffs) + " stored");
    }
    for (size_t k = 0; k < data.coeffs.size(); ++k)
        if (!(std::fabs(data.coeffs[k]) <= kMaxCoefficient))
            FBSDF_THROW fail("coeffs[" + std::to_string(k) + "]",
                             std::isfinite(data.coeffs[k])
                                 ? "magnitude " + std::to_string(data.coeffs[k]) + " exceeds " +
                                       std::to_string(kMaxCoefficient)
                                 : std::string("not a finite number"));
    for (size_t k = 0; k < data.coeffs_f16.size(); ++k)
        if (!is_finite_half(data.coeffs_f16[k]))
            FBSDF_THROW fail("coeffs_f16[" + std::to_string(k) + "]", "not a finite number");
    if (!(std::isfinite(data.alpha[0]) && std::isfinite(data.alpha[1])))
        FBSDF_THROW fail("alpha", "not a finite number");

    Table t;
    t.d_ = std::move(data);
    t.name_ = name;
    t.n_ = int(n);
    for (const auto &p : t.d_.pairs) {
        t.max_k_ = std::max(t.max_k_, int(p.ms / 2));
        t.max_md_ = std::max(t.max_md_, int(p.md));
    }
    t.build_sampling_tables();
    return t;
}

inline TableData Table::copy_data() const {
    TableData d = d_;
    d.pairs.resize(size_t(n_) * size_t(n_));
    for (int i = 0; i < n_; ++i)
        for (int o = 0; o < n_; ++o)
            d.pairs[size_t(i) * size_t(n_) + size_t(o)] = pair(i, o);
    return d;
}

inline TableData Table::float_data() const {
    TableData d = copy_data();
    if (d.f16()) {
        d.coeffs.resize(d.coeffs_f16.size());
        for (size_t k = 0; k < d.coeffs.size(); ++k)
            d.coeffs[k] = half_to_float(d.coeffs_f16[k]);
        d.coeffs_f16 = std::vector<uint16_t>();
    }
    return d;
}

inline void Table::build_sampling_tables() {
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
    for (int ki = 1; ki + 2 < n_; ++ki)
        for (int ko = 1; ko + 2 < n_; ++ko) {
            bool full = true;
            for (int i = ki - 1; i <= ki + 2 && full; ++i) {
                const RowSlots &r = rows_[size_t(i)];
                full = r.lo + 1 <= ko && ko + 2 <= r.hi;
                for (int o = ko - 1; o <= ko + 2 && full; ++o)
                    full = pairs_[r.base + size_t(o - r.lo)].ms != 0;
            }
            full_.set(ki, ko, full);
        }
    ring_ = build_ringing_data(*this, max_k_);
    edges_.assign(size_t(std::max(1, ring_.bins)), 0.0);
    for (int k = 1; k < ring_.bins; ++k)
        edges_[size_t(k - 1)] = std::cos(kPi * k / ring_.bins);
    edges_f_.assign(edges_.begin(), edges_.end());
}

namespace detail {
// The Table of a default-constructed BSDF: no nodes, no values.
inline const Table &empty_table() noexcept {
    static const Table empty;
    return empty;
}
}  // namespace detail

}  // namespace fbsdf
FBSDF_NO_CONTRACT_END
