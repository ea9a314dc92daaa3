#pragma once

// Readers and writer of the SCATFUN files of layerlab / Mitsuba 0.6 /
// pbrt-v3 (version 1, isotropic) and the Layer Laboratory (version 2,
// anisotropic); docs/representation.md section 5 and docs/format.md.
//
// Header (64 bytes, little-endian): "SCATFUN", version byte, then uint32
// flags, nNodes, nCoeffs, (v1) nMaxOrder | (v2) nMaxOrderS, nMaxOrderD,
// nChannels, nBases, nMetadataBytes, nParameters, nParameterValues, float eta,
// float alpha[2], padding. Then nodes, parameter counts and positions, the
// CDF table, the offset table (v1: offset, length; v2: offset, ms, md per
// pair, pair index i * n + o), the coefficients ([channel][basis][...] per
// pair) and the metadata text.
//
// Coefficients convert to the table convention of docs/api.md as: v1 as they
// are (F = sum_d a_d cos(d phi_d)); v2 a[s,d] with d >= 0 stored of the
// symmetric series sum_{s,d=-L..L} a[s,d] e^{i(s phi_s + d phi_d)}, so
// A[s,0] = a[s,0] and A[s,d] = 2 a[s,d] for d >= 1 (exact in float).
// The file's own CDF table is not used: detail/table/build.hpp recomputes it
// in double from the coefficients, which is what the CDF is defined to be.

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "../detail/io/bytes.hpp"
#include "../error.hpp"
#include "../detail/io/file_magic.hpp"
#include "../table.hpp"

#include "../detail/fp_contract.hpp"

