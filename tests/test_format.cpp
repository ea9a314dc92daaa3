// The .fbsdf format (docs/format.md): bit-exact round trips, float16 within
// its stated error, SCATFUN -> .fbsdf -> SCATFUN evaluating identically, the
// byte counts of fbsdf_bytes / scatfun_bytes, and a broken file for every
// check of the reader.

#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include <fourierbsdf/build/analytic.hpp>
#include <fourierbsdf/bsdf.hpp>
#include <fourierbsdf/io/fbsdf.hpp>
#include <fourierbsdf/build/project.hpp>

#include "support/fbsdf_bytes.hpp"
#include "support/temp_dir.hpp"

namespace test_format {

namespace {

using namespace fbsdf_test;
namespace an = fbsdf::analytic;

// Small tables made in code (modest node counts keep the suite fast).
const fbsdf::Table &gold_table() {
    static const fbsdf::Table t = [] {
        an::Conductor m;
        an::find_metal("Au", m.eta, m.k);
        m.alpha_u = m.alpha_v = 0.3;
        fbsdf::ProjectOptions o;
        o.nodes = 24;
        return fbsdf::Table::from_data(fbsdf::project(m, o), "gold");
    }();
    return t;
}

const fbsdf::Table &aniso_table() {
    static const fbsdf::Table t = [] {
        an::Conductor m;
        an::find_metal("Cu", m.eta, m.k);
        m.alpha_u = 0.25;
        m.alpha_v = 0.45;
        fbsdf::ProjectOptions o;
        o.nodes = 16;
        o.tolerance = 3e-3;
        o.max_order_d = 48;
        return fbsdf::Table::from_data(fbsdf::project(m, o), "aniso");
    }();
    return t;
}

const fbsdf::Table &dielectric_table() {
    static const fbsdf::Table t = [] {
        an::Dielectric m;
        m.alpha = 0.4;
        m.eta = 1.33;
        fbsdf::ProjectOptions o;
        o.nodes = 24;
        o.channels = 1;
        o.max_order_d = 96;
        return fbsdf::Table::from_data(fbsdf::project(m, o), "dielectric");
    }();
    return t;
}

// In the running test case's own folder (support/temp_dir.hpp): ctest runs
// the cases side by side.
std::string out_path(const std::string &name) { return case_temp_path(name); }

fbsdf::Table decode(const Bytes &b) { return fbsdf::decode_fbsdf(b.data(), b.size(), "broken"); }

void write_file(const std::string &path, const Bytes &b) {
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char *>(b.data()), std::streamsize(b.size()));
}

struct V3 {
    double x, y, z;
};

V3 random_dir(std::mt19937 &rng) {
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (;;) {
        V3 v{u(rng), u(rng), u(rng)};
        double l = std::sqrt(v.x * v.x + v.y * v.y + v.z * v.z);
        if (l > 0.1 && l <= 1.0)
            return {v.x / l, v.y / l, v.z / l};
    }
}

// eval and pdf of two tables agree exactly over random direction pairs.
void require_same_queries(const fbsdf::Table &a, const fbsdf::Table &b, unsigned seed) {
    fbsdf::BSDF<double> ba(a), bb(b);
    std::mt19937 rng(seed);
    for (int k = 0; k < 2000; ++k) {
        V3 wi = random_dir(rng), wo = random_dir(rng);
        auto ea = ba.eval(wi, wo), eb = bb.eval(wi, wo);
        for (int c = 0; c < 3; ++c)
            REQUIRE(ea[c] == eb[c]);
        REQUIRE(ba.pdf(wi, wo) == bb.pdf(wi, wo));
    }
}

}  // namespace

