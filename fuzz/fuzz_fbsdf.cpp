// libFuzzer target: the .fbsdf reader (decode_fbsdf), then queries on
// whatever loads. Mutations almost always break a CRC-32, which would stop
// every input at the checksum; so the target first rewrites the header and
// section checksums to match the mutated bytes (as a hostile writer would),
// letting the fuzzer reach the checks behind them. The checksum checks
// themselves are covered by tests/test_hostile_files.cpp.

#include "fuzz_common.hpp"

#include <vector>

namespace {

uint64_t get_u64(const unsigned char *p) {
    uint64_t v = 0;
    for (int k = 0; k < 8; ++k)
        v |= uint64_t(p[k]) << (8 * k);
    return v;
}
void put_u32(unsigned char *p, uint32_t v) {
    for (int k = 0; k < 4; ++k)
        p[k] = uint8_t(v >> (8 * k));
}

void fix_checksums(std::vector<unsigned char> &b) {
    if (b.size() < 64)
        return;
    const uint32_t sections = uint32_t(b[52]) | uint32_t(b[53]) << 8 | uint32_t(b[54]) << 16 |
                              uint32_t(b[55]) << 24;
    const uint64_t dir_end = 64 + uint64_t(sections) * 24;
    if (sections > 64 || dir_end > b.size())
        return;
    for (uint32_t k = 0; k < sections; ++k) {
        unsigned char *e = b.data() + 64 + 24 * k;
        const uint64_t off = get_u64(e + 8), len = get_u64(e + 16);
        if (off <= b.size() && len <= b.size() - off)
            put_u32(e + 4, fbsdf::crc32(b.data() + off, size_t(len)));
    }
    uint32_t crc = fbsdf::crc32(b.data(), 56);
    crc = fbsdf::crc32(b.data() + 64, size_t(dir_end - 64), crc);
    put_u32(b.data() + 56, crc);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    std::vector<unsigned char> bytes(data, data + size);
    fix_checksums(bytes);
    try {
        const fbsdf::Table table = fbsdf::decode_fbsdf(bytes.data(), bytes.size(), "<fuzz>");
        fbsdf_fuzz::exercise<float>(table, data, size);
        fbsdf_fuzz::exercise<double>(table, data, size);
    } catch (const fbsdf::Error &e) {
        if (std::strncmp(e.what(), "<fuzz>: ", 8) != 0)
            fbsdf_fuzz::fail("error message without the file name", 0.0);
    }
    return 0;
}
