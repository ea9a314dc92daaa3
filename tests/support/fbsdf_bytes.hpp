#pragma once

// Byte-level access to .fbsdf files for the format tests (docs/format.md
// sections 3, 4): little-endian fields, the directory, and rewriting the
// checksums after an edit (as a hostile writer would) so that the edit
// reaches the check it targets instead of a CRC.

#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <vector>

#include <fourierbsdf/detail/io/crc32.hpp>

namespace fbsdf_test {

using Bytes = std::vector<unsigned char>;

inline uint32_t rd32(const Bytes &b, size_t at) {
    return uint32_t(b[at]) | uint32_t(b[at + 1]) << 8 | uint32_t(b[at + 2]) << 16 |
           uint32_t(b[at + 3]) << 24;
}
inline uint64_t rd64(const Bytes &b, size_t at) {
    return uint64_t(rd32(b, at)) | uint64_t(rd32(b, at + 4)) << 32;
}
inline void wr16(Bytes &b, size_t at, uint16_t v) {
    b[at] = uint8_t(v);
    b[at + 1] = uint8_t(v >> 8);
}
inline void wr32(Bytes &b, size_t at, uint32_t v) {
    for (int k = 0; k < 4; ++k)
        b[at + k] = uint8_t(v >> (8 * k));
}
inline void wr64(Bytes &b, size_t at, uint64_t v) {
    wr32(b, at, uint32_t(v));
    wr32(b, at + 4, uint32_t(v >> 32));
}
inline void wrf(Bytes &b, size_t at, float f) {
    uint32_t v;
    std::memcpy(&v, &f, 4);
    wr32(b, at, v);
}

struct Entry {
    size_t at;  // byte position of the directory entry
    uint32_t tag;
    uint64_t offset, size;
};

// The directory entries that lie inside `b`.
inline std::vector<Entry> directory(const Bytes &b) {
    std::vector<Entry> d;
    const uint32_t n = rd32(b, 52);
    for (uint32_t k = 0; k < n && 64 + 24 * size_t(k + 1) <= b.size(); ++k) {
        const size_t at = 64 + 24 * size_t(k);
        d.push_back({at, rd32(b, at), rd64(b, at + 8), rd64(b, at + 16)});
    }
    return d;
}

inline Entry section(const Bytes &b, const char *tag) {
    for (const Entry &e : directory(b))
        if (std::memcmp(&b[e.at], tag, 4) == 0)
            return e;
    FAIL("no section " << tag);
    return {};
}

// Recomputes every section CRC and the header CRC.
inline void refresh(Bytes &b) {
    for (const Entry &e : directory(b))
        if (e.offset <= b.size() && e.size <= b.size() - e.offset)
            wr32(b, e.at + 4, fbsdf::crc32(&b[e.offset], size_t(e.size)));
    const uint32_t n = rd32(b, 52);
    const size_t dir_end = std::min<size_t>(b.size(), 64 + 24 * size_t(n));
    uint32_t crc = fbsdf::crc32(b.data(), 56);
    crc = fbsdf::crc32(b.data() + 64, dir_end - 64, crc);
    wr32(b, 56, crc);
}

}  // namespace fbsdf_test
