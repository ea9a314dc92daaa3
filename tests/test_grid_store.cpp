// The GRID section of .fbsdf files (docs/format.md section 5.7): the table's
// default sampling grid written with the table and read back instead of
// built. The reference is always the grid a load builds for the same file:
// the file with the GRID tag renamed to an unknown one, which this reader
// (and one from before GRID) skips.

#include <catch2/catch.hpp>

#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include <fourierbsdf/fourierbsdf.hpp>

#include "support/grid_checks.hpp"
#include "support/temp_dir.hpp"
#include "support/test_tables.hpp"

namespace test_grid_store {

using namespace fbsdf_test;
using Bytes = std::vector<unsigned char>;

namespace {

uint32_t rd32(const Bytes &b, size_t at) {
    return uint32_t(b[at]) | uint32_t(b[at + 1]) << 8 | uint32_t(b[at + 2]) << 16 |
           uint32_t(b[at + 3]) << 24;
}
uint64_t rd64(const Bytes &b, size_t at) {
    return uint64_t(rd32(b, at)) | uint64_t(rd32(b, at + 4)) << 32;
}
void wr32(Bytes &b, size_t at, uint32_t v) {
    for (int k = 0; k < 4; ++k)
        b[at + size_t(k)] = uint8_t(v >> (8 * k));
}

// Directory entry (offset of the entry) of section `tag`, or 0.
size_t entry_of(const Bytes &b, const char *tag) {
    for (uint32_t k = 0; k < rd32(b, 52); ++k)
        if (std::memcmp(&b[64 + 24 * k], tag, 4) == 0)
            return 64 + 24 * size_t(k);
    return 0;
}

// Rewrites every section CRC and the header CRC to match the bytes.
void fix_crcs(Bytes &b) {
    const uint32_t count = rd32(b, 52);
    for (uint32_t k = 0; k < count; ++k) {
        const size_t e = 64 + 24 * size_t(k);
        wr32(b, e + 4, fbsdf::crc32(b.data() + rd64(b, e + 8), size_t(rd64(b, e + 16))));
    }
    uint32_t crc = fbsdf::crc32(b.data(), 56);
    crc = fbsdf::crc32(b.data() + 64, 24 * size_t(count), crc);
    wr32(b, 56, crc);
}

fbsdf::Table decode(const Bytes &b, const fbsdf::LoadOptions &o = fbsdf::LoadOptions()) {
    return fbsdf::decode_fbsdf(b.data(), b.size(), "mem", o);
}

// The file as a reader that skips GRID sees it (its tag made unknown).
Bytes without_grid_tag(Bytes b) {
    const size_t e = entry_of(b, "GRID");
    REQUIRE(e != 0);
    std::memcpy(&b[e], "XGRD", 4);
    fix_crcs(b);
    return b;
}

const fbsdf::detail::GridData &grid_of(const fbsdf::Table &t) {
    return fbsdf::detail::table_state(t).grid();
}

Bytes encode(const fbsdf::Table &t, fbsdf::Precision p, bool samp, bool grid) {
    fbsdf::FbsdfOptions o;
    o.precision = p;
    o.sampling_tables = samp;
    o.sampling_grid = grid;
    return fbsdf::encode_fbsdf(t, o);
}

}  // namespace

TEST_CASE("a stored grid reads back as the grid a load builds, bit for bit", "[format][grid]") {
    fbsdf::TableData with_meta = iso_reflection_table(3).data();
    with_meta.metadata = "{\"made_by\": \"test_grid_store\"}";  // as written: t's own grid
    struct Case {
        const char *name;
        fbsdf::Table t;
    };
    const Case cases[] = {
        {"isotropic RGB, JSON metadata", fbsdf::Table::from_data(with_meta)},
        {"isotropic, no metadata", iso_reflection_table(1).table()},
        {"anisotropic", aniso_reflection_table(1).table()},
        {"transmissive", transmissive_table(1).table()},
        {"ringing", ringing_table(false, true, 1).table()},
    };
    for (const Case &c : cases)
        for (fbsdf::Precision p : {fbsdf::Precision::f32, fbsdf::Precision::f16})
            for (bool samp : {false, true}) {
                INFO(c.name << ", " << fbsdf::precision_name(p) << (samp ? ", SAMP" : ""));
                const Bytes b = encode(c.t, p, samp, true), plain = encode(c.t, p, samp, false);
                // Minor 1 with GRID, the bytes of before without it.
                REQUIRE(rd32(b, 8) == (1u | 1u << 16));
                REQUIRE(rd32(plain, 8) == 1u);
                REQUIRE(entry_of(plain, "GRID") == 0);
                const fbsdf::Table stored = decode(b), built = decode(without_grid_tag(b));
                REQUIRE(stored.sampling_grid_stored());
                REQUIRE(!built.sampling_grid_stored());
                REQUIRE(built.has_sampling_grid());
                REQUIRE(same_grid(grid_of(stored), grid_of(built)));
                REQUIRE(same_grid(grid_of(stored), grid_of(decode(plain))));
                REQUIRE(stored.memory_bytes() == built.memory_bytes());
                CHECK(same_samples<float>(stored, built, 11, 200) > 100);
                CHECK(same_samples<double>(stored, built, 12, 200) > 100);
                if (p == fbsdf::Precision::f16) {
                    fbsdf::LoadOptions widen;
                    widen.keep_f16 = false;
                    const fbsdf::Table w = decode(b, widen);
                    REQUIRE(w.sampling_grid_stored());
                    REQUIRE(same_grid(grid_of(w), grid_of(built)));
                }
            }
    // From a file too (the reader's file source).
    const std::string path = case_temp_path("grid_store.fbsdf");
    fbsdf::FbsdfOptions o;
    o.sampling_grid = true;
    fbsdf::save_fbsdf(cases[2].t, path, o);
    const std::string plain_path = case_temp_path("grid_store_plain.fbsdf");
    fbsdf::save_fbsdf(cases[2].t, plain_path);
    const fbsdf::Table loaded = fbsdf::Table::load(path), built = fbsdf::Table::load(plain_path);
    REQUIRE(loaded.sampling_grid_stored());
    REQUIRE(same_grid(grid_of(loaded), grid_of(built)));
    CHECK(same_samples<float>(loaded, built, 13, 200) > 100);
}

TEST_CASE("a GRID of another build or of other sections is rebuilt, a corrupt one rejected",
          "[format][grid]") {
    fbsdf::TableData d = iso_reflection_table(1).data();
    d.metadata = "{\"made_by\": \"test_grid_store\"}";
    const fbsdf::Table t = fbsdf::Table::from_data(d);
    const Bytes good = encode(t, fbsdf::Precision::f32, false, true);
    const size_t e = entry_of(good, "GRID");
    const size_t g = size_t(rd64(good, e + 8));
    // A stale GRID loads as a file without one would.
    auto rebuilt = [&](const Bytes &b) {
        const fbsdf::Table x = decode(b);
        REQUIRE(!x.sampling_grid_stored());
        REQUIRE(same_grid(grid_of(x), grid_of(decode(without_grid_tag(b)))));
    };
    SECTION("another revision") {
        Bytes b = good;
        wr32(b, g, fbsdf::kGridRevision + 1);
        fix_crcs(b);
        rebuilt(b);
    }
    SECTION("other options") {
        Bytes b = good;
        wr32(b, g + 64, 32);  // min_phi_bins
        fix_crcs(b);
        rebuilt(b);
    }
    SECTION("metadata edited after the grid was stored") {
        Bytes b = good;
        const size_t m = size_t(rd64(b, entry_of(b, "META") + 8));
        REQUIRE(b[m + 3] == 'a');  // {"made_by" ...
        b[m + 3] = 'o';
        fix_crcs(b);
        rebuilt(b);
    }
    SECTION("a coefficient changed after the grid was stored") {
        Bytes b = good;
        const size_t c = size_t(rd64(b, entry_of(b, "COEF") + 8));
        b[c + 1] ^= 0x01;
        fix_crcs(b);
        rebuilt(b);
    }
    SECTION("LoadOptions::sampling_grid false skips it") {
        fbsdf::LoadOptions bare;
        bare.sampling_grid = false;
        const fbsdf::Table x = decode(good, bare);
        REQUIRE(!x.has_sampling_grid());
        REQUIRE(!x.sampling_grid_stored());
    }
    SECTION("a flipped byte fails its CRC-32") {
        Bytes b = good;
        b[g + rd64(good, e + 16) / 2] ^= 0x10;
        try {
            decode(b);
            FAIL("decoded a corrupt GRID");
        } catch (const fbsdf::Error &x) {
            CHECK(std::string(x.what()) ==
                  "mem: section GRID: CRC-32 does not match (section corrupt)");
        }
    }
}


}  // namespace test_grid_store
