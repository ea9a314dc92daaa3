// The .fbsdf reader (docs/format.md sections 5.5 and 6): write / read round
// trips for every precision x sampling-table combination, the SAMP section of
// f16 files, the reserved header word, the dense grid limit that keeps a
// hostile header from asking for gigabytes, and the section-by-section reader
// (checksums before contents, unknown sections, the header read alone).

#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include <fourierbsdf/bsdf.hpp>
#include <fourierbsdf/io/fbsdf.hpp>

#include "support/fbsdf_bytes.hpp"
#include "support/temp_dir.hpp"

namespace test_format_reader {

namespace {

using namespace fbsdf_test;

// In the running test case's own folder (support/temp_dir.hpp): ctest runs
// test cases in parallel, and two of them writing one file (reader_broken.fbsdf
// is written by several) read each other's bytes (or an empty file).
std::string out_path(const std::string &name) { return case_temp_path(name); }

void write_file(const std::string &path, const Bytes &b) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char *>(b.data()), std::streamsize(b.size()));
    REQUIRE(out.good());
}

void app32(Bytes &b, uint32_t v) {
    b.resize(b.size() + 4);
    wr32(b, b.size() - 4, v);
}
void appf(Bytes &b, float f) {
    uint32_t v;
    std::memcpy(&v, &f, 4);
    app32(b, v);
}
uint32_t bits(float f) {
    uint32_t v;
    std::memcpy(&v, &f, 4);
    return v;
}

fbsdf::Table decode(const Bytes &b) { return fbsdf::decode_fbsdf(b.data(), b.size(), "mem"); }

// The error of decoding `b` in memory and from a file; both must be
// fbsdf::Error, name their source and contain `message`.
void require_rejected(const Bytes &b, const std::string &message) {
    try {
        decode(b);
        FAIL("decoded without an error; expected: " << message);
    } catch (const fbsdf::Error &e) {
        const std::string m = e.what();
        INFO(m);
        REQUIRE(m.rfind("mem: ", 0) == 0);
        REQUIRE(m.find(message) != std::string::npos);
    }
    const std::string path = out_path("reader_broken.fbsdf");
    write_file(path, b);
    try {
        fbsdf::Table::load(path);
        FAIL("loaded without an error; expected: " << message);
    } catch (const fbsdf::Error &e) {
        const std::string m = e.what();
        INFO(m);
        REQUIRE(m.rfind(path + ": ", 0) == 0);
        REQUIRE(m.find(message) != std::string::npos);
    }
}

// A table with random coefficients of every magnitude float16 holds (normal
// and subnormal halves, and values between them), empty rows, empty pairs
// inside a row's range, and per-pair orders; `odd_nodes` gives n = 7 (the
// SAMP marginals then need padding: 4 n^2 (K + 1) is not a multiple of 8
// when K is even).
fbsdf::TableData random_table(int channels, bool aniso, bool odd_nodes, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    fbsdf::TableData d;
    d.nodes = odd_nodes ? std::vector<float>{-1.0f, -0.45f, 0.0f, 0.0f, 0.35f, 0.8f, 1.0f}
                        : std::vector<float>{-1.0f, -0.7f, -0.3f, 0.0f, 0.0f, 0.25f, 0.6f, 1.0f};
    d.channels = channels;
    d.eta = 1.33f;
    d.alpha[0] = 0.2f;
    d.alpha[1] = aniso ? 0.4f : 0.2f;
    const int n = int(d.nodes.size());
    d.pairs.resize(size_t(n) * n);
    for (int i = 0; i < n; ++i)
        for (int o = 0; o < n; ++o) {
            if (i == 1 || (i + 2 * o) % 7 == 3)
                continue;  // row 1 empty; scattered empty pairs
            const int K = aniso ? (i + o) % 3 : 0;
            const int md = 1 + (3 * i + o) % 6;
            auto &p = d.pairs[size_t(i) * n + o];
            p.offset = uint32_t(d.coeffs.size());
            p.ms = uint32_t(2 * K + 1);
            p.md = uint32_t(md);
            for (int k = 0; k < channels * (2 * K + 1) * md; ++k) {
                // |v| from 1e-9 (f16 zero) through subnormals to 2e3.
                const double mag = std::pow(10.0, -9.0 + 12.3 * u(rng));
                d.coeffs.push_back(float(u(rng) < 0.3 ? -mag : mag));
            }
        }
    d.metadata = "{\"made_by\": \"test_format_reader\"}";
    return d;
}

