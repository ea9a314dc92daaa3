#pragma once

// CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320, initial value and
// final xor 0xFFFFFFFF: the checksum of zlib, PNG and gzip), the per-section
// checksum of .fbsdf files.

#include <array>
#include <cstddef>
#include <cstdint>

namespace fbsdf {

inline const std::array<uint32_t, 256> &crc32_table() {
    static const std::array<uint32_t, 256> table = [] {
        std::array<uint32_t, 256> t{};
        for (uint32_t n = 0; n < 256; ++n) {
            uint32_t c = n;
            for (int k = 0; k < 8; ++k)
                c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
            t[n] = c;
        }
        return t;
    }();
    return table;
}

// Continues a running CRC: crc32(b, crc32(a)) == crc32(a + b).
inline uint32_t crc32(const void *data, size_t bytes, uint32_t crc = 0) {
    const auto &t = crc32_table();
    const unsigned char *p = static_cast<const unsigned char *>(data);
    uint32_t c = crc ^ 0xFFFFFFFFu;
    for (size_t k = 0; k < bytes; ++k)
        c = t[(c ^ p[k]) & 0xFFu] ^ (c >> 8);
    return c ^ 0xFFFFFFFFu;
}

}  // namespace fbsdf