TEST_CASE("fbsdf f32 write / read is bit-exact", "[format]") {
    for (const fbsdf::Table *t : {&gold_table(), &aniso_table(), &dielectric_table()}) {
        INFO(t->name());
        for (bool samp : {false, true}) {
            fbsdf::FbsdfOptions o;
            o.sampling_tables = samp;
            const Bytes bytes = fbsdf::encode_fbsdf(*t, o);
            REQUIRE(bytes.size() == fbsdf::fbsdf_bytes(*t, fbsdf::Precision::f32, samp));
            fbsdf::Table r = decode(bytes);
            REQUIRE(r.data().nodes == t->data().nodes);
            REQUIRE(r.data().coeffs == t->data().coeffs);  // same layout: pair order
            REQUIRE(r.channels() == t->channels());
            REQUIRE(r.eta() == t->eta());
            REQUIRE(r.data().alpha[0] == t->data().alpha[0]);
            REQUIRE(r.data().alpha[1] == t->data().alpha[1]);
            REQUIRE(r.metadata() == t->metadata());
            REQUIRE(r.node_count() == t->node_count());
            size_t pairs_differ = 0;
            for (int i = 0; i < t->node_count(); ++i)
                for (int o = 0; o < t->node_count(); ++o)
                    pairs_differ += r.pair(i, o).ms != t->pair(i, o).ms ||
                                    r.pair(i, o).md != t->pair(i, o).md;
            REQUIRE(pairs_differ == 0);
            REQUIRE(fbsdf::encode_fbsdf(r, o) == bytes);
        }
    }
}

TEST_CASE("fbsdf f16 round trip is stable and within the stated error", "[format]") {
    const fbsdf::Table &t = dielectric_table();  // one channel: eval is the Y series
    fbsdf::FbsdfOptions o;
    o.precision = fbsdf::Precision::f16;
    const Bytes bytes = fbsdf::encode_fbsdf(t, o);
    REQUIRE(bytes.size() == fbsdf::fbsdf_bytes(t, fbsdf::Precision::f16));
    fbsdf::Table r = decode(bytes);
    REQUIRE(fbsdf::encode_fbsdf(r, o) == bytes);  // f16 -> float -> f16 is exact
    // Per coefficient: |a - h(a)| <= 2^-11 |a| + 2^-25 (docs/format.md 5.4).
    REQUIRE(r.coeff_count() == t.coeff_count());
    REQUIRE(r.f16());  // kept as binary16 (LoadOptions::keep_f16)
    const std::vector<float> rc = r.float_data().coeffs;
    for (size_t k = 0; k < t.coeff_count(); ++k) {
        double a = t.data().coeffs[k], h = rc[k];
        REQUIRE(std::abs(a - h) <= std::ldexp(std::abs(a), -11) + std::ldexp(1.0, -25));
    }
    // Per node pair and azimuth: |F16 - F32| <= 2^-11 sum|A| + 2^-25 N.
    fbsdf::BSDF<double> b32(t), b16(r);
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(0.0, 2.0 * fbsdf::kPi);
    const int n = t.node_count();
    int checked = 0;
    for (int i = 0; i < n; ++i)
        for (int oo = 0; oo < n; ++oo) {
            const auto &p = t.pair(i, oo);
            if (!p.md)
                continue;
            double sum = 0;
            for (uint32_t k = 0; k < p.ms * p.md; ++k)
                sum += std::abs(t.coeffs(p)[k]);
            const double bound = std::ldexp(sum, -11) + std::ldexp(double(p.ms * p.md), -25);
            // The zero nodes are doubled: a query at 0 lands on the second one.
            if (t.nodes()[i] == 0.0f || t.nodes()[oo] == 0.0f)
                continue;
            for (int k = 0; k < 4; ++k) {
                double phi_i = u(rng), phi_o = u(rng);
                double a = b32.eval_table(t.nodes()[i], phi_i, t.nodes()[oo], phi_o)[0];
                double h = b16.eval_table(t.nodes()[i], phi_i, t.nodes()[oo], phi_o)[0];
                REQUIRE(std::abs(a - h) <= bound * (1 + 1e-9) + 1e-12);
                ++checked;
            }
        }
    REQUIRE(checked > 500);
    // Halves are smaller: coefficients take half the bytes.
    REQUIRE(fbsdf::fbsdf_bytes(t, fbsdf::Precision::f16) <
            fbsdf::fbsdf_bytes(t, fbsdf::Precision::f32));
}

TEST_CASE("f16 refuses coefficients beyond its range", "[format]") {
    fbsdf::TableData d;
    d.nodes = {-1.0f, 0.0f, 0.0f, 1.0f};
    d.pairs.resize(16);
    d.pairs[3] = {0, 1, 1};
    d.coeffs = {70000.0f};
    fbsdf::Table t = fbsdf::Table::from_data(d);
    fbsdf::FbsdfOptions o;
    o.precision = fbsdf::Precision::f16;
    REQUIRE_THROWS_WITH(fbsdf::encode_fbsdf(t, o), Catch::Contains("float16 range"));
    REQUIRE_NOTHROW(fbsdf::encode_fbsdf(t));
}

