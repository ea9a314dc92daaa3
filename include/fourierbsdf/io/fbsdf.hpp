#pragma once

// Reader and writer of the compact .fbsdf format; docs/format.md is the
// specification (section numbers below refer to it). In short: a 64-byte
// header, a directory of sections (tag, CRC-32, offset, size), and the
// sections NODE, ROWS, PAIR, COEF, optionally SAMP, and META, each starting
// at a multiple of 64 bytes so that a mapped file can be used in place.
// Coefficients are float32 or float16, per pair [channel][s + K][d] in the
// table convention of docs/api.md; empty pairs cost nothing beyond their
// row's range.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "../detail/io/bytes.hpp"
#include "../detail/io/crc32.hpp"
#include "../error.hpp"
#include "../detail/io/file_magic.hpp"
#include "../detail/math/half.hpp"
#include "../detail/io/json.hpp"
#include "../table.hpp"

#include "../detail/fp_contract.hpp"

FBSDF_NO_CONTRACT_BEGIN
namespace fbsdf {

enum class Precision { f32, f16 };

inline const char *precision_name(Precision p) { return p == Precision::f16 ? "f16" : "f32"; }

struct FbsdfOptions {
    Precision precision = Precision::f32;
    bool sampling_tables = false;  // also write the SAMP section (section 5.5)
};

// The fixed header (section 3), as read and checked by read_fbsdf_header.
struct FbsdfHeader {
    uint16_t version_major = 0, version_minor = 0;
    uint32_t flags = 0;
    uint32_t channels = 0, nodes = 0, max_order_s = 0, max_order_d = 0;
    uint64_t coefficients = 0;
    float eta = 1.0f, alpha[2] = {0.0f, 0.0f};
    uint32_t sections = 0;
    Precision precision() const { return (flags & 2u) ? Precision::f16 : Precision::f32; }
    bool anisotropic() const { return (flags & 1u) != 0; }
    bool has_sampling_tables() const { return (flags & 8u) != 0; }
};

namespace detail {

constexpr uint16_t kFbsdfMajor = 1, kFbsdfMinor = 0;
constexpr uint32_t kFlagAnisotropic = 1, kFlagF16 = 2, kFlagComplex = 4, kFlagSampling = 8;
constexpr uint32_t kFlagsKnown = 15;
constexpr uint64_t kFbsdfHeaderBytes = 64, kFbsdfEntryBytes = 24, kFbsdfAlign = 64;

constexpr uint32_t fourcc(const char *s) {
    return uint32_t(uint8_t(s[0])) | uint32_t(uint8_t(s[1])) << 8 | uint32_t(uint8_t(s[2])) << 16 |
           uint32_t(uint8_t(s[3])) << 24;
}
constexpr uint32_t kTagNode = fourcc("NODE"), kTagRows = fourcc("ROWS"),
                   kTagPair = fourcc("PAIR"), kTagCoef = fourcc("COEF"),
                   kTagSamp = fourcc("SAMP"), kTagMeta = fourcc("META");

inline std::string tag_name(uint32_t t) {
    std::string s;
    for (int k = 0; k < 4; ++k) {
        char c = char((t >> (8 * k)) & 0xff);
        s += (c >= 32 && c < 127) ? c : '?';
    }
    return s;
}

inline uint16_t get_u16(const unsigned char *p) { return uint16_t(p[0] | (p[1] << 8)); }
inline uint32_t get_u32(const unsigned char *p) {
    return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24;
}
inline uint64_t get_u64(const unsigned char *p) {
    return uint64_t(get_u32(p)) | uint64_t(get_u32(p + 4)) << 32;
}
inline float get_f32(const unsigned char *p) {
    uint32_t v = get_u32(p);
    float f;
    std::memcpy(&f, &v, 4);
    return f;
}

// Row ranges of non-empty pairs (section 5.2): row i holds entries for
// columns begin[i] <= o < end[i].
struct RowRanges {
    std::vector<uint32_t> first;
    std::vector<uint16_t> begin, end;
    uint64_t entries = 0;
};

inline RowRanges row_ranges(const Table &t) {
    const int n = t.node_count();
    RowRanges r;
    r.first.resize(size_t(n));
    r.begin.resize(size_t(n));
    r.end.resize(size_t(n));
    for (int i = 0; i < n; ++i) {
        int b = n, e = 0;
        for (int o = 0; o < n; ++o)
            if (t.pair(i, o).md) {
                b = std::min(b, o);
                e = o + 1;
            }
        if (e == 0)
            b = 0;
        r.first[size_t(i)] = uint32_t(r.entries);
        r.begin[size_t(i)] = uint16_t(b);
        r.end[size_t(i)] = uint16_t(e);
        r.entries += uint64_t(e - b);
    }
    return r;
}

inline uint64_t align_up(uint64_t x) { return (x + kFbsdfAlign - 1) / kFbsdfAlign * kFbsdfAlign; }

// Metadata as stored: the table's text when it is a JSON object, otherwise
// wrapped as {"source_metadata": "..."} (invalid UTF-8 bytes become '?').
inline std::string metadata_json(const std::string &text) {
    size_t at = 0;
    if (json::valid_utf8(text, at) && json::valid_object(text, at))
        return text;
    if (text.empty())
        return "{}";
    std::string clean = text;
    size_t bad = 0;
    while (!json::valid_utf8(clean, bad))
        clean[bad] = '?';
    return "{\"source_metadata\": " + json::quote(clean) + "}";
}

inline uint64_t coefficient_count(const Table &t) {
    uint64_t total = 0;
    for (int i = 0; i < t.node_count(); ++i)
        for (int o = 0; o < t.node_count(); ++o) {
            const auto &p = t.pair(i, o);
            total += uint64_t(t.channels()) * p.ms * p.md;
        }
    return total;
}

}  // namespace detail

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
        uint64_t words = n * n * uint64_t(t.marginal_orders());
        size = detail::align_up(size + (4 * words + 7) / 8 * 8 + 8 * words);
    }
    return size + detail::metadata_json(t.metadata()).size();
}

