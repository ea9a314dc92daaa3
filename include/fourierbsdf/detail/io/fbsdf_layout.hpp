#pragma once

// The layout of an .fbsdf file (docs/format.md, whose section numbers these
// comments cite): version and flags, the 64-byte header (section 3), the
// directory's entries (section 4), the section tags, the row ranges of
// non-empty pairs (section 5.2) and the metadata text (section 5.6).

#include <cstdint>
#include <string>

#include "../../table.hpp"
#include "json.hpp"

namespace fbsdf {

enum class Precision { f32, f16 };

inline const char *precision_name(Precision p) { return p == Precision::f16 ? "f16" : "f32"; }

struct FbsdfOptions {
    Precision precision = Precision::f32;
    bool sampling_tables = false;  // also write the SAMP section (section 5.5)
    // Also write the GRID section (section 5.7): the table's default sampling
    // grid, which Table::load then reads instead of building it.
    bool sampling_grid = false;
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

// Minor 1 adds the GRID section; a file without one is written as 1.0.
constexpr uint16_t kFbsdfMajor = 1, kFbsdfMinor = 0, kFbsdfMinorGrid = 1;
constexpr uint32_t kFlagAnisotropic = 1, kFlagF16 = 2, kFlagComplex = 4, kFlagSampling = 8;
constexpr uint32_t kFlagsKnown = 15;
constexpr uint64_t kFbsdfHeaderBytes = 64, kFbsdfEntryBytes = 24, kFbsdfAlign = 64;

constexpr uint32_t fourcc(const char *s) {
    return uint32_t(uint8_t(s[0])) | uint32_t(uint8_t(s[1])) << 8 | uint32_t(uint8_t(s[2])) << 16 |
           uint32_t(uint8_t(s[3])) << 24;
}
constexpr uint32_t kTagNode = fourcc("NODE"), kTagRows = fourcc("ROWS"),
                   kTagPair = fourcc("PAIR"), kTagCoef = fourcc("COEF"),
                   kTagSamp = fourcc("SAMP"), kTagMeta = fourcc("META"),
                   kTagGrid = fourcc("GRID");

inline std::string tag_name(uint32_t t) {
    std::string s;
    for (int k = 0; k < 4; ++k) {
        char c = char((t >> (8 * k)) & 0xff);
        s += (c >= 32 && c < 127) ? c : '?';
    }
    return s;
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
}  // namespace fbsdf