TEST_CASE("SCATFUN -> fbsdf -> SCATFUN evaluates identically", "[format]") {
    for (const fbsdf::Table *t : {&gold_table(), &aniso_table(), &dielectric_table()}) {
        INFO(t->name());
        const std::string a = out_path("rt_" + t->name() + ".bsdf"),
                          b = out_path("rt_" + t->name() + ".fbsdf"),
                          c = out_path("rt_" + t->name() + "_back.bsdf");
        fbsdf::save_scatfun(*t, a);
        REQUIRE(fbsdf::scatfun_bytes(*t) == fbsdf::read_file_bytes(a).size());
        fbsdf::Table s1 = fbsdf::Table::load(a);
        fbsdf::save_fbsdf(s1, b);
        fbsdf::Table f = fbsdf::Table::load(b);  // dispatch by magic
        fbsdf::save_scatfun(f, c);
        fbsdf::Table s2 = fbsdf::Table::load(c);
        require_same_queries(s1, f, 11);
        require_same_queries(s1, s2, 12);
    }
}

TEST_CASE("reference SCATFUN files survive the .fbsdf round trip", "[format][shared]") {
    const std::string dir = FBSDF_SHARED_DATA_DIR;
    const char *files[] = {"roughgold_alpha_0.2.bsdf", "rough_dielectric.bsdf",
                           "coated_gold.bsdf", "aniso_gold_rgb_a0.2_0.4.bsdf"};
    int found = 0;
    for (const char *name : files) {
        const std::string path = dir + "/" + name;
        if (!std::ifstream(path).good())
            continue;
        ++found;
        INFO(name);
        fbsdf::Table s1 = fbsdf::Table::load(path);
        const std::string b = out_path(std::string(name) + ".fbsdf");
        const std::string c = out_path(std::string(name) + ".back.bsdf");
        fbsdf::save_fbsdf(s1, b);
        fbsdf::Table f = fbsdf::Table::load(b);
        REQUIRE(f.data().coeffs == s1.data().coeffs);
        fbsdf::save_scatfun(f, c);
        fbsdf::Table s2 = fbsdf::Table::load(c);
        require_same_queries(s1, f, 21);
        require_same_queries(s1, s2, 22);
        REQUIRE(fbsdf::fbsdf_bytes(s1, fbsdf::Precision::f16) <
                fbsdf::read_file_bytes(path).size());
    }
    if (found == 0)
        WARN("SKIPPED: " << dir << " holds none of the reference tables");
}

TEST_CASE("Table::load tells the formats apart by their magic", "[format]") {
    const std::string p = out_path("magic_test.bin");
    fbsdf::save_fbsdf(gold_table(), p);
    REQUIRE(fbsdf::is_fbsdf_file(p));
    REQUIRE_FALSE(fbsdf::is_scatfun_file(p));
    REQUIRE(fbsdf::Table::load(p).coeff_count() == gold_table().coeff_count());
    fbsdf::FbsdfHeader h = fbsdf::read_fbsdf_header(p);
    REQUIRE(h.version_major == 1);
    REQUIRE(h.nodes == uint32_t(gold_table().node_count()));
    REQUIRE(h.precision() == fbsdf::Precision::f32);
    write_file(p, Bytes{'n', 'o', 't', ' ', 'a', ' ', 't', 'a', 'b', 'l', 'e'});
    REQUIRE_THROWS_WITH(fbsdf::Table::load(p), Catch::Contains("unknown file format"));
}

TEST_CASE("metadata is stored as a JSON object", "[format]") {
    fbsdf::TableData d = gold_table().copy_data();
    d.metadata = "free text from layerlab\nwith \"quotes\"";
    fbsdf::Table t = fbsdf::Table::from_data(d);
    fbsdf::Table r = decode(fbsdf::encode_fbsdf(t));
    size_t at = 0;
    REQUIRE(fbsdf::json::valid_object(r.metadata(), at));
    REQUIRE(r.metadata().find("source_metadata") != std::string::npos);
    REQUIRE(r.metadata().find("\\\"quotes\\\"") != std::string::npos);
    REQUIRE(fbsdf::json::valid_object(gold_table().metadata(), at));  // what make writes
}