// What COEF holds for table `t` at `precision`: the coefficients, or their
// float16 roundings.
std::vector<float> as_stored(const fbsdf::Table &t, fbsdf::Precision precision) {
    std::vector<float> c = t.data().coeffs;
    if (precision == fbsdf::Precision::f16)
        for (float &v : c)
            v = fbsdf::half_to_float(fbsdf::float_to_half(v));
    return c;
}

}  // namespace

TEST_CASE("fbsdf round trips for every precision x sampling tables x shape", "[format][reader]") {
    int combos = 0;
    for (int channels : {1, 3})
        for (bool aniso : {false, true})
            for (bool odd : {false, true}) {
                const unsigned seed = unsigned(7 + channels + 2 * aniso + 4 * odd);
                const fbsdf::Table t =
                    fbsdf::Table::from_data(random_table(channels, aniso, odd, seed), "random");
                REQUIRE(t.anisotropic() == aniso);
                for (fbsdf::Precision prec : {fbsdf::Precision::f32, fbsdf::Precision::f16})
                    for (bool samp : {false, true}) {
                        INFO("channels " << channels << ", aniso " << aniso << ", n "
                                         << t.node_count() << ", " << fbsdf::precision_name(prec)
                                         << ", SAMP " << samp);
                        fbsdf::FbsdfOptions o;
                        o.precision = prec;
                        o.sampling_tables = samp;
                        const Bytes bytes = fbsdf::encode_fbsdf(t, o);
                        REQUIRE(bytes.size() == fbsdf::fbsdf_bytes(t, prec, samp));
                        const std::string path = out_path("reader_rt.fbsdf");
                        fbsdf::save_fbsdf(t, path, o);
                        fbsdf::LoadOptions widen;
                        widen.keep_f16 = false;
                        for (const fbsdf::Table &r :
                             {decode(bytes), fbsdf::Table::load(path),
                              fbsdf::decode_fbsdf(bytes.data(), bytes.size(), "mem", widen)}) {
                            // Coefficients bit-exact: those of the table, or their f16
                            // roundings (held as binary16 unless widened).
                            const std::vector<float> want = as_stored(t, prec);
                            REQUIRE(r.coeff_count() == want.size());
                            const std::vector<float> rc = r.float_data().coeffs;
                            size_t differ = 0;
                            for (size_t k = 0; k < want.size(); ++k)
                                differ += bits(rc[k]) != bits(want[k]);
                            REQUIRE(differ == 0);
                            if (prec == fbsdf::Precision::f32)
                                REQUIRE(r.data().coeffs == t.data().coeffs);
                            REQUIRE(r.data().nodes == t.data().nodes);
                            REQUIRE(r.node_count() == t.node_count());
                            size_t pairs_differ = 0;
                            for (int i = 0; i < t.node_count(); ++i)
                                for (int o = 0; o < t.node_count(); ++o) {
                                    const auto &a = r.pair(i, o), &b = t.pair(i, o);
                                    pairs_differ += a.ms != b.ms || a.md != b.md ||
                                                    a.offset != b.offset;
                                }
                            REQUIRE(pairs_differ == 0);
                            REQUIRE(r.channels() == channels);
                            REQUIRE(r.eta() == t.eta());
                            REQUIRE(r.data().alpha[1] == t.data().alpha[1]);
                            REQUIRE(r.metadata() == t.metadata());
                            // Written again at the same settings: the same bytes.
                            REQUIRE(fbsdf::encode_fbsdf(r, o) == bytes);
                        }
                        ++combos;
                    }
            }
    REQUIRE(combos == 32);
}

