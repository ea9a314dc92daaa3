#pragma once

// The GRID section of an .fbsdf file (docs/format.md section 5.7): the
// table's default sampling grid (detail/table/grid.hpp), written by
// encode_fbsdf and read back by the reader instead of building it. The
// section names the build revision and options it was made with and the
// CRC-32 of the table's sections it was made from; a reader takes it only
// where those are its own (else it builds the grid), and then checks every
// array before the queries see it.

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include "../../error.hpp"
#include "../fp_contract.hpp"
#include "../table/grid.hpp"
#include "../table/grid_build.hpp"
#include "bytes.hpp"

FBSDF_NO_CONTRACT_BEGIN
namespace fbsdf {
namespace detail {

constexpr uint64_t kGridHeaderBytes = 104;

// The fixed part of a GRID section.
struct StoredGridHeader {
    uint32_t revision = 0, flags = 0, mu_bins = 0, phi_i_nodes = 0, components = 0,
             outgoing_bins = 0;
    uint64_t bins = 0;
    double defensive = 0;
    GridOptions options;
    // CRC-32 of NODE, ROWS, PAIR, COEF and META as the directory lists them.
    uint32_t crc[5] = {0, 0, 0, 0, 0};
    uint32_t reserved = 0;
};

inline double get_f64(const unsigned char *p) {
    const uint64_t v = get_u64(p);
    double d;
    std::memcpy(&d, &v, 8);
    return d;
}

inline void put_f64(ByteWriter &w, double d) {
    uint64_t v;
    std::memcpy(&v, &d, 8);
    w.u64(v);
}

inline bool same_options(const GridOptions &a, const GridOptions &b) noexcept {
    return a.mu_bins == b.mu_bins && a.bins_per_order == b.bins_per_order &&
           a.min_phi_bins == b.min_phi_bins && a.max_phi_bins == b.max_phi_bins &&
           a.defensive == b.defensive && a.phi_i_nodes == b.phi_i_nodes &&
           a.coarsen == b.coarsen && a.memory_ratio == b.memory_ratio;
}

// Bytes of a GRID section of these counts.
inline uint64_t grid_section_bytes(uint64_t comps, uint64_t nb, uint64_t bins) {
    const uint64_t cells = comps * nb;
    return kGridHeaderBytes + 4 * (cells + comps) + (cells + 1) / 2 * 2 + 2 * bins;
}

// The GRID section of grid g (a table's default grid, GridOptions()),
// made from sections whose CRC-32 are crc (NODE, ROWS, PAIR, COEF, META).
inline void write_grid_section(ByteWriter &w, const GridData &g, const uint32_t crc[5]) {
    const GridOptions o;
    const int nb = g.outgoing_bins();
    const int comps = g.components();
    uint64_t bins = 0;
    for (int c = 0; c < comps; ++c)
        for (int jb = 0; jb < nb; ++jb) {
            const int lb = g.row_bits(g.row(c, jb));
            bins += lb ? uint64_t(1) << lb : 0;
        }
    w.u32(kGridRevision);
    w.u32(g.full_circle() ? 1u : 0u);
    w.u32(uint32_t(g.mu_bins()));
    w.u32(uint32_t(g.phi_i_nodes()));
    w.u32(uint32_t(comps));
    w.u32(uint32_t(nb));
    w.u64(bins);
    put_f64(w, g.defensive());
    put_f64(w, o.bins_per_order);
    put_f64(w, o.coarsen);
    put_f64(w, o.memory_ratio);
    w.u32(uint32_t(o.min_phi_bins));
    w.u32(uint32_t(o.max_phi_bins));
    w.u32(uint32_t(o.phi_i_nodes));
    w.u32(uint32_t(o.mu_bins));
    for (int k = 0; k < 5; ++k)
        w.u32(crc[k]);
    w.u32(0);
    for (int c = 0; c < comps; ++c)
        for (int jb = 0; jb <= nb; ++jb)
            w.f32(g.marginal(c)[jb]);
    for (int c = 0; c < comps; ++c)
        for (int jb = 0; jb < nb; ++jb)
            w.u8(uint8_t(g.row_bits(g.row(c, jb))));
    w.pad_to(2);
    for (int c = 0; c < comps; ++c)
        for (int jb = 0; jb < nb; ++jb) {
            const uint32_t row = g.row(c, jb);
            const int lb = g.row_bits(row);
            if (!lb)
                continue;
            const uint16_t *p = g.row_cdf(row);
            for (int b = 0; b < (1 << lb); ++b)
                w.u16(p[b]);
        }
}

inline StoredGridHeader parse_grid_header(const unsigned char *b) {
    StoredGridHeader h;
    h.revision = get_u32(b);
    h.flags = get_u32(b + 4);
    h.mu_bins = get_u32(b + 8);
    h.phi_i_nodes = get_u32(b + 12);
    h.components = get_u32(b + 16);
    h.outgoing_bins = get_u32(b + 20);
    h.bins = get_u64(b + 24);
    h.defensive = get_f64(b + 32);
    h.options.bins_per_order = get_f64(b + 40);
    h.options.coarsen = get_f64(b + 48);
    h.options.memory_ratio = get_f64(b + 56);
    h.options.min_phi_bins = int(get_u32(b + 64));
    h.options.max_phi_bins = int(get_u32(b + 68));
    h.options.phi_i_nodes = int(get_u32(b + 72));
    h.options.mu_bins = int(get_u32(b + 76));
    h.options.defensive = h.defensive;
    for (int k = 0; k < 5; ++k)
        h.crc[k] = get_u32(b + 80 + 4 * k);
    h.reserved = get_u32(b + 100);
    return h;
}

// Whether a GRID of header h is this reader's default grid of the table
// whose sections have CRC-32 crc: its revision and options are the build's
// and GridOptions()'s and it was made from these sections. Otherwise the
// reader builds the grid (a file of another build, or a table edited
// after the grid was stored).
inline bool grid_is_current(const StoredGridHeader &h, const uint32_t crc[5]) {
    if (h.revision != kGridRevision || !same_options(h.options, GridOptions()))
        return false;
    for (int k = 0; k < 5; ++k)
        if (h.crc[k] != crc[k])
            return false;
    return true;
}

// What is wrong with the fixed part of a current GRID, given the shape the
// build gives a table of n nodes and largest order K (set in s) and the
// section's size; empty if nothing. (Returned, not thrown: the reader says
// so only once the section's CRC-32 has matched.)
inline std::string grid_header_problem(const StoredGridHeader &h, int n, int K, uint64_t size,
                                       GridShape &s) {
    s = grid_shape(n, K, GridOptions());
    auto differ = [&](const char *field, uint64_t got, uint64_t want) {
        return got == want ? std::string()
                           : std::string(field) + " = " + std::to_string(got) + ", expected " +
                                 std::to_string(want) + " for this table";
    };
    const std::pair<const char *, std::pair<uint64_t, uint64_t>> fields[] = {
        {"flags", {h.flags, s.aniso ? 1 : 0}},
        {"mu_bins", {h.mu_bins, uint64_t(s.S)}},
        {"phi_i nodes", {h.phi_i_nodes, uint64_t(s.P)}},
        {"components", {h.components, s.components()}},
        {"mu_o bins", {h.outgoing_bins, uint64_t(s.outgoing_bins())}},
        {"reserved", {h.reserved, 0}},
    };
    for (const auto &x : fields) {
        const std::string d = differ(x.first, x.second.first, x.second.second);
        if (!d.empty())
            return d;
    }
    if (!(h.defensive == s.eps))
        return "defensive weight " + std::to_string(h.defensive) + ", expected " +
               std::to_string(s.eps);
    const uint64_t cells = uint64_t(h.components) * h.outgoing_bins;
    if (cells > kMaxGridCells)
        return std::to_string(cells) + " cells, more than a grid holds (" +
               std::to_string(kMaxGridCells) + ")";
    if (h.bins > kMaxGridBins)
        return std::to_string(h.bins) + " bins, more than a grid holds (" +
               std::to_string(kMaxGridBins) + ")";
    return differ("size", size, grid_section_bytes(h.components, h.outgoing_bins, h.bins));
}

// The arrays of a current GRID as the reader streams them in.
struct StoredGridArrays {
    std::vector<float> marg;
    std::vector<uint8_t> bits;
    std::vector<uint16_t> cdf;
    bool bad_padding = false;

