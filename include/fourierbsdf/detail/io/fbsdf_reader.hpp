#pragma once

// The .fbsdf reader (docs/format.md sections 3-6): the header and the
// directory, then one section at a time from a byte source (bytes.hpp's
// MemoryBytes or FileBytes), each checked (CRC-32, bounds, orders, offsets)
// before a Table is built from it, so that a file is never held whole.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "../../error.hpp"
#include "../../table.hpp"
#include "../fp_contract.hpp"
#include "../math/half.hpp"
#include "../math/spline.hpp"
#include "bytes.hpp"
#include "crc32.hpp"
#include "fbsdf_grid.hpp"
#include "fbsdf_layout.hpp"
#include "file_magic.hpp"

FBSDF_NO_CONTRACT_BEGIN
namespace fbsdf {
namespace detail {

// Large sections (COEF as f16, SAMP, unknown tags) are read in pieces of
// this many bytes (a multiple of 8: no f16, f32 or f64 value straddles two).
// Small next to a table, so that the pieces are not the largest transient of
// a small file's load (loading holds at most 1.5 x the file).
constexpr uint64_t kFbsdfChunk = uint64_t(1) << 14;

// The reader's limit on the per-pair arrays (section 6): loading holds an
// 8-byte entry for every one of the n^2 pairs, and the table the sampling
// tables (section 5.5) of every slot, even where the sparse file stores
// nothing; the bound is the dense one of before the slots, 12 (maxK + 2)
// bytes a pair.
constexpr uint64_t kPairArrayBytesPerFileByte = 32, kPairArrayBytesFloor = uint64_t(16) << 20;

inline uint64_t pair_array_bytes(uint64_t nodes, uint64_t max_k) {
    return nodes * nodes * 12 * (max_k + 2);  // <= 65535^2 * 12 * 257 < 2^44
}

struct Span {
    uint64_t offset = 0, size = 0;
    uint32_t crc = 0;
    bool present = false;
};

inline Error crc_error(const std::string &name, const std::string &tag) {
    return Error(name + ": section " + tag + ": CRC-32 does not match (section corrupt)");
}

// Reads a whole section into `dst` and checks its CRC-32.
template <typename Source>
void read_section(Source &src, const Span &s, void *dst, const std::string &tag,
                  const std::string &name) {
    src.read(s.offset, dst, s.size, "section " + tag);
    if (crc32(dst, size_t(s.size)) != s.crc)
        FBSDF_THROW crc_error(name, tag);
}

// Reads a section piece by piece, handing each to each(bytes, count, position
// in the section), then checks its CRC-32. Callers defer errors about the
// content until this returns, so that a corrupt section reads as corrupt.
template <typename Source, typename Each>
void stream_section(Source &src, const Span &s, const std::string &tag, const std::string &name,
                    Each &&each) {
    std::vector<unsigned char> buf(size_t(std::min(s.size, kFbsdfChunk)));
    uint32_t crc = 0;
    for (uint64_t done = 0; done < s.size;) {
        const uint64_t len = std::min(s.size - done, kFbsdfChunk);
        src.read(s.offset + done, buf.data(), len, "section " + tag);
        crc = crc32(buf.data(), size_t(len), crc);
        each(static_cast<const unsigned char *>(buf.data()), len, done);
        done += len;
    }
    if (crc != s.crc)
        FBSDF_THROW crc_error(name, tag);
}

// Reads and checks the header and the directory (sections 3, 4); `dir`
// receives the directory's bytes.
template <typename Source>
FbsdfHeader read_header(Source &src, const std::string &name, std::vector<unsigned char> &dir) {
    auto fail = [&](const std::string &field, const std::string &msg) {
        return Error(name + ": " + field + ": " + msg);
    };
    const uint64_t size = src.size();
    if (size < kFbsdfHeaderBytes)
        FBSDF_THROW fail("header", "file has " + std::to_string(size) +
                                       " bytes, the .fbsdf header alone needs 64");
    unsigned char b[kFbsdfHeaderBytes];
    src.read(0, b, kFbsdfHeaderBytes, "header");
    if (std::memcmp(b, kFbsdfMagic, 8) != 0)
        FBSDF_THROW fail("magic",
                         "not an .fbsdf file (expected the bytes 89 46 42 53 44 46 0D 0A)");
    FbsdfHeader h;
    h.version_major = get_u16(b + 8);
    h.version_minor = get_u16(b + 10);
    h.flags = get_u32(b + 12);
    h.channels = get_u32(b + 16);
    h.nodes = get_u32(b + 20);
    h.max_order_s = get_u32(b + 24);
    h.max_order_d = get_u32(b + 28);
    h.coefficients = get_u64(b + 32);
    h.eta = get_f32(b + 40);
    h.alpha[0] = get_f32(b + 44);
    h.alpha[1] = get_f32(b + 48);
    h.sections = get_u32(b + 52);
    if (h.version_major != kFbsdfMajor)
        FBSDF_THROW fail("version", "major version " + std::to_string(h.version_major) +
                                        " is not supported (this reader reads 1.x)");
    if (h.flags & ~kFlagsKnown)
        FBSDF_THROW fail("flags", "unknown flag bits in " + std::to_string(h.flags));
    if (h.flags & kFlagComplex)
        FBSDF_THROW fail("flags", "complex coefficients (flag 4) are not supported by this reader");
    if (h.channels != 1 && h.channels != 3)
        FBSDF_THROW fail("channels", "expected 1 or 3, got " + std::to_string(h.channels));
    if (h.nodes < 2 || h.nodes > 65535)
        FBSDF_THROW fail("nodes", "expected 2 .. 65535, got " + std::to_string(h.nodes));
    if (h.max_order_s > uint32_t(kMaxOrderS))
        FBSDF_THROW fail("max_order_s", "expected at most " + std::to_string(kMaxOrderS) +
                                            ", got " + std::to_string(h.max_order_s));
    if (h.max_order_d > uint32_t(kMaxOrderD))
        FBSDF_THROW fail("max_order_d", "expected at most " + std::to_string(kMaxOrderD) +
                                            ", got " + std::to_string(h.max_order_d));
    if (((h.flags & kFlagAnisotropic) != 0) != (h.max_order_s > 0))
        FBSDF_THROW fail("flags", "the anisotropic flag disagrees with max_order_s = " +
                                      std::to_string(h.max_order_s));
    if (h.coefficients > UINT32_MAX)
        FBSDF_THROW fail("coefficients", "expected at most 2^32 - 1, got " +
                                             std::to_string(h.coefficients));
    if (!(std::isfinite(h.eta) && h.eta > 0.0f))
        FBSDF_THROW fail("eta", "expected a finite positive value");
    if (!(std::isfinite(h.alpha[0]) && std::isfinite(h.alpha[1])))
        FBSDF_THROW fail("alpha", "expected finite values");
    if (h.sections < 5 || h.sections > 64)
        FBSDF_THROW fail("sections", "expected 5 .. 64 directory entries, got " +
                                         std::to_string(h.sections));
    if (get_u32(b + 60) != 0)
        FBSDF_THROW fail("reserved", "header bytes 60 .. 63 must be zero, got " +
                                         std::to_string(get_u32(b + 60)));
    const uint64_t dir_end = kFbsdfHeaderBytes + uint64_t(h.sections) * kFbsdfEntryBytes;
    if (dir_end > size)
        FBSDF_THROW fail("directory", "file ends at byte " + std::to_string(size) +
                                          ", the section directory needs " +
                                          std::to_string(dir_end));
    dir.resize(size_t(dir_end - kFbsdfHeaderBytes));  // <= 64 entries
    src.read(kFbsdfHeaderBytes, dir.data(), dir.size(), "directory");
    uint32_t crc = crc32(b, 56);
    crc = crc32(dir.data(), dir.size(), crc);
    if (crc != get_u32(b + 56))
        FBSDF_THROW fail("header checksum", "CRC-32 of the header and directory does not match "
                                            "(file corrupt)");
    return h;
}

template <typename Source>
Table decode_fbsdf_from(Source &src, const std::string &name, const LoadOptions &options) {
    auto fail = [&](const std::string &field, const std::string &msg) {
        return Error(name + ": " + field + ": " + msg);
    };
    std::vector<unsigned char> dir;
    const FbsdfHeader h = read_header(src, name, dir);
    const uint64_t size = src.size();
    const uint64_t n = h.nodes, C = h.channels;
    const bool f16 = (h.flags & kFlagF16) != 0;

    // Directory (section 4): required sections once each, aligned, inside the
    // file, not overlapping. A section's CRC-32 is checked when it is read;
    // those of unknown tags here, which are otherwise skipped.
    Span node, rows, pair, coef, samp, meta, gsec;
    std::vector<std::pair<uint64_t, uint64_t>> spans;
    const uint64_t dir_end = kFbsdfHeaderBytes + dir.size();
    for (uint32_t k = 0; k < h.sections; ++k) {
        const unsigned char *e = dir.data() + k * kFbsdfEntryBytes;
        const uint32_t tag = get_u32(e), crc = get_u32(e + 4);
        const uint64_t off = get_u64(e + 8), len = get_u64(e + 16);
        const std::string where = "section " + tag_name(tag);
        if (off % kFbsdfAlign != 0)
            FBSDF_THROW fail(where, "offset " + std::to_string(off) + " is not a multiple of 64");
        if (off < dir_end || off > size || len > size - off)
            FBSDF_THROW fail(where, "bytes [" + std::to_string(off) + ", +" + std::to_string(len) +
                                        ") lie outside the file's " + std::to_string(size) +
                                        " bytes (after the directory)");
        for (const auto &s : spans)
            if (off < s.first + s.second && s.first < off + len)
                FBSDF_THROW fail(where, "overlaps another section");
        spans.push_back({off, len});
        Span *dst = tag == kTagNode   ? &node
                    : tag == kTagRows ? &rows
                    : tag == kTagPair ? &pair
                    : tag == kTagCoef ? &coef
                    : tag == kTagSamp ? &samp
                    : tag == kTagMeta ? &meta
                    : tag == kTagGrid ? &gsec
                                      : nullptr;
        if (!dst) {
            stream_section(src, Span{off, len, crc, true}, tag_name(tag), name,
                           [](const unsigned char *, uint64_t, uint64_t) {});
            continue;
        }
        if (dst->present)
            FBSDF_THROW fail(where, "appears twice");
        *dst = {off, len, crc, true};
    }
    const char *names[] = {"NODE", "ROWS", "PAIR", "COEF", "META"};
    const Span *req[] = {&node, &rows, &pair, &coef, &meta};
    for (int k = 0; k < 5; ++k)
        if (!req[k]->present)
            FBSDF_THROW fail("section " + std::string(names[k]), "missing");
    if (samp.present != ((h.flags & kFlagSampling) != 0))
        FBSDF_THROW fail("section SAMP", samp.present ? "present but flag 8 is not set"
                                                      : "flag 8 is set but the section is missing");

    // Every size follows from the header (and ROWS for PAIR) and is checked
    // before anything is allocated; all sections lie inside the file, so no
    // buffer exceeds the file's length.
    auto expect_size = [&](const Span &s, uint64_t bytes, const char *tag) {
        if (s.size != bytes)
            FBSDF_THROW fail(std::string("section ") + tag, std::to_string(s.size) +
                             " bytes, expected " + std::to_string(bytes));
    };
    expect_size(node, 4 * n, "NODE");
    expect_size(rows, 8 * n, "ROWS");
    expect_size(coef, (f16 ? 2 : 4) * h.coefficients, "COEF");
    const uint64_t samp_words = n * n * (uint64_t(h.max_order_s) + 1);
    const uint64_t samp_cdf_at = (4 * samp_words + 7) / 8 * 8;
    if (samp.present)
        expect_size(samp, samp_cdf_at + 8 * samp_words, "SAMP");
    // A sparse file may describe a grid far larger than itself (empty rows
    // cost 8 bytes each): refuse what no real table needs (section 6).
    const uint64_t grid = pair_array_bytes(n, h.max_order_s);
    if (grid > kPairArrayBytesFloor &&
        (grid - kPairArrayBytesFloor + kPairArrayBytesPerFileByte - 1) / kPairArrayBytesPerFileByte > size)
        FBSDF_THROW fail("nodes", std::to_string(n) + " nodes and max K " +
                                      std::to_string(h.max_order_s) + " need " +
                                      std::to_string(grid) +
                                      " bytes of per-pair tables for a file of " +
                                      std::to_string(size) +
                                      " bytes; this reader accepts at most " +
                                      std::to_string(kPairArrayBytesPerFileByte) +
                                      " x the file size + " +
                                      std::to_string(kPairArrayBytesFloor >> 20) + " MiB");

    TableData d;
    d.channels = int(C);
    d.eta = h.eta;
    d.alpha[0] = h.alpha[0];
    d.alpha[1] = h.alpha[1];
    // NODE and an f32 COEF are arrays of their element type (section 1): read
    // straight into the table's storage.
    d.nodes.resize(size_t(n));
    read_section(src, node, d.nodes.data(), "NODE", name);
    if (!host_is_little_endian())
        byteswap4(d.nodes.data(), d.nodes.size());

    // ROWS and PAIR (section 5.2, 5.3): canonical, so offsets are the
    // running sum of the block sizes in pair order.
    std::vector<unsigned char> rb(size_t(rows.size));
    read_section(src, rows, rb.data(), "ROWS", name);
    uint64_t entries = 0;
    for (uint64_t i = 0; i < n; ++i) {
        const unsigned char *r = rb.data() + 8 * i;
        const uint32_t first = get_u32(r);
        const uint16_t begin = get_u16(r + 4), end = get_u16(r + 6);
        const std::string where = "ROWS[" + std::to_string(i) + "]";
        if (begin > end || end > n || (begin == end && begin != 0))
            FBSDF_THROW fail(where, "column range [" + std::to_string(begin) + ", " +
                                        std::to_string(end) + ") is invalid for " +
                                        std::to_string(n) + " nodes");
        if (first != entries)
            FBSDF_THROW fail(where, "first entry " + std::to_string(first) + ", expected " +
                                        std::to_string(entries) + " (rows are stored in order)");
        entries += end - begin;
    }
    expect_size(pair, 8 * entries, "PAIR");
    d.pairs.assign(size_t(n * n), TableData::Pair());
    uint64_t running = 0;
    uint32_t seen_ms = 0, seen_md = 0;
    {
        std::vector<unsigned char> pb(size_t(pair.size));
        read_section(src, pair, pb.data(), "PAIR", name);
        const unsigned char *e = pb.data();
        for (uint64_t i = 0; i < n; ++i) {
            const unsigned char *r = rb.data() + 8 * i;
            const uint16_t begin = get_u16(r + 4), end = get_u16(r + 6);
            for (uint32_t o = begin; o < end; ++o, e += 8) {
                const uint32_t off = get_u32(e), ms = get_u16(e + 4), md = get_u16(e + 6);
                const std::string where =
                    "PAIR (" + std::to_string(i) + ", " + std::to_string(o) + ")";
                if ((ms == 0) != (md == 0))
                    FBSDF_THROW fail(where, "ms and md must both be zero or both positive");
                if (ms % 2 == 0 && ms != 0)
                    FBSDF_THROW fail(where, "ms = " + std::to_string(ms) + " is even");
                if (ms > 2 * h.max_order_s + 1 || md > h.max_order_d)
                    FBSDF_THROW fail(where, "orders " + std::to_string(ms) + " x " +
                                                std::to_string(md) +
                                                " exceed the header's maxima " +
                                                std::to_string(2 * h.max_order_s + 1) + " x " +
                                                std::to_string(h.max_order_d));
                if (md == 0) {
                    if (off != 0)
                        FBSDF_THROW fail(where, "empty pair with a non-zero offset");
                    continue;
                }
                if (off != running)
                    FBSDF_THROW fail(where, "offset " + std::to_string(off) + ", expected " +
                                                std::to_string(running) +
                                                " (blocks are stored in order)");
                running += C * ms * md;
                if (running > h.coefficients)
                    FBSDF_THROW fail(where, "coefficients run past the header's count " +
                                                std::to_string(h.coefficients));
                d.pairs[size_t(i * n + o)] = {off, uint16_t(ms), uint16_t(md)};
                seen_ms = std::max(seen_ms, ms);
                seen_md = std::max(seen_md, md);
            }
        }
    }
    if (running != h.coefficients)
        FBSDF_THROW fail("coefficients", "header says " + std::to_string(h.coefficients) +
                                             ", the pairs use " + std::to_string(running));
    if (seen_ms / 2 != h.max_order_s || seen_md != h.max_order_d)
        FBSDF_THROW fail("max orders", "header says " + std::to_string(h.max_order_s) + " x " +
                                           std::to_string(h.max_order_d) + ", the pairs reach " +
                                           std::to_string(seen_ms / 2) + " x " +
                                           std::to_string(seen_md));

    if (f16 && options.keep_f16) {
        // Kept as binary16 (LoadOptions): the table holds the file's bytes.
        d.coeffs_f16.resize(size_t(h.coefficients));
        uint16_t *out = d.coeffs_f16.data();
        stream_section(src, coef, "COEF", name,
                       [&](const unsigned char *p, uint64_t len, uint64_t) {
                           for (uint64_t k = 0; k + 1 < len; k += 2)
                               *out++ = get_u16(p + k);
                       });
        for (size_t k = 0; k < d.coeffs_f16.size(); ++k)
            if (!is_finite_half(d.coeffs_f16[k]))
                FBSDF_THROW fail("COEF[" + std::to_string(k) + "]", "not a finite number");
    } else if (f16) {
        d.coeffs.resize(size_t(h.coefficients));
        float *out = d.coeffs.data();
        stream_section(src, coef, "COEF", name,
                       [&](const unsigned char *p, uint64_t len, uint64_t) {
                           for (uint64_t k = 0; k + 1 < len; k += 2)
                               *out++ = half_to_float(get_u16(p + k));
                       });
    } else {
        d.coeffs.resize(size_t(h.coefficients));
        read_section(src, coef, d.coeffs.data(), "COEF", name);
        if (!host_is_little_endian())
            byteswap4(d.coeffs.data(), d.coeffs.size());
    }
    for (size_t k = 0; k < d.coeffs.size(); ++k)
        if (!std::isfinite(d.coeffs[k]))
            FBSDF_THROW fail("COEF[" + std::to_string(k) + "]", "not a finite number");

    d.metadata.resize(size_t(meta.size));
    read_section(src, meta, &d.metadata[0], "META", name);
    size_t at = 0;
    if (!json::valid_utf8(d.metadata, at))
        FBSDF_THROW fail("section META", "invalid UTF-8 at byte " + std::to_string(at));
    if (!json::valid_object(d.metadata, at))
        FBSDF_THROW fail("section META", "not a JSON object (parse stops at byte " +
                                             std::to_string(at) + ")");

    // GRID (section 5.7): taken instead of a build where it is this reader's
    // default grid of these very sections; otherwise only its CRC-32 is
    // checked, as for an unknown tag. Its sizes are checked before anything
    // is allocated for it, its content once its CRC-32 has matched.
    StoredGridHeader gh;
    GridShape gshape;
    bool use_grid = false;
    std::string grid_problem;
    if (gsec.present) {
        if (gsec.size < kGridHeaderBytes)
            FBSDF_THROW fail("section GRID", std::to_string(gsec.size) +
                                                 " bytes, expected at least " +
                                                 std::to_string(kGridHeaderBytes));
        unsigned char gb[kGridHeaderBytes];
        src.read(gsec.offset, gb, kGridHeaderBytes, "section GRID");
        gh = parse_grid_header(gb);
        const uint32_t crcs[5] = {node.crc, rows.crc, pair.crc, coef.crc, meta.crc};
        use_grid = options.sampling_grid && grid_is_current(gh, crcs);
        if (use_grid)
            grid_problem =
                grid_header_problem(gh, int(n), int(h.max_order_s), gsec.size, gshape);
    }

    if (!samp.present && !gsec.present)
        src.release();  // (SAMP and GRID are read after the table is built)
    LoadOptions build = options;
    build.sampling_grid = options.sampling_grid && !use_grid;
    Table t = Table::from_data(std::move(d), name, build);
    if (samp.present) {
        // Section 5.5: the reader rebuilds the sampling tables and checks that
        // the stored ones agree (relative 1e-5), so a stale SAMP is caught.
        const uint64_t nm = uint64_t(detail::table_state(t).marginal_orders());
        uint64_t bad = UINT64_MAX;
        bool bad_padding = false;
        auto entry_ok = [&](uint64_t k, bool is_cdf, const unsigned char *p) {
            const uint64_t pair_index = k / nm, j = k % nm;
            const int i = int(pair_index / n), o = int(pair_index % n);
            if (!is_cdf) {
                const double m = double(get_f32(p)), m0 = double(detail::table_state(t).marginal(i, o)[j]);
                return std::abs(m - m0) <= 1e-5 * (std::abs(m0) + 1e-30);
            }
            const uint64_t bits = get_u64(p);
            double c;
            std::memcpy(&c, &bits, 8);
            // (The table keeps its CDF as float: relative to the entry too.)
            const double c0 = double(detail::table_state(t).cdf(i, o)[j]);
            const double scale = double(std::abs(detail::table_state(t).cdf(i, int(n) - 1)[0])) + std::abs(c0) + 1e-30;
            return std::abs(c - c0) <= 1e-5 * scale;
        };
        stream_section(src, samp, "SAMP", name,
                       [&](const unsigned char *p, uint64_t len, uint64_t pos) {
                           for (uint64_t q = 0; q < len;) {
                               const uint64_t x = pos + q;
                               if (x < 4 * samp_words) {
                                   if (bad == UINT64_MAX && !entry_ok(x / 4, false, p + q))
                                       bad = x / 4;
                                   q += 4;
                               } else if (x < samp_cdf_at) {
                                   bad_padding = bad_padding || p[q] != 0;
                                   q += 1;
                               } else {
                                   const uint64_t k = (x - samp_cdf_at) / 8;
                                   if (bad == UINT64_MAX && !entry_ok(k, true, p + q))
                                       bad = samp_words + k;
                                   q += 8;
                               }
                           }
                       });
        if (bad_padding)
            FBSDF_THROW fail("section SAMP", "padding after the marginals must be zero");
        if (bad != UINT64_MAX)
            FBSDF_THROW fail("section SAMP", "entry " + std::to_string(bad) +
                                                 " disagrees with the coefficients");
    }
    if (gsec.present) {
        StoredGridArrays ga;
        const bool take = use_grid && grid_problem.empty();
        if (take)
            ga.allocate(gh);  // sizes bounded by the section, inside the file
        stream_section(src, gsec, "GRID", name,
                       [&](const unsigned char *p, uint64_t len, uint64_t pos) {
                           if (take)
                               ga.take(p, len, pos);
                       });
        if (!grid_problem.empty())
            FBSDF_THROW fail("section GRID", grid_problem);
        if (take) {
            check_grid_arrays(gshape, ga, fail);
            TableState &s = mutable_table_state(t);
            s.grid_.adopt(gshape, t.nodes(), std::move(ga.marg), ga.bits, std::move(ga.cdf));
            s.grid_stored_ = true;
        }
    }
    return t;
}

}  // namespace detail
}  // namespace fbsdf
FBSDF_NO_CONTRACT_END