TEST_CASE("SAMP of an f16 file holds the tables of the stored coefficients", "[format][reader]") {
    for (bool aniso : {false, true}) {
        INFO("aniso " << aniso);
        const fbsdf::Table t = fbsdf::Table::from_data(random_table(3, aniso, true, 31), "t");
        fbsdf::FbsdfOptions o;
        o.precision = fbsdf::Precision::f16;
        o.sampling_tables = true;
        const Bytes b = fbsdf::encode_fbsdf(t, o);
        const fbsdf::Table r = decode(b);  // its tables are rebuilt from the f16 COEF
        const Entry samp = section(b, "SAMP");
        const int n = t.node_count(), nm = fbsdf::detail::table_state(t).marginal_orders();
        const size_t words = size_t(n) * n * nm, cdf_at = (4 * words + 7) / 8 * 8;
        REQUIRE(samp.size == cdf_at + 8 * words);
        size_t k = 0, differ = 0, rounded = 0;
        for (int i = 0; i < n; ++i)
            for (int oo = 0; oo < n; ++oo)
                for (int j = 0; j < nm; ++j, ++k) {
                    const uint32_t m = rd32(b, size_t(samp.offset + 4 * k));
                    const uint64_t c = rd64(b, size_t(samp.offset + cdf_at + 8 * k));
                    double cs;
                    std::memcpy(&cs, &c, 8);
                    // Exactly what the reader of COEF computes (same spline,
                    // same order; the table keeps the CDF rounded to float).
                    differ += m != bits(fbsdf::detail::table_state(r).marginal(i, oo)[j]) ||
                              bits(float(cs)) != bits(fbsdf::detail::table_state(r).cdf(i, oo)[j]);
                    rounded += fbsdf::detail::table_state(r).marginal(i, oo)[j] != fbsdf::detail::table_state(t).marginal(i, oo)[j];
                }
        REQUIRE(differ == 0);
        REQUIRE(rounded > 10);  // the f32 table's marginals are not what is stored
        // Padding between marginals and CDF (n = 7: 4 * 49 (K + 1) bytes).
        for (size_t p = 4 * words; p < cdf_at; ++p)
            REQUIRE(b[size_t(samp.offset + p)] == 0);
        if (!aniso)
            REQUIRE(cdf_at > 4 * words);
    }
}

TEST_CASE("an f16 file with the f32 table's SAMP is rejected", "[format][reader][broken]") {
    // What the writer produced before SAMP was defined for f16 files: the
    // tables of the unrounded coefficients, off by up to 2^-11 relative.
    const fbsdf::Table t = fbsdf::Table::from_data(random_table(1, true, false, 5), "t");
    fbsdf::FbsdfOptions o16, o32;
    o16.precision = fbsdf::Precision::f16;
    o16.sampling_tables = o32.sampling_tables = true;
    Bytes b = fbsdf::encode_fbsdf(t, o16);
    const Bytes b32 = fbsdf::encode_fbsdf(t, o32);
    const Entry s16 = section(b, "SAMP"), s32 = section(b32, "SAMP");
    REQUIRE(s16.size == s32.size);
    std::memcpy(&b[size_t(s16.offset)], &b32[size_t(s32.offset)], size_t(s32.size));
    REQUIRE_NOTHROW(decode(fbsdf::encode_fbsdf(t, o16)));
    refresh(b);
    require_rejected(b, "section SAMP: entry");
}

TEST_CASE("new checks of the .fbsdf reader each have a broken file", "[format][reader][broken]") {
    const fbsdf::Table t = fbsdf::Table::from_data(random_table(1, false, true, 9), "t");
    fbsdf::FbsdfOptions o;
    o.sampling_tables = true;
    const Bytes good = fbsdf::encode_fbsdf(t, o);
    REQUIRE_NOTHROW(decode(good));
    const Entry samp = section(good, "SAMP"), coef = section(good, "COEF");
    const size_t words = size_t(t.node_count()) * t.node_count() * fbsdf::detail::table_state(t).marginal_orders();
    REQUIRE((4 * words) % 8 == 4);  // the marginals are followed by 4 bytes of padding

    SECTION("reserved header word") {
        for (uint32_t v : {1u, 0x80000000u, 0xFFFFFFFFu}) {
            Bytes b = good;
            wr32(b, 60, v);
            require_rejected(b, "reserved: header bytes 60 .. 63 must be zero");
            refresh(b);  // the header CRC does not cover it: same error
            require_rejected(b, "reserved");
        }
    }
    SECTION("non-zero SAMP padding") {
        Bytes b = good;
        b[size_t(samp.offset + 4 * words + 2)] = 1;
        refresh(b);
        require_rejected(b, "section SAMP: padding after the marginals must be zero");
    }
    SECTION("a corrupt section reads as corrupt before its content is judged") {
        // A NaN coefficient with a stale checksum: the CRC speaks first.
        Bytes b = good;
        const float nan = std::nanf("");
        std::memcpy(&b[size_t(coef.offset + 4)], &nan, 4);
        require_rejected(b, "section COEF: CRC-32 does not match");
        refresh(b);
        require_rejected(b, "COEF[1]: not a finite number");
    }
    SECTION("a corrupt f16 COEF and a corrupt SAMP of an f16 file") {
        fbsdf::FbsdfOptions h = o;
        h.precision = fbsdf::Precision::f16;
        const Bytes g16 = fbsdf::encode_fbsdf(t, h);
        const Entry c16 = section(g16, "COEF"), s16 = section(g16, "SAMP");
        Bytes b = g16;
        wr16(b, size_t(c16.offset + 2 * (c16.size / 4)), 0x7C00);  // +Inf
        require_rejected(b, "section COEF: CRC-32 does not match");
        refresh(b);
        require_rejected(b, "not a finite number");
        b = g16;
        b[size_t(s16.offset + s16.size - 1)] ^= 0x10;
        require_rejected(b, "section SAMP: CRC-32 does not match");
    }
}