    void allocate(const StoredGridHeader &h) {
        const size_t comps = h.components, nb = h.outgoing_bins;
        marg.resize(comps * (nb + 1));
        bits.resize(comps * nb);
        cdf.resize(size_t(h.bins));
    }
    // Section bytes p[0 .. len) at position pos (past the header's start).
    void take(const unsigned char *p, uint64_t len, uint64_t pos) {
        const uint64_t m_at = kGridHeaderBytes, b_at = m_at + 4 * uint64_t(marg.size()),
                       pad_at = b_at + bits.size(), c_at = (pad_at + 1) / 2 * 2;
        for (uint64_t q = 0; q < len;) {
            const uint64_t x = pos + q;
            if (x < m_at) {
                q += 1;
            } else if (x < b_at) {
                // (Pieces are multiples of 8 bytes and m_at of 4: no float
                // straddles two.)
                marg[size_t((x - m_at) / 4)] = get_f32(p + q);
                q += 4;
            } else if (x < pad_at) {
                bits[size_t(x - b_at)] = p[q];
                q += 1;
            } else if (x < c_at) {
                bad_padding = bad_padding || p[q] != 0;
                q += 1;
            } else {
                cdf[size_t((x - c_at) / 2)] = get_u16(p + q);
                q += 2;
            }
        }
    }
};

// Checks the arrays of a current GRID of shape s (every rule the queries
// rely on: a component's marginal runs from 0 to 1 without decreasing, or
// is zero with no rows; every bin of mass has a row of 2 .. the largest B
// bins; the rows' sizes add up to the bins stored; each row's units start
// at 0 and do not decrease); throws fail(field, message).
template <typename Fail>
void check_grid_arrays(const GridShape &s, const StoredGridArrays &a, Fail &&fail) {
    const std::string f = "section GRID";
    if (a.bad_padding)
        FBSDF_THROW fail(f, "padding after the row sizes must be zero");
    const size_t comps = s.components(), nb = size_t(s.outgoing_bins());
    const int max_bits = s.max_bits();
    uint64_t bins = 0;
    for (size_t c = 0; c < comps; ++c) {
        const float *m = a.marg.data() + c * (nb + 1);
        const uint8_t *lb = a.bits.data() + c * nb;
        const std::string where = "component " + std::to_string(c) + ": ";
        if (m[nb] == 0.0f) {
            for (size_t jb = 0; jb < nb; ++jb)
                if (m[jb] != 0.0f || lb[jb] != 0)
                    FBSDF_THROW fail(f, where + "a component without density (marginal ending at "
                                                "0) has mass or a row at mu_o bin " +
                                            std::to_string(jb));
            continue;
        }
        if (m[nb] != 1.0f || m[0] != 0.0f)
            FBSDF_THROW fail(f, where + "marginal runs from " + std::to_string(m[0]) + " to " +
                                    std::to_string(m[nb]) + ", expected 0 to 1");
        for (size_t jb = 0; jb < nb; ++jb) {
            if (!(m[jb + 1] >= m[jb]) || !(m[jb + 1] <= 1.0f))
                FBSDF_THROW fail(f, where + "marginal decreases or leaves [0, 1] at mu_o bin " +
                                        std::to_string(jb + 1));
            if (lb[jb] > max_bits || (lb[jb] == 0 && m[jb + 1] > m[jb]))
                FBSDF_THROW fail(f, where + "mu_o bin " + std::to_string(jb) + ": log2 B = " +
                                        std::to_string(int(lb[jb])) + ", expected 1 .. " +
                                        std::to_string(max_bits) +
                                        (m[jb + 1] > m[jb] ? " (the bin has mass)" : " or 0"));
            bins += lb[jb] ? uint64_t(1) << lb[jb] : 0;
        }
    }
    if (bins != a.cdf.size())
        FBSDF_THROW fail(f, "the rows hold " + std::to_string(bins) + " bins, the header says " +
                                std::to_string(a.cdf.size()));
    size_t at = 0;
    for (size_t k = 0; k < a.bits.size(); ++k) {
        if (!a.bits[k])
            continue;
        const size_t B = size_t(1) << a.bits[k];
        if (a.cdf[at] != 0)
            FBSDF_THROW fail(f, "row of cell " + std::to_string(k) + " starts at " +
                                    std::to_string(a.cdf[at]) + " units, expected 0");
        for (size_t b = 1; b < B; ++b)
            if (a.cdf[at + b] < a.cdf[at + b - 1])
                FBSDF_THROW fail(f, "row of cell " + std::to_string(k) + " decreases at bin " +
                                        std::to_string(b));
        at += B;
    }
}

}  // namespace detail
}  // namespace fbsdf
FBSDF_NO_CONTRACT_END