TEST_CASE("every check of the .fbsdf reader has a broken file", "[format][broken]") {
    const fbsdf::Table &t = gold_table();
    fbsdf::FbsdfOptions with_samp;
    with_samp.sampling_tables = true;
    const Bytes good = fbsdf::encode_fbsdf(t, with_samp);
    REQUIRE_NOTHROW(decode(good));
    const uint32_t n = uint32_t(t.node_count());
    const Entry node = section(good, "NODE"), rows = section(good, "ROWS"),
                pair = section(good, "PAIR"), coef = section(good, "COEF"),
                samp = section(good, "SAMP"), meta = section(good, "META");
    // The first non-empty row and its first entry.
    auto rd16 = [&](uint64_t at) { return uint16_t(good[at] | (good[at + 1] << 8)); };
    uint32_t row = 0;
    while (row + 1 < n && rd16(rows.offset + 8 * row + 6) == 0)
        ++row;
    REQUIRE(rd16(rows.offset + 8 * row + 6) > rd16(rows.offset + 8 * row + 4));
    const size_t row_at = size_t(rows.offset + 8 * row);
    const size_t pair_at = size_t(pair.offset);
    const uint64_t ncoef = rd64(good, 32);

    struct Case {
        const char *what;
        std::function<void(Bytes &)> mutate;
        bool refresh_crc;
        const char *message;
    };
    const std::vector<Case> cases = {
        {"truncated header", [](Bytes &b) { b.resize(40); }, false, "header alone needs 64"},
        {"magic", [](Bytes &b) { b[1] = 'X'; }, true, "magic"},
        {"major version", [](Bytes &b) { wr16(b, 8, 2); }, true, "version"},
        {"unknown flag", [](Bytes &b) { wr32(b, 12, rd32(b, 12) | 64u); }, true,
         "unknown flag bits"},
        {"complex flag", [](Bytes &b) { wr32(b, 12, rd32(b, 12) | 4u); }, true,
         "complex coefficients"},
        {"channels", [](Bytes &b) { wr32(b, 16, 2); }, true, "channels"},
        {"node count", [](Bytes &b) { wr32(b, 20, 1); }, true, "nodes"},
        {"max K", [](Bytes &b) { wr32(b, 24, 300); }, true, "max_order_s"},
        {"max md", [](Bytes &b) { wr32(b, 28, 5000); }, true, "max_order_d"},
        {"anisotropic flag", [](Bytes &b) { wr32(b, 12, rd32(b, 12) | 1u); }, true,
         "anisotropic flag"},
        {"coefficient count", [](Bytes &b) { wr64(b, 32, uint64_t(1) << 33); }, true,
         "coefficients"},
        {"eta", [](Bytes &b) { wrf(b, 40, std::nanf("")); }, true, "eta"},
        {"alpha", [](Bytes &b) { wrf(b, 44, INFINITY); }, true, "alpha"},
        {"too few sections", [](Bytes &b) { wr32(b, 52, 3); }, true, "directory entries"},
        {"directory past the end",
         [](Bytes &b) {
             wr32(b, 52, 64);
             b.resize(64 + 24 * 10);
         },
         false, "section directory needs"},
        {"header checksum", [](Bytes &b) { wrf(b, 44, 0.5f); }, false, "header checksum"},
        {"reserved word", [](Bytes &b) { wr32(b, 60, 1); }, true, "reserved"},
        {"misaligned section", [node](Bytes &b) { wr64(b, node.at + 8, node.offset + 4); },
         true, "not a multiple of 64"},
        {"section past the end", [coef](Bytes &b) { wr64(b, coef.at + 16, b.size()); }, true,
         "outside the file"},
        {"overlapping sections", [node, rows](Bytes &b) { wr64(b, rows.at + 8, node.offset); },
         true, "overlaps"},
        {"section checksum", [coef](Bytes &b) { b[coef.offset + 5] ^= 0x40; }, false,
         "CRC-32 does not match"},
        {"missing section", [meta](Bytes &b) { std::memcpy(&b[meta.at], "XTRA", 4); }, true,
         "section META: missing"},
        {"repeated section", [rows](Bytes &b) { std::memcpy(&b[rows.at], "NODE", 4); }, true,
         "appears twice"},
        {"SAMP without its flag", [](Bytes &b) { wr32(b, 12, rd32(b, 12) & ~8u); }, true,
         "flag 8 is not set"},
        {"NODE size", [node](Bytes &b) { wr64(b, node.at + 16, node.size - 4); }, true,
         "section NODE"},
        {"COEF size", [coef](Bytes &b) { wr64(b, coef.at + 16, coef.size - 4); }, true,
         "section COEF"},
        {"row range", [row_at, n](Bytes &b) { wr16(b, row_at + 6, uint16_t(n + 1)); }, true,
         "column range"},
        {"row order", [row_at](Bytes &b) { wr32(b, row_at, rd32(b, row_at) + 1); }, true,
         "rows are stored in order"},
        {"PAIR size", [pair](Bytes &b) { wr64(b, pair.at + 16, pair.size - 8); }, true,
         "section PAIR"},
        {"ms without md", [pair_at](Bytes &b) { wr16(b, pair_at + 6, 0); }, true,
         "both be zero or both positive"},
        {"even ms", [pair_at](Bytes &b) { wr16(b, pair_at + 4, 2); }, true, "is even"},
        {"orders past the maxima",
         [pair_at, &t](Bytes &b) { wr16(b, pair_at + 6, uint16_t(t.max_order_d() + 1)); }, true,
         "exceed the header's maxima"},
        {"block offset", [pair_at](Bytes &b) { wr32(b, pair_at, 7); }, true,
         "blocks are stored in order"},
        {"coefficients past the count",
         [coef, ncoef](Bytes &b) {
             wr64(b, 32, ncoef - 1);
             wr64(b, coef.at + 16, coef.size - 4);
         },
         true, "run past the header's count"},
        {"header maxima above the pairs",
         [&t](Bytes &b) { wr32(b, 28, uint32_t(t.max_order_d() + 1)); }, true, "max orders"},
        {"NaN coefficient",
         [coef](Bytes &b) { wrf(b, size_t(coef.offset + 8), std::nanf("")); }, true,
         "not a finite number"},
        {"invalid UTF-8 metadata", [meta](Bytes &b) { b[meta.offset + 2] = 0xFF; }, true,
         "invalid UTF-8"},
        {"metadata not JSON", [meta](Bytes &b) { b[meta.offset] = '['; }, true,
         "not a JSON object"},
        {"stale sampling tables",
         [samp](Bytes &b) { wrf(b, size_t(samp.offset + 4 * 40), 123.0f); }, true,
         "disagrees with the coefficients"},
        {"nodes out of order",
         [node](Bytes &b) {
             float f;
             std::memcpy(&f, &b[node.offset + 4], 4);
             wrf(b, size_t(node.offset), f + 0.01f);
         },
         true, "ascending"},
    };
    for (const Case &c : cases) {
        INFO(c.what);
        Bytes b = good;
        c.mutate(b);
        if (c.refresh_crc)
            refresh(b);
        REQUIRE_THROWS_WITH(decode(b), Catch::Contains(c.message));
        // The same through the file path, with the file name in the message.
        const std::string p = out_path("broken.fbsdf");
        write_file(p, b);
        REQUIRE_THROWS_WITH(fbsdf::Table::load(p), Catch::Contains(p));
    }
}

TEST_CASE("an empty pair with a stray offset is rejected", "[format][broken]") {
    // Row 0 of a table whose pair (0, 0) is empty but inside the row's range.
    fbsdf::TableData d;
    d.nodes = {-1.0f, 0.0f, 0.0f, 1.0f};
    d.pairs.resize(16);
    d.pairs[1] = {0, 1, 2};
    d.pairs[3] = {2, 1, 1};
    d.coeffs = {0.5f, 0.25f, 0.125f};
    d.metadata = "{}";
    fbsdf::Table t = fbsdf::Table::from_data(d);
    Bytes b = fbsdf::encode_fbsdf(t);
    const Entry pair = section(b, "PAIR");
    // Row 0 has columns 1 .. 3: entry 1 is the empty pair (0, 2).
    REQUIRE(rd32(b, pair.offset + 8) == 0);
    wr32(b, size_t(pair.offset + 8), 5);
    refresh(b);
    REQUIRE_THROWS_WITH(decode(b), Catch::Contains("empty pair with a non-zero offset"));
}

}  // namespace test_format