namespace {

// An .fbsdf file assembled section by section (for headers the writer
// refuses to produce): `sections` as (tag, bytes), CRCs filled in.
Bytes assemble(uint32_t flags, uint32_t nodes, uint32_t max_k, uint32_t max_md, uint64_t ncoef,
               const std::vector<std::pair<std::string, Bytes>> &sections) {
    Bytes b(64, 0);
    std::memcpy(b.data(), fbsdf::detail::kFbsdfMagic, 8);
    wr16(b, 8, 1);
    wr32(b, 12, flags);
    wr32(b, 16, 1);  // channels
    wr32(b, 20, nodes);
    wr32(b, 24, max_k);
    wr32(b, 28, max_md);
    wr64(b, 32, ncoef);
    float eta = 1.5f;
    std::memcpy(&b[40], &eta, 4);
    wr32(b, 52, uint32_t(sections.size()));
    b.resize(64 + 24 * sections.size(), 0);
    for (size_t k = 0; k < sections.size(); ++k) {
        b.resize((b.size() + 63) / 64 * 64, 0);
        const size_t at = 64 + 24 * k;
        std::memcpy(&b[at], sections[k].first.data(), 4);
        wr64(b, at + 8, b.size());
        wr64(b, at + 16, sections[k].second.size());
        b.insert(b.end(), sections[k].second.begin(), sections[k].second.end());
    }
    refresh(b);
    return b;
}

// A table of n nodes whose rows are all empty except, if `k_one` >= 0, row 0
// holding one pair of 2 k_one + 1 x 1 coefficients: a few bytes per node in
// the file, n^2 pairs in memory.
Bytes sparse_file(uint32_t n, int k_one) {
    Bytes node, rows, pair, coef;
    for (uint32_t k = 0; k < n; ++k)
        appf(node, -1.0f + 2.0f * float(k) / float(n - 1));
    for (uint32_t i = 0; i < n; ++i) {
        const bool one = k_one >= 0;
        app32(rows, one && i > 0 ? 1u : 0u);       // first: entries of the rows before
        app32(rows, one && i == 0 ? 1u << 16 : 0);  // begin 0, end 1 (or an empty row)
    }
    uint32_t ncoef = 0;
    if (k_one >= 0) {
        ncoef = uint32_t(2 * k_one + 1);
        app32(pair, 0);
        app32(pair, ncoef | 1u << 16);  // ms, md = 1
        for (uint32_t k = 0; k < ncoef; ++k)
            appf(coef, k == uint32_t(k_one) ? 0.25f : 0.0f);
    }
    const std::string meta = "{}";
    return assemble(k_one > 0 ? 1u : 0u, n, uint32_t(std::max(k_one, 0)), k_one >= 0 ? 1u : 0u,
                    ncoef,
                    {{"NODE", node},
                     {"ROWS", rows},
                     {"PAIR", pair},
                     {"COEF", coef},
                     {"META", Bytes(meta.begin(), meta.end())}});
}

}  // namespace

