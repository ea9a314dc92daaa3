#pragma once

// Table: a loaded or made coefficient table, immutable after construction;
// every const member is thread-safe. Table::from_data checks a TableData
// (table_data.hpp) and builds what the queries and the sampler need
// (detail/table/build.hpp); Table::load (io/load.hpp) reads a file.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "detail/fp_contract.hpp"
#include "detail/table/build.hpp"
#include "detail/table/grid_build.hpp"
#include "detail/table/state.hpp"
#include "error.hpp"
#include "table_data.hpp"

FBSDF_NO_CONTRACT_BEGIN
namespace fbsdf {

// How Table::load keeps what it reads.
struct LoadOptions {
    // An f16 .fbsdf file's coefficients stay binary16 in memory (the table
    // weighs about what the file does; each query converts the values it
    // reads). false widens them to float at load: twice the bytes, the
    // speed of an f32 table, the same values.
    bool keep_f16 = true;
    // Build the table's default sampling density, the grid of GridOptions()
    // (sampling_grid.hpp, docs/sampling.md "The grid sampler"). false skips
    // it: a faster load, and BSDF(table) then samples the Fourier density
    // (as BSDF(table, Density::fourier) does).
    bool sampling_grid = true;
    // Threads the load may use, the calling one among them: 0 (or less)
    // takes two where the machine has two or more cores, 1 keeps the load
    // on the calling thread, N uses N (at most 64). The others build the
    // grid's rows while the calling thread builds the rest (docs/api.md);
    // the table is the same bit for bit either way.
    int threads = 0;
};

class Table;
namespace detail {
const TableState &table_state(const Table &t) noexcept;
TableState &mutable_table_state(Table &t) noexcept;
}  // namespace detail

class Table {
public:
    Table() = default;

    // Validates `data` and builds the sampling tables and (unless
    // options.sampling_grid is false) the default sampling grid. `name` is
    // used in error messages (a file name, or "<memory>").
    static Table from_data(TableData data, const std::string &name = "<memory>",
                           const LoadOptions &options = LoadOptions());

    // Reads a SCATFUN v1 / v2 or .fbsdf file, told apart by its magic bytes:
    // defined in io/load.hpp (the umbrella header includes it), so that this
    // header and the readers need not include each other.
    static inline Table load(const std::string &path, const LoadOptions &options = LoadOptions());

    // The arrays it was built from, but for the pair entries, which pair(i,
    // o) gives (data().pairs is empty; copy_data() and float_data() fill it).
    const TableData &data() const noexcept { return s_.data(); }
    const std::string &name() const noexcept { return s_.name(); }
    int node_count() const noexcept { return s_.node_count(); }
    const float *nodes() const noexcept { return s_.nodes(); }
    int channels() const noexcept { return s_.channels(); }
    float eta() const noexcept { return s_.eta(); }
    bool anisotropic() const noexcept { return s_.anisotropic(); }
    int max_order_s() const noexcept { return s_.max_order_s(); }  // K: |s| <= K
    int max_order_d() const noexcept { return s_.max_order_d(); }  // columns d < max_order_d
    size_t coeff_count() const noexcept { return s_.coeff_count(); }
    bool f16() const noexcept { return s_.f16(); }  // coefficients held as binary16
    const std::string &metadata() const noexcept { return s_.metadata(); }

    // The pair of incident node i and outgoing node o: its offset and orders.
    const TableData::Pair &pair(int i, int o) const noexcept { return s_.pair(i, o); }
    // Pair p's float coefficients; nullptr for a table held as binary16
    // (f16()), whose values pair_coeffs decodes.
    const float *coeffs(const TableData::Pair &p) const noexcept { return s_.coeffs(p); }
    const float *pair_coeffs(const TableData::Pair &p, std::vector<float> &scratch) const {
        return s_.pair_coeffs(p, scratch);
    }
    // The binary16 coefficients of pair p (f16() tables only, else nullptr).
    const uint16_t *coeffs_f16(const TableData::Pair &p) const noexcept {
        return s_.coeffs_f16(p);
    }
    // A copy of the arrays, pair entries included (from_data of it builds
    // this table again); float_data() with float coefficients (f16 ones
    // widened).
    TableData copy_data() const { return s_.copy_data(); }
    TableData float_data() const { return s_.float_data(); }

    // Whether the table holds its default sampling grid (LoadOptions::
    // sampling_grid, and within the grid's limits), and its bytes (part of
    // memory_bytes()).
    bool has_sampling_grid() const noexcept { return !s_.grid().empty(); }
    size_t sampling_grid_bytes() const noexcept { return s_.grid().memory_bytes(); }
    // Whether that grid was read from the file (an .fbsdf GRID section,
    // docs/format.md section 5.7) rather than built at load: the same grid.
    bool sampling_grid_stored() const noexcept { return s_.grid_stored_; }

    // Bytes held in memory by this table, its sampling grid included.
    size_t memory_bytes() const noexcept { return s_.memory_bytes(); }

private:
    friend const detail::TableState &detail::table_state(const Table &t) noexcept;
    friend detail::TableState &detail::mutable_table_state(Table &t) noexcept;
    detail::TableState s_;
};

namespace detail {
// What the kernels, the grid and ringing builds and the writers read.
inline const TableState &table_state(const Table &t) noexcept { return t.s_; }
// What the .fbsdf reader sets a stored grid through (detail/io/fbsdf_grid.hpp),
// while the table is its own.
inline TableState &mutable_table_state(Table &t) noexcept { return t.s_; }

// The Table of a default-constructed BSDF: no nodes, no values.
inline const Table &empty_table() noexcept {
    static const Table empty;
    return empty;
}
}  // namespace detail

inline Table Table::from_data(TableData data, const std::string &name,
                             const LoadOptions &options) {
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
    detail::TableState &s = t.s_;
    s.d_ = std::move(data);
    s.name_ = name;
    s.n_ = int(n);
    for (const auto &p : s.d_.pairs) {
        s.max_k_ = std::max(s.max_k_, int(p.ms / 2));
        s.max_md_ = std::max(s.max_md_, int(p.md));
    }
    s.build_query_tables();
    // The grid's rows beside the ringing data, which they do not read.
    if (options.sampling_grid)
        s.grid_.build(s, GridOptions(), detail::load_threads(options.threads),
                      [&s] { s.build_ringing(); });
    else
        s.build_ringing();
    return t;
}

}  // namespace fbsdf
FBSDF_NO_CONTRACT_END