FBSDF_NO_CONTRACT_BEGIN
namespace fbsdf {

namespace detail {
constexpr uint32_t kScatfunFlagBSDF = 1, kScatfunFlagExtrapolated = 2;

// Calls each(pair) once per distinct non-empty coefficient range, in offset
// order, and throws overlap(p, q) (pair indices) when two ranges overlap
// without being identical: such a file gives one coefficient two meanings.
// Files keep their pairs in offset order, so the index sort is a fallback.
template <class Overlap, class Each>
inline void check_pair_ranges(const std::vector<TableData::Pair> &pairs, uint32_t channels,
                              const Overlap &overlap, const Each &each) {
    auto end_of = [&](const TableData::Pair &q) {
        return uint64_t(q.offset) + uint64_t(channels) * q.ms * q.md;
    };
    const size_t none = SIZE_MAX;
    size_t prev = none, widest = none;
    uint64_t max_end = 0;
    auto visit = [&](size_t p) {
        const TableData::Pair &q = pairs[p];
        if (prev != none && q.offset == pairs[prev].offset) {
            const TableData::Pair &r = pairs[prev];
            if (q.ms != r.ms || q.md != r.md)
                FBSDF_THROW overlap(p, prev);
            return;  // the same range again
        }
        if (prev != none && q.offset < max_end)
            FBSDF_THROW overlap(p, widest);
        each(q);
        prev = p;
        if (end_of(q) > max_end) {
            max_end = end_of(q);
            widest = p;
        }
    };
    bool sorted = true;
    uint32_t last = 0;
    for (const TableData::Pair &q : pairs)
        if (q.ms) {
            sorted = sorted && q.offset >= last;
            last = q.offset;
        }
    if (sorted) {
        for (size_t p = 0; p < pairs.size(); ++p)
            if (pairs[p].ms)
                visit(p);
        return;
    }
    std::vector<uint32_t> order;
    for (size_t p = 0; p < pairs.size(); ++p)
        if (pairs[p].ms)
            order.push_back(uint32_t(p));
    std::stable_sort(order.begin(), order.end(),
                     [&](uint32_t a, uint32_t b) { return pairs[a].offset < pairs[b].offset; });
    for (uint32_t p : order)
        visit(p);
}
}  // namespace detail

inline bool is_scatfun_file(const std::string &path) {
    std::ifstream in(path, std::ios::binary);
    char magic[7] = {};
    return in.read(magic, 7) && std::memcmp(magic, detail::kScatfunMagic, 7) == 0;
}

inline Table read_scatfun(const std::string &path, const LoadOptions &options = LoadOptions()) {
    using detail::mul_u64;
    detail::FileReader in(path);
    auto fail = [&](const std::string &field, const std::string &msg) {
        return Error(path + ": " + field + ": " + msg);
    };
    if (in.size() < 64)
        FBSDF_THROW fail("header", "file has " + std::to_string(in.size()) +
                                       " bytes, the SCATFUN header alone needs 64");
    unsigned char magic[8];
    in.read_bytes(magic, 8, "header");
    if (std::memcmp(magic, detail::kScatfunMagic, 7) != 0)
        FBSDF_THROW fail("header", "not a SCATFUN file (magic bytes differ)");
    const int version = magic[7];
    if (version != 1 && version != 2)
        FBSDF_THROW fail("version", "expected 1 or 2, got " + std::to_string(version));

    uint32_t h[10];
    in.read_words(h, version == 1 ? 9 : 10, "header");
    float fh[3];
    in.read_words(fh, 3, "header");
    in.skip(64 - in.position(), "header");
    int k = 0;
    const uint32_t flags = h[k++], n_nodes = h[k++], n_coeffs = h[k++];
    const uint32_t max_order_s = version == 1 ? 1 : h[k++];
    const uint32_t max_order_d = h[k++];
    const uint32_t n_channels = h[k++], n_bases = h[k++], n_meta = h[k++];
    const uint32_t n_params = h[k++], n_param_values = h[k++];

    if (flags & detail::kScatfunFlagExtrapolated)
        FBSDF_THROW fail("flags", "harmonic extrapolation (flag 2) is not supported");
    if (!(flags & detail::kScatfunFlagBSDF))
        FBSDF_THROW fail("flags", "expected flag 1 (file contains a BSDF), got " +
                                      std::to_string(flags));
    if (flags & ~(detail::kScatfunFlagBSDF | detail::kScatfunFlagExtrapolated))
        FBSDF_THROW fail("flags", "unknown flag bits in " + std::to_string(flags));
    if (n_nodes < 2 || n_nodes > 65536)
        FBSDF_THROW fail("nNodes", "expected 2 .. 65536, got " + std::to_string(n_nodes));
    if (n_channels != 1 && n_channels != 3)
        FBSDF_THROW fail("nChannels", "expected 1 or 3, got " + std::to_string(n_channels));
    if (n_bases != 1)
        FBSDF_THROW fail("nBases", "textured BSDFs (nBases = " + std::to_string(n_bases) +
                                       ") are not supported; expected 1");
    if (version == 2 && (max_order_s % 2 != 1 || max_order_s > uint32_t(2 * kMaxOrderS + 1)))
        FBSDF_THROW fail("nMaxOrderS", "expected an odd count <= " +
                                           std::to_string(2 * kMaxOrderS + 1) + ", got " +
                                           std::to_string(max_order_s));
    if (max_order_d > uint32_t(kMaxOrderD))
        FBSDF_THROW fail(version == 1 ? "nMaxOrder" : "nMaxOrderD",
                         "expected at most " + std::to_string(kMaxOrderD) + ", got " +
                             std::to_string(max_order_d));

    // Expected size, with every product checked against uint64 overflow.
    const uint64_t n = n_nodes, nn = n * n;
    uint64_t cdf_words = 0, expected = 64, tmp = 0;
    const uint64_t marginal_orders = version == 1 ? 1 : max_order_s / 2 + 1;
    if (!mul_u64(nn, marginal_orders, tmp) || !mul_u64(tmp, n_bases, cdf_words))
        FBSDF_THROW fail("nNodes", "size of the CDF table overflows");
    const uint64_t offset_words = nn * (version == 1 ? 2 : 3);
    const uint64_t parts[] = {4 * n, 4ull * n_params, 4ull * n_param_values, 4 * cdf_words,
                              4 * offset_words, 4ull * n_coeffs, n_meta};
    for (uint64_t part : parts) {
        if (part > UINT64_MAX - expected)
            FBSDF_THROW fail("header", "section sizes overflow");
        expected += part;
    }
    if (expected != in.size())
        FBSDF_THROW fail("size", "header implies " + std::to_string(expected) +
                                     " bytes, file has " + std::to_string(in.size()) +
                                     " (truncated or corrupt)");

    TableData d;
    d.channels = int(n_channels);
    d.eta = fh[0];
    d.alpha[0] = std::isfinite(fh[1]) ? fh[1] : 0.0f;
    d.alpha[1] = std::isfinite(fh[2]) ? fh[2] : 0.0f;
    if (!std::isfinite(d.eta) || !(d.eta > 0.0f))
        FBSDF_THROW fail("eta", "expected a finite positive value, got " + std::to_string(d.eta));

    d.nodes.resize(n_nodes);
    in.read_words(d.nodes.data(), n, "nodes");
    int zeros = 0;
    for (float x : d.nodes)
        zeros += x == 0.0f;
    if (zeros != 2)
        FBSDF_THROW fail("nodes", "expected the doubled mu = 0 node of SCATFUN files, found " +
                                      std::to_string(zeros) + " zeros");
    in.skip(4ull * n_params + 4ull * n_param_values, "parameters");
    in.skip(4 * cdf_words, "CDF table");
    // The offset table is read a chunk at a time straight into the pairs,
    // whose 8-byte entries are narrower than a v2 entry (three words): no
    // copy of the table is held, so the peak allocation stays near the
    // file's size. Orders are checked against the header's maxima
    // (at most kMaxOrderS, kMaxOrderD) before they are narrowed to 16 bits.
    auto where = [&](uint64_t p) {
        return "offset table entry (" + std::to_string(p / n) + ", " + std::to_string(p % n) + ")";
    };
    d.pairs.resize(size_t(nn));
    {
        const size_t words = version == 1 ? 2 : 3, chunk = 1024;
        std::vector<uint32_t> w(words * chunk);
        for (uint64_t first = 0; first < nn; first += chunk) {
            const size_t count = size_t(std::min<uint64_t>(chunk, nn - first));
            in.read_words(w.data(), words * count, "offset table");
            for (size_t e = 0; e < count; ++e) {
                const uint64_t p = first + e;
                const uint32_t *x = w.data() + words * e;
                uint32_t offset = x[0], ms, md;
                if (version == 1) {
                    md = x[1];
                    ms = md ? 1 : 0;
                    if (md > max_order_d)
                        FBSDF_THROW fail(where(p), "length " + std::to_string(md) +
                                                       " exceeds nMaxOrder " +
                                                       std::to_string(max_order_d));
                } else {
                    ms = x[1];
                    md = x[2];
                    if (ms == 0 || md == 0)
                        ms = md = 0;
                    else if (ms % 2 != 1 || ms > max_order_s || md > max_order_d)
                        FBSDF_THROW fail(where(p), "orders " + std::to_string(ms) + " x " +
                                                       std::to_string(md) +
                                                       " exceed the header's " +
                                                       std::to_string(max_order_s) + " x " +
                                                       std::to_string(max_order_d) +
                                                       " or ms is even");
                }
                const uint64_t end = uint64_t(offset) + uint64_t(n_channels) * ms * md;
                if (ms && end > n_coeffs)
                    FBSDF_THROW fail(where(p), "coefficients [" + std::to_string(offset) + ", " +
                                                   std::to_string(end) + ") run past nCoeffs = " +
                                                   std::to_string(n_coeffs));
                TableData::Pair &q = d.pairs[size_t(p)];
                q.offset = ms ? offset : 0;
                q.ms = uint16_t(ms);
                q.md = uint16_t(md);
            }
        }
    }
    d.coeffs.resize(n_coeffs);
    in.read_words(d.coeffs.data(), n_coeffs, "coefficients");
    d.metadata.resize(n_meta);
    in.read_bytes(&d.metadata[0], n_meta, "metadata");

    for (uint64_t c = 0; c < n_coeffs; ++c)
        if (!std::isfinite(d.coeffs[size_t(c)]))
            FBSDF_THROW fail("coefficients",
                             "entry " + std::to_string(c) + " is not a finite number");
    detail::check_pair_ranges(d.pairs, n_channels, [&](size_t p, size_t other) {
        const auto &a = d.pairs[p], &b = d.pairs[other];
        const uint64_t ea = a.offset + uint64_t(n_channels) * a.ms * a.md;
        const uint64_t eb = b.offset + uint64_t(n_channels) * b.ms * b.md;
        return fail(where(p), "coefficients [" + std::to_string(a.offset) + ", " +
                                  std::to_string(ea) + ") overlap those of " + where(other) +
                                  " [" + std::to_string(b.offset) + ", " + std::to_string(eb) +
                                  "); pairs may only share identical ranges");
    }, [&](const TableData::Pair &q) {
        // v2 stores a[s,d] of the symmetric series: A[s,d>=1] = 2 a[s,d].
        // Called once per distinct range, so shared storage is doubled once.
        if (version != 2)
            return;
        for (uint32_t r = 0; r < n_channels * q.ms; ++r)
            for (uint32_t j = 1; j < q.md; ++j)
                d.coeffs[size_t(q.offset) + size_t(r) * q.md + j] *= 2.0f;
    });
    in.close();  // its buffer is not held while the sampling tables are built
    return Table::from_data(std::move(d), path, options);
}

// Writes SCATFUN version 1 (isotropic tables) or 2 (anisotropic), loadable by
// pbrt-v3 / Mitsuba 0.6 (v1) and the Layer Laboratory (v2).
inline void save_scatfun(const Table &t, const std::string &path) {
    const int n = t.node_count(), C = t.channels(), K = t.max_order_s();
    const bool v2 = t.anisotropic();
    const int nm = K + 1;
    detail::ByteWriter w;
    uint64_t total = 0;
    uint32_t max_ms = 0, max_md = 0;
    for (int i = 0; i < n; ++i)
        for (int o = 0; o < n; ++o) {
            const auto &p = t.pair(i, o);
            total += uint64_t(C) * p.ms * p.md;
            max_ms = std::max<uint32_t>(max_ms, p.ms);
            max_md = std::max<uint32_t>(max_md, p.md);
        }
    if (total > UINT32_MAX)
        FBSDF_THROW Error(path + ": table has too many coefficients for SCATFUN (" +
                          std::to_string(total) + ")");
    w.raw(detail::kScatfunMagic, 7);
    w.u8(v2 ? 2 : 1);
    w.u32(detail::kScatfunFlagBSDF);
    w.u32(uint32_t(n));
    w.u32(uint32_t(total));
    if (v2)
        w.u32(max_ms);
    w.u32(max_md);
    w.u32(uint32_t(C));
    w.u32(1);  // nBases
    w.u32(uint32_t(t.metadata().size()));
    w.u32(0);  // nParameters
    w.u32(0);  // nParameterValues
    w.f32(t.eta());
    w.f32(t.data().alpha[0]);
    w.f32(t.data().alpha[1]);
    w.pad_to(64);
    for (int k = 0; k < n; ++k)
        w.f32(t.nodes()[k]);
    // CDF table: v1 [i][o], v2 [o][i][j] with (max_ms / 2 + 1) orders.
    if (!v2) {
        for (int i = 0; i < n; ++i)
            for (int o = 0; o < n; ++o)
                w.f32(float(detail::table_state(t).cdf(i, o)[0]));
    } else {
        const int file_nm = int(max_ms / 2 + 1);
        for (int o = 0; o < n; ++o)
            for (int i = 0; i < n; ++i)
                for (int j = 0; j < file_nm; ++j)
                    w.f32(j < nm ? float(detail::table_state(t).cdf(i, o)[j]) : 0.0f);
    }
    uint32_t offset = 0;
    for (int i = 0; i < n; ++i)
        for (int o = 0; o < n; ++o) {
            const auto &p = t.pair(i, o);
            w.u32(p.ms ? offset : 0);
            if (v2)
                w.u32(p.ms);
            w.u32(p.md);
            offset += uint32_t(C) * p.ms * p.md;
        }
    std::vector<float> scratch;
    for (int i = 0; i < n; ++i)
        for (int o = 0; o < n; ++o) {
            const auto &p = t.pair(i, o);
            const float *c = t.pair_coeffs(p, scratch);
            for (uint32_t r = 0; r < uint32_t(C) * p.ms; ++r)
                for (uint32_t j = 0; j < p.md; ++j)
                    w.f32(v2 && j > 0 ? c[r * p.md + j] * 0.5f : c[r * p.md + j]);
        }
    w.raw(t.metadata().data(), t.metadata().size());
    w.save(path);
}

}  // namespace fbsdf
FBSDF_NO_CONTRACT_END