TEST_CASE("a small file cannot make the reader allocate a huge grid", "[format][reader][broken]") {
    // 65535 nodes, all rows empty: 786 kB of file for 4.3e9 pairs (> 100 GB of
    // pair entries and sampling tables). Must be an fbsdf::Error, not
    // std::bad_alloc or an attempt at the allocation.
    const Bytes huge = sparse_file(65535, -1);
    REQUIRE(huge.size() < 800000);
    require_rejected(huge, "nodes: 65535 nodes and max K 0 need");
    // 1000 nodes and one pair with K = 255: 16 kB of file, 3 GB of sampling tables.
    const Bytes deep = sparse_file(1000, 255);
    REQUIRE(deep.size() < 20000);
    require_rejected(deep, "nodes: 1000 nodes and max K 255 need");
    require_rejected(deep, "at most 32 x the file size + 16 MiB");
    // Below the limit the same kind of file loads: 300 nodes (2 MB of grid,
    // under the 16 MiB floor) and 120 nodes with K = 20.
    const fbsdf::Table small = decode(sparse_file(300, -1));
    REQUIRE(small.node_count() == 300);
    REQUIRE(small.coeff_count() == 0);
    const fbsdf::Table one = decode(sparse_file(120, 20));
    REQUIRE(one.max_order_s() == 20);
    REQUIRE(one.coeff_count() == 41);
    // The limit in terms of the header: G = 12 n^2 (K + 2) <= 32 x file + 16 MiB.
    const uint64_t g = fbsdf::detail::pair_array_bytes(836, 0), g2 = fbsdf::detail::pair_array_bytes(837, 0);
    REQUIRE(g <= fbsdf::detail::kPairArrayBytesFloor);
    REQUIRE(g2 > fbsdf::detail::kPairArrayBytesFloor);
}

TEST_CASE("the .fbsdf reader skips checked unknown sections and reads headers alone",
          "[format][reader]") {
    const fbsdf::Table t = fbsdf::Table::from_data(random_table(3, true, false, 3), "t");
    const Bytes good = fbsdf::encode_fbsdf(t);
    // An extra section with an unknown tag, appended (minor versions add tags).
    Bytes b = good;
    const uint32_t count = rd32(b, 52);
    REQUIRE(count == 5);
    // Move the sections down by 64 bytes to make room for one more entry.
    Bytes moved(b.begin(), b.begin() + 64 + 24 * count);
    wr32(moved, 52, count + 1);
    moved.resize(64 + 24 * (count + 1), 0);
    moved.resize(256, 0);  // 64 + 6 * 24 = 208 -> sections from 256
    const uint64_t first = rd64(b, 64 + 8);
    REQUIRE(first == 192);
    moved.insert(moved.end(), b.begin() + 192, b.end());
    for (uint32_t k = 0; k < count; ++k)
        wr64(moved, 64 + 24 * k + 8, rd64(moved, 64 + 24 * k + 8) + 64);
    moved.resize((moved.size() + 63) / 64 * 64, 0);
    const size_t extra_at = moved.size();
    for (int k = 0; k < 300000; ++k)  // many read pieces (16 KiB)
        moved.push_back(uint8_t(k * 7));
    std::memcpy(&moved[64 + 24 * count], "XTRA", 4);
    wr64(moved, 64 + 24 * count + 8, extra_at);
    wr64(moved, 64 + 24 * count + 16, 300000);
    refresh(moved);
    const fbsdf::Table r = decode(moved);
    REQUIRE(r.data().coeffs == t.data().coeffs);
    const std::string path = out_path("reader_extra.fbsdf");
    write_file(path, moved);
    REQUIRE(fbsdf::Table::load(path).data().coeffs == t.data().coeffs);
    // Its checksum is still checked.
    Bytes bad = moved;
    bad[extra_at + 280000] ^= 1;
    require_rejected(bad, "section XTRA: CRC-32 does not match");

    // read_fbsdf_header reads the header and directory only: it answers for a
    // file whose sections are cut off, which read_fbsdf rejects.
    Bytes cut = good;
    cut.resize(size_t(section(good, "NODE").offset));
    write_file(path, cut);
    const fbsdf::FbsdfHeader h = fbsdf::read_fbsdf_header(path);
    REQUIRE(h.nodes == uint32_t(t.node_count()));
    REQUIRE(h.max_order_s == uint32_t(t.max_order_s()));
    REQUIRE_THROWS_WITH(fbsdf::Table::load(path), Catch::Contains("outside the file"));
}

}  // namespace test_format_reader
