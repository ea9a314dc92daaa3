#pragma once

// The compact .fbsdf format: writer, reader entry points and sizes; docs/format.md is the
// specification (section numbers below refer to it). In short: a 64-byte
// header, a directory of sections (tag, CRC-32, offset, size), and the
// sections NODE, ROWS, PAIR, COEF, optionally SAMP, and META, each starting
// at a multiple of 64 bytes so that a mapped file can be used in place.
// Coefficients are float32 or float16, per pair [channel][s + K][d] in the
// table convention of docs/api.md; empty pairs cost nothing beyond their
// row's range.

#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "../detail/fp_contract.hpp"
#include "../detail/io/bytes.hpp"
#include "../detail/io/crc32.hpp"
#include "../detail/io/fbsdf_grid.hpp"
#include "../detail/io/fbsdf_layout.hpp"
#include "../detail/io/fbsdf_reader.hpp"
#include "../detail/io/file_magic.hpp"
#include "../detail/math/half.hpp"
#include "../detail/math/spline.hpp"
#include "../error.hpp"
#include "../table.hpp"

FBSDF_NO_CONTRACT_BEGIN
namespace fbsdf {

// Bytes of the .fbsdf file that save_fbsdf writes for `t`.
inline uint64_t fbsdf_bytes(const Table &t, Precision precision = Precision::f32,
                            bool sampling_tables = false) {
    const uint64_t n = uint64_t(t.node_count());
    const detail::RowRanges rows = detail::row_ranges(t);
    const uint64_t nsec = sampling_tables ? 6 : 5;
    uint64_t size = detail::align_up(detail::kFbsdfHeaderBytes + nsec * detail::kFbsdfEntryBytes);
    size = detail::align_up(size + 4 * n);
    size = detail::align_up(size + 8 * n);
    size = detail::align_up(size + 8 * rows.entries);
    size = detail::align_up(size + (precision == Precision::f16 ? 2 : 4) *
                                       detail::coefficient_count(t));
    if (sampling_tables) {
        uint64_t words = n * n * uint64_t(detail::table_state(t).marginal_orders());
        size = detail::align_up(size + (4 * words + 7) / 8 * 8 + 8 * words);
    }
    return size + detail::metadata_json(t.metadata()).size();
}

// Bytes of the SCATFUN file that save_scatfun writes for `t` (version 1 for
// isotropic tables, 2 otherwise; docs/representation.md section 5).
inline uint64_t scatfun_bytes(const Table &t) {
    const uint64_t n = uint64_t(t.node_count());
    const bool v2 = t.anisotropic();
    const uint64_t cdf = v2 ? n * n * uint64_t(t.max_order_s() + 1) : n * n;
    return 64 + 4 * n + 4 * cdf + 4 * n * n * (v2 ? 3 : 2) + 4 * detail::coefficient_count(t) +
           t.metadata().size();
}

namespace detail {
// Whether t's own grid is what a reader builds for t written with metadata
// `meta`, in f16 or not: the build reads the coefficients, the nodes and the
// table's bytes (which count the metadata and the coefficient array), so
// those must read back the same.
inline bool grid_as_written(const Table &t, const std::string &meta, bool f16) {
    const TableState &s = table_state(t);
    if (s.grid().empty() || meta != t.metadata() || coefficient_count(t) != t.coeff_count())
        return false;
    if (!f16 || t.f16())
        return true;
    for (float v : t.data().coeffs)
        if (half_to_float(float_to_half(v)) != v)
            return false;
    return true;
}
}  // namespace detail

inline std::vector<unsigned char> encode_fbsdf(const Table &t, const FbsdfOptions &opt = {}) {
    using namespace detail;
    const int n = t.node_count(), C = t.channels();
    const bool f16 = opt.precision == Precision::f16;
    const RowRanges rows = row_ranges(t);
    const uint64_t ncoef = coefficient_count(t);
    if (n > 65535)
        FBSDF_THROW Error(t.name() + ": .fbsdf holds at most 65535 nodes, the table has " +
                          std::to_string(n));
    if (ncoef > UINT32_MAX)
        FBSDF_THROW Error(t.name() + ": too many coefficients for .fbsdf (" +
                          std::to_string(ncoef) + ", at most 2^32 - 1)");

    struct Section {
        uint32_t tag;
        ByteWriter w;
    };
    std::vector<Section> sec;
    sec.push_back({kTagNode, {}});
    for (int k = 0; k < n; ++k)
        sec.back().w.f32(t.nodes()[k]);
    sec.push_back({kTagRows, {}});
    for (int i = 0; i < n; ++i) {
        sec.back().w.u32(rows.first[size_t(i)]);
        sec.back().w.u16(rows.begin[size_t(i)]);
        sec.back().w.u16(rows.end[size_t(i)]);
    }
    sec.push_back({kTagPair, {}});
    sec.push_back({kTagCoef, {}});
    ByteWriter &pw = sec[2].w, &cw = sec[3].w;
    std::vector<float> scratch;
    uint32_t offset = 0;
    for (int i = 0; i < n; ++i)
        for (int o = rows.begin[size_t(i)]; o < rows.end[size_t(i)]; ++o) {
            const auto &p = t.pair(i, o);
            pw.u32(p.md ? offset : 0);
            pw.u16(uint16_t(p.ms));
            pw.u16(uint16_t(p.md));
            const float *c = t.pair_coeffs(p, scratch);
            const uint32_t count = uint32_t(C) * p.ms * p.md;
            for (uint32_t k = 0; k < count; ++k) {
                if (f16) {
                    uint16_t h = float_to_half(c[k]);
                    if (!is_finite_half(h))
                        FBSDF_THROW Error(t.name() + ": coefficient " + std::to_string(c[k]) +
                                          " of pair (" + std::to_string(i) + ", " +
                                          std::to_string(o) +
                                          ") exceeds the float16 range (65504); use f32");
                    cw.u16(h);
                } else {
                    cw.f32(c[k]);
                }
            }
            offset += count;
        }
    if (opt.sampling_tables) {
        // Section 5.5: the tables of the coefficients as stored, so for f16
        // those of the rounded values (what a reader of COEF rebuilds). The
        // marginal M_j = A[-j, j] is a coefficient, so rounding it rounds the
        // marginal; the CDF integrates the spline as Table does.
        sec.push_back({kTagSamp, {}});
        ByteWriter &sw = sec.back().w;
        const int nm = detail::table_state(t).marginal_orders();
        auto stored = [f16](float v) { return f16 ? half_to_float(float_to_half(v)) : v; };
        for (int i = 0; i < n; ++i)
            for (int o = 0; o < n; ++o)
                for (int j = 0; j < nm; ++j)
                    sw.f32(stored(detail::table_state(t).marginal(i, o)[j]));
        while (sw.bytes.size() % 8)
            sw.u8(0);
        std::vector<double> cdf(size_t(n) * size_t(n) * size_t(nm)),
            values(static_cast<size_t>(n)), cum(static_cast<size_t>(n));
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < nm; ++j) {
                for (int o = 0; o < n; ++o)
                    values[size_t(o)] = double(stored(detail::table_state(t).marginal(i, o)[j]));
                integrate_catmull_rom(t.nodes(), n, values.data(), cum.data());
                for (int o = 0; o < n; ++o)
                    cdf[(size_t(i) * size_t(n) + size_t(o)) * size_t(nm) + size_t(j)] =
                        cum[size_t(o)];
            }
        for (double v : cdf) {
            uint64_t bits;
            std::memcpy(&bits, &v, 8);
            sw.u64(bits);
        }
    }
    const std::string meta = metadata_json(t.metadata());
    const GridData *grid = opt.sampling_grid ? &table_state(t).grid() : nullptr;
    Table stored;
    if (grid && !grid_as_written(t, meta, f16)) {
        // The grid a reader builds for the table as written (f16 rounding,
        // canonical metadata and offsets change what the build sees): that
        // of the file read back.
        FbsdfOptions plain = opt;
        plain.sampling_grid = false;
        const std::vector<unsigned char> bytes = encode_fbsdf(t, plain);
        MemoryBytes src(bytes.data(), bytes.size());
        stored = decode_fbsdf_from(src, t.name(), LoadOptions());
        grid = &table_state(stored).grid();
    }
    if (grid && !grid->empty()) {
        // Section 5.7: tied to the sections it was made from.
        uint32_t crc[5];
        for (int k = 0; k < 4; ++k)
            crc[k] = crc32(sec[size_t(k)].w.bytes.data(), sec[size_t(k)].w.bytes.size());
        crc[4] = crc32(meta.data(), meta.size());
        sec.push_back({kTagGrid, {}});
        write_grid_section(sec.back().w, *grid, crc);
    }
    const bool with_grid = sec.back().tag == kTagGrid;
    sec.push_back({kTagMeta, {}});
    sec.back().w.raw(meta.data(), meta.size());