// Bytes of the SCATFUN file that save_scatfun writes for `t` (version 1 for
// isotropic tables, 2 otherwise; DESIGN.md section 5).
inline uint64_t scatfun_bytes(const Table &t) {
    const uint64_t n = uint64_t(t.node_count());
    const bool v2 = t.anisotropic();
    const uint64_t cdf = v2 ? n * n * uint64_t(t.max_order_s() + 1) : n * n;
    return 64 + 4 * n + 4 * cdf + 4 * n * n * (v2 ? 3 : 2) + 4 * detail::coefficient_count(t) +
           t.metadata().size();
}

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
        const int nm = t.marginal_orders();
        auto stored = [f16](float v) { return f16 ? half_to_float(float_to_half(v)) : v; };
        for (int i = 0; i < n; ++i)
            for (int o = 0; o < n; ++o)
                for (int j = 0; j < nm; ++j)
                    sw.f32(stored(t.marginal(i, o)[j]));
        while (sw.bytes.size() % 8)
            sw.u8(0);
        std::vector<double> cdf(size_t(n) * size_t(n) * size_t(nm)),
            values(static_cast<size_t>(n)), cum(static_cast<size_t>(n));
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < nm; ++j) {
                for (int o = 0; o < n; ++o)
                    values[size_t(o)] = double(stored(t.marginal(i, o)[j]));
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
    sec.push_back({kTagMeta, {}});
    const std::string meta = metadata_json(t.metadata());
    sec.back().w.raw(meta.data(), meta.size());

    uint32_t flags = (t.anisotropic() ? kFlagAnisotropic : 0) | (f16 ? kFlagF16 : 0) |
                     (opt.sampling_tables ? kFlagSampling : 0);
    ByteWriter out;
    out.raw(kFbsdfMagic, 8);
    out.u16(kFbsdfMajor);
    out.u16(kFbsdfMinor);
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

namespace detail {

// Random access to the bytes of an .fbsdf file, held in memory or read from
// disk on demand: the reader takes one section at a time (section 6), so a
// file is never held whole while it is decoded. Callers check the bounds.
class MemoryBytes {
public:
    MemoryBytes(const unsigned char *data, uint64_t size) : data_(data), size_(size) {}
    uint64_t size() const noexcept { return size_; }
    void read(uint64_t at, void *dst, uint64_t bytes, const std::string &) const {
        if (bytes > 0)
            std::memcpy(dst, data_ + at, size_t(bytes));
    }
    void release() noexcept {}

private:
    const unsigned char *data_;
    uint64_t size_;
};

class FileBytes {
public:
    explicit FileBytes(const std::string &path) : in_(path) {}
    uint64_t size() const noexcept { return in_.size(); }
    void read(uint64_t at, void *dst, uint64_t bytes, const std::string &field) {
        in_.seek(at, field);
        in_.read_bytes(dst, bytes, field);
    }
    // No more reads: the stream and its buffer go (issue 6, load peak).
    void release() { in_.close(); }

private:
    FileReader in_;
};

// Large sections (COEF as f16, SAMP, unknown tags) are read in pieces of
// this many bytes (a multiple of 8: no f16, f32 or f64 value straddles two).
// Small next to a table: a piece of 256 KiB was the largest transient of a
// 90 kB file's load (issue 6).
constexpr uint64_t kFbsdfChunk = uint64_t(1) << 14;

// The reader's limit on the per-pair arrays (section 6): loading holds an
// 8-byte entry for every one of the n^2 pairs, and the table the sampling
// tables (section 5.5) of every slot, even where the sparse file stores
// nothing; the bound is the dense one of before the slots, 12 (maxK + 2)
// bytes a pair.
constexpr uint64_t kGridBytesPerFileByte = 32, kGridBytesFloor = uint64_t(16) << 20;

inline uint64_t grid_bytes(uint64_t nodes, uint64_t max_k) {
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
    Span node, rows, pair, coef, samp, meta;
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
    const uint64_t grid = grid_bytes(n, h.max_order_s);
    if (grid > kGridBytesFloor &&
        (grid - kGridBytesFloor + kGridBytesPerFileByte - 1) / kGridBytesPerFileByte > size)
        FBSDF_THROW fail("nodes", std::to_string(n) + " nodes and max K " +
                                      std::to_string(h.max_order_s) + " need " +
                                      std::to_string(grid) +
                                      " bytes of per-pair tables for a file of " +
                                      std::to_string(size) +
                                      " bytes; this reader accepts at most " +
                                      std::to_string(kGridBytesPerFileByte) +
                                      " x the file size + " +
                                      std::to_string(kGridBytesFloor >> 20) + " MiB");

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

    if (!samp.present)
        src.release();  // (SAMP is read after the table is built)
    Table t = Table::from_data(std::move(d), name);
    if (samp.present) {
        // Section 5.5: the reader rebuilds the sampling tables and checks that
        // the stored ones agree (relative 1e-5), so a stale SAMP is caught.
        const uint64_t nm = uint64_t(t.marginal_orders());
        uint64_t bad = UINT64_MAX;
        bool bad_padding = false;
        auto entry_ok = [&](uint64_t k, bool is_cdf, const unsigned char *p) {
            const uint64_t pair_index = k / nm, j = k % nm;
            const int i = int(pair_index / n), o = int(pair_index % n);
            if (!is_cdf) {
                const double m = double(get_f32(p)), m0 = double(t.marginal(i, o)[j]);
                return std::abs(m - m0) <= 1e-5 * (std::abs(m0) + 1e-30);
            }
            const uint64_t bits = get_u64(p);
            double c;
            std::memcpy(&c, &bits, 8);
            // (The table keeps its CDF as float: relative to the entry too.)
            const double c0 = double(t.cdf(i, o)[j]);
            const double scale = double(std::abs(t.cdf(i, int(n) - 1)[0])) + std::abs(c0) + 1e-30;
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
    return t;
}

}  // namespace detail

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