    uint32_t flags = (t.anisotropic() ? kFlagAnisotropic : 0) | (f16 ? kFlagF16 : 0) |
                     (opt.sampling_tables ? kFlagSampling : 0);
    ByteWriter out;
    out.raw(kFbsdfMagic, 8);
    out.u16(kFbsdfMajor);
    out.u16(with_grid ? kFbsdfMinorGrid : kFbsdfMinor);
    out.u32(flags);
    out.u32(uint32_t(C));
    out.u32(uint32_t(n));
    out.u32(uint32_t(t.max_order_s()));
    out.u32(uint32_t(t.max_order_d()));
    out.u64(ncoef);
    out.f32(t.eta());
    out.f32(t.data().alpha[0]);
    out.f32(t.data().alpha[1]);
    out.u32(uint32_t(sec.size()));
    // Directory: offsets follow from the sizes, each section 64-byte aligned.
    uint64_t pos = align_up(kFbsdfHeaderBytes + sec.size() * kFbsdfEntryBytes);
    ByteWriter dir;
    for (const auto &s : sec) {
        dir.u32(s.tag);
        dir.u32(crc32(s.w.bytes.data(), s.w.bytes.size()));
        dir.u64(pos);
        dir.u64(s.w.bytes.size());
        pos = align_up(pos + s.w.bytes.size());
    }
    uint32_t hcrc = crc32(out.bytes.data(), out.bytes.size());
    hcrc = crc32(dir.bytes.data(), dir.bytes.size(), hcrc);
    out.u32(hcrc);
    out.u32(0);
    out.raw(dir.bytes.data(), dir.bytes.size());
    for (size_t k = 0; k < sec.size(); ++k) {
        out.pad_to(size_t(kFbsdfAlign));
        out.raw(sec[k].w.bytes.data(), sec[k].w.bytes.size());
    }
    return out.bytes;
}

inline void save_fbsdf(const Table &t, const std::string &path, const FbsdfOptions &opt = {}) {
    detail::ByteWriter w;
    w.bytes = encode_fbsdf(t, opt);
    w.save(path);
}

// Decodes a whole .fbsdf file held in memory; `name` appears in errors.
inline Table decode_fbsdf(const unsigned char *b, uint64_t size, const std::string &name,
                          const LoadOptions &options = LoadOptions()) {
    detail::MemoryBytes src(b, size);
    return detail::decode_fbsdf_from(src, name, options);
}

inline bool is_fbsdf_file(const std::string &path) {
    std::ifstream in(path, std::ios::binary);
    unsigned char magic[8] = {};
    return in.read(reinterpret_cast<char *>(magic), 8) &&
           std::memcmp(magic, detail::kFbsdfMagic, 8) == 0;
}

inline std::vector<unsigned char> read_file_bytes(const std::string &path) {
    detail::FileReader in(path);
    std::vector<unsigned char> bytes(size_t(in.size()));
    in.read_bytes(bytes.data(), in.size(), "file");
    return bytes;
}

// Reads an .fbsdf file one section at a time (section 6): the transient
// memory is one section (or a piece of kFbsdfChunk bytes), not the file.
inline Table read_fbsdf(const std::string &path, const LoadOptions &options = LoadOptions()) {
    detail::FileBytes src(path);
    return detail::decode_fbsdf_from(src, path, options);
}

// The checked header of an .fbsdf file (what `fbsdf info` reports); reads
// only the header and the directory.
inline FbsdfHeader read_fbsdf_header(const std::string &path) {
    detail::FileBytes src(path);
    std::vector<unsigned char> dir;
    return detail::read_header(src, path, dir);
}

}  // namespace fbsdf
FBSDF_NO_CONTRACT_END
