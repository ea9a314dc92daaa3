// Hostile files: a corpus of malformed SCATFUN v1 / v2 files made
// here from small valid tables, each of which must be rejected with an
// fbsdf::Error that names the file and the field, and never crash; plus the
// peak of heap allocation while loading, which must stay near the file size.

#include <catch2/catch.hpp>

#include <fourierbsdf/fourierbsdf.hpp>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <new>
#include <string>
#include <vector>

#include "support/grid_checks.hpp"
#include "support/temp_dir.hpp"

// Counting global allocator: every operator new of this test executable
// records its size in a 16-byte header, so the live and peak byte counts are
// exact (whatever the library, the standard library or Catch2 allocate).
// Not under AddressSanitizer, whose own operator new checks more.
#if defined(__SANITIZE_ADDRESS__)
#define FBSDF_NO_COUNTING_NEW 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define FBSDF_NO_COUNTING_NEW 1
#endif
#endif

// The global operator new replacement and its counters stay outside the
// file's namespace (a replacement must be global).
namespace {
#ifndef FBSDF_NO_COUNTING_NEW
std::atomic<long long> g_live_bytes{0}, g_peak_bytes{0};

void *counted_alloc(std::size_t n) noexcept {
    void *raw = std::malloc(n + 16);
    if (!raw)
        return nullptr;
    std::memcpy(raw, &n, sizeof n);
    const long long live = g_live_bytes.fetch_add((long long)n) + (long long)n;
    long long peak = g_peak_bytes.load();
    while (live > peak && !g_peak_bytes.compare_exchange_weak(peak, live)) {
    }
    return static_cast<char *>(raw) + 16;
}
void counted_free(void *p) noexcept {
    if (!p)
        return;
    char *raw = static_cast<char *>(p) - 16;
    std::size_t n;
    std::memcpy(&n, raw, sizeof n);
    g_live_bytes.fetch_sub((long long)n);
    std::free(raw);
}
void *counted_new(std::size_t n) {
    void *p = counted_alloc(n ? n : 1);
    if (!p)
        throw std::bad_alloc();
    return p;
}

// Peak bytes allocated above the live count at construction.
struct PeakMeter {
    static constexpr bool enabled = true;
    long long base;
    PeakMeter() : base(g_live_bytes.load()) { g_peak_bytes.store(base); }
    long long peak() const { return g_peak_bytes.load() - base; }
};
}  // namespace

void *operator new(std::size_t n) { return counted_new(n); }
void *operator new[](std::size_t n) { return counted_new(n); }
void *operator new(std::size_t n, const std::nothrow_t &) noexcept { return counted_alloc(n ? n : 1); }
void *operator new[](std::size_t n, const std::nothrow_t &) noexcept {
    return counted_alloc(n ? n : 1);
}
void operator delete(void *p) noexcept { counted_free(p); }
void operator delete[](void *p) noexcept { counted_free(p); }
void operator delete(void *p, std::size_t) noexcept { counted_free(p); }
void operator delete[](void *p, std::size_t) noexcept { counted_free(p); }
void operator delete(void *p, const std::nothrow_t &) noexcept { counted_free(p); }
void operator delete[](void *p, const std::nothrow_t &) noexcept { counted_free(p); }
#else
struct PeakMeter {
    static constexpr bool enabled = false;
    long long peak() const { return 0; }
};
}  // namespace
#endif

namespace test_hostile_files {

namespace {

using Bytes = std::vector<unsigned char>;

// The running test case's own folder (support/temp_dir.hpp): ctest runs the
// cases side by side.
std::string out_dir() { return fbsdf_test::case_temp_dir(); }

void write_file(const std::string &path, const Bytes &b) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char *>(b.data()), std::streamsize(b.size()));
    REQUIRE(out.good());
}
Bytes read_file(const std::string &path) {
    std::ifstream in(path, std::ios::binary);
    return Bytes(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void put_u32(Bytes &b, size_t at, uint32_t v) {
    for (int k = 0; k < 4; ++k)
        b[at + k] = uint8_t(v >> (8 * k));
}
uint32_t get_u32(const Bytes &b, size_t at) {
    uint32_t v = 0;
    for (int k = 0; k < 4; ++k)
        v |= uint32_t(b[at + k]) << (8 * k);
    return v;
}
void put_f32(Bytes &b, size_t at, float f) {
    uint32_t v;
    std::memcpy(&v, &f, 4);
    put_u32(b, at, v);
}

// A small positive table: F = c0 (1 + 0.5 cos phi_d + 0.25 cos 2 phi_d)
// (+ 0.1 c0 cos(phi_s) terms when anisotropic), with c0 a smooth function of
// the node pair; some pairs empty so the offset table is not uniform.
fbsdf::TableData small_table(int channels, bool aniso, int md = 3) {
    fbsdf::TableData d;
    d.nodes = {-1.0f, -0.6f, -0.2f, 0.0f, 0.0f, 0.3f, 0.7f, 1.0f};
    d.channels = channels;
    d.eta = 1.5f;
    const int n = int(d.nodes.size());
    d.pairs.resize(size_t(n) * n);
    for (int i = 0; i < n; ++i)
        for (int o = 0; o < n; ++o) {
            auto &p = d.pairs[size_t(i) * n + o];
            if ((i + o) % 5 == 4)
                continue;  // empty pair
            const int K = aniso && (i + o) % 2 == 0 ? 1 : 0;
            p.offset = uint32_t(d.coeffs.size());
            p.ms = uint32_t(2 * K + 1);
            p.md = uint32_t(md);
            const float c0 = 0.2f + 0.05f * float(i + 2 * o) / float(n);
            for (int c = 0; c < channels; ++c)
                for (int s = -K; s <= K; ++s)
                    for (int j = 0; j < md; ++j) {
                        float v = s == 0 ? c0 * std::pow(0.5f, float(j)) : 0.05f * c0;
                        d.coeffs.push_back(v * (1.0f + 0.1f * float(c)));
                    }
        }
    d.metadata = "{\"made_by\": \"test_hostile_files\"}";
    return d;
}

// Byte offsets of the sections of a SCATFUN file written by save_scatfun
// (no parameters).
struct Layout {
    int version;
    uint32_t n, ncoeffs, nmeta, marginal_orders;
    size_t nodes, cdf, offsets, coeffs, metadata, end;
    size_t pair_words() const { return version == 1 ? 2 : 3; }
    // header field positions
    size_t f_flags() const { return 8; }
    size_t f_nodes() const { return 12; }
    size_t f_ncoeffs() const { return 16; }
    size_t f_max_s() const { return 20; }  // v2 only
    size_t f_max_d() const { return version == 1 ? 20 : 24; }
    size_t f_channels() const { return f_max_d() + 4; }
    size_t f_bases() const { return f_max_d() + 8; }
    size_t f_meta() const { return f_max_d() + 12; }
    size_t f_params() const { return f_max_d() + 16; }
    size_t f_param_values() const { return f_max_d() + 20; }
    size_t f_eta() const { return f_max_d() + 24; }
};

Layout layout_of(const Bytes &b) {
    Layout l;
    l.version = b[7];
    l.n = get_u32(b, 12);
    l.ncoeffs = get_u32(b, 16);
    l.marginal_orders = l.version == 1 ? 1 : get_u32(b, 20) / 2 + 1;
    l.nmeta = get_u32(b, l.f_meta());
    l.nodes = 64;
    l.cdf = l.nodes + 4 * size_t(l.n);
    l.offsets = l.cdf + 4 * size_t(l.n) * l.n * l.marginal_orders;
    l.coeffs = l.offsets + 4 * size_t(l.n) * l.n * l.pair_words();
    l.metadata = l.coeffs + 4 * size_t(l.ncoeffs);
    l.end = l.metadata + l.nmeta;
    REQUIRE(l.end == b.size());
    return l;
}

Bytes valid_file(int channels, bool aniso, const std::string &name) {
    fbsdf::Table t = fbsdf::Table::from_data(small_table(channels, aniso));
    const std::string path = out_dir() + "/" + name;
    fbsdf::save_scatfun(t, path);
    Bytes b = read_file(path);
    REQUIRE(b.size() > 64);
    REQUIRE(int(b[7]) == (aniso ? 2 : 1));
    return b;
}

struct Hostile {
    std::string what;
    Bytes bytes;
};

// The malformed variants of one valid SCATFUN file.
std::vector<Hostile> hostile_corpus(const Bytes &good) {
    const Layout L = layout_of(good);
    std::vector<Hostile> out;
    auto add = [&](const std::string &what, const std::function<void(Bytes &)> &edit) {
        Bytes b = good;
        edit(b);
        out.push_back({what, std::move(b)});
    };
    auto set_u32 = [&](const std::string &what, size_t at, uint32_t v) {
        add(what + " = " + std::to_string(v), [=](Bytes &b) { put_u32(b, at, v); });
    };

    // Truncated at, and one byte either side of, every section boundary, and
    // at a stride through the file.
    const size_t bounds[] = {0,        7,         8,           L.nodes,    L.cdf,
                             L.offsets, L.coeffs, L.metadata, L.end - 1};
    std::vector<size_t> cuts;
    for (size_t b : bounds)
        for (long long d = -1; d <= 1; ++d)
            if ((long long)b + d >= 0 && size_t((long long)b + d) < L.end)
                cuts.push_back(size_t((long long)b + d));
    for (size_t c = 1; c < L.end; c += 37)
        cuts.push_back(c);
    for (size_t c : cuts)
        add("truncated to " + std::to_string(c) + " bytes", [=](Bytes &b) { b.resize(c); });
    add("one byte appended", [](Bytes &b) { b.push_back(0); });
    add("a section's worth appended", [](Bytes &b) { b.resize(b.size() + 4096, 0); });

    // Magic and version.
    for (int k = 0; k < 7; ++k)
        add("magic byte " + std::to_string(k) + " changed", [=](Bytes &b) { b[k] ^= 0x20; });
    for (int v : {0, 3, 4, 127, 255})
        add("version " + std::to_string(v), [=](Bytes &b) { b[7] = uint8_t(v); });
    if (L.version == 2) {
        // A version-1 header on a version-2 body (and vice versa below).
        add("version 1 on a version-2 body", [](Bytes &b) { b[7] = 1; });
    } else {
        add("version 2 on a version-1 body", [](Bytes &b) { b[7] = 2; });
    }

    // Header fields, including counts whose products overflow 32 and 64 bits.
    for (uint32_t v : {0u, 2u, 3u, 4u, 5u, 0x80000001u, 0xFFFFFFFFu})
        set_u32("flags", L.f_flags(), v);
    for (uint32_t v : {0u, 1u, L.n - 1, L.n + 1, 2 * L.n, 65536u, 65537u, 0x10000000u, 0x80000000u,
                       0xFFFFFFFFu})
        set_u32("nNodes", L.f_nodes(), v);
    for (uint32_t v : {0u, L.ncoeffs - 1, L.ncoeffs + 1, 0x40000000u, 0x40000001u, 0x80000000u,
                       0xFFFFFFFFu})
        set_u32("nCoeffs", L.f_ncoeffs(), v);
    if (L.version == 2) {
        for (uint32_t v : {0u, 1u, 2u, 4u, 5u, 511u, 513u, 0x7FFFFFFFu, 0xFFFFFFFFu})
            if (v != get_u32(good, L.f_max_s()))
                set_u32("nMaxOrderS", L.f_max_s(), v);
    }
    for (uint32_t v : {0u, 1u, 2u, 4097u, 0x40000000u, 0xFFFFFFFFu})
        set_u32(L.version == 1 ? "nMaxOrder" : "nMaxOrderD", L.f_max_d(), v);
    for (uint32_t v : {0u, 2u, 4u, 0x55555556u, 0xFFFFFFFFu})
        set_u32("nChannels", L.f_channels(), v);
    for (uint32_t v : {0u, 2u, 3u, 0x40000000u, 0xFFFFFFFFu})
        set_u32("nBases", L.f_bases(), v);
    for (uint32_t v : {L.nmeta + 1, 0x7FFFFFFFu, 0xFFFFFFFFu})
        set_u32("nMetadataBytes", L.f_meta(), v);
    for (uint32_t v : {1u, 0x3FFFFFFFu, 0x40000000u, 0xFFFFFFFFu}) {
        set_u32("nParameters", L.f_params(), v);
        set_u32("nParameterValues", L.f_param_values(), v);
    }
    add("every count 0xFFFFFFFF", [&](Bytes &b) {
        for (size_t at = 12; at < L.f_eta(); at += 4)
            put_u32(b, at, 0xFFFFFFFFu);
    });
    add("nNodes 65536 and nCoeffs, nParameters, nParameterValues, nMetadata maximal",
        [&](Bytes &b) {
            put_u32(b, L.f_nodes(), 65536u);
            put_u32(b, L.f_ncoeffs(), 0xFFFFFFFFu);
            put_u32(b, L.f_params(), 0xFFFFFFFFu);
            put_u32(b, L.f_param_values(), 0xFFFFFFFFu);
            put_u32(b, L.f_meta(), 0xFFFFFFFFu);
        });
    // Sizes that agree with the file's length modulo 2^32 but not exactly.
    add("nCoeffs off by 2^30 words (2^32 bytes)", [&](Bytes &b) {
        put_u32(b, L.f_ncoeffs(), L.ncoeffs + 0x40000000u);
    });
    for (float v : {std::nanf(""), std::numeric_limits<float>::infinity(),
                    -std::numeric_limits<float>::infinity(), 0.0f, -0.0f, -1.5f})
        add("eta = " + std::to_string(v), [&, v](Bytes &b) { put_f32(b, L.f_eta(), v); });

    // Nodes.
    const size_t first_zero = [&] {
        for (uint32_t k = 0; k < L.n; ++k) {
            float x;
            uint32_t w = get_u32(good, L.nodes + 4 * k);
            std::memcpy(&x, &w, 4);
            if (x == 0.0f)
                return size_t(k);
        }
        return size_t(0);
    }();
    for (uint32_t k = 0; k < L.n; ++k) {
        const size_t at = L.nodes + 4 * k;
        add("node " + std::to_string(k) + " NaN", [=](Bytes &b) { put_f32(b, at, std::nanf("")); });
        add("node " + std::to_string(k) + " +Inf",
            [=](Bytes &b) { put_f32(b, at, std::numeric_limits<float>::infinity()); });
        add("node " + std::to_string(k) + " = 1.5", [=](Bytes &b) { put_f32(b, at, 1.5f); });
        add("node " + std::to_string(k) + " = -1.0001",
            [=](Bytes &b) { put_f32(b, at, -1.0001f); });
        if (k + 1 < L.n && get_u32(good, at) != get_u32(good, at + 4))
            add("nodes " + std::to_string(k) + ", " + std::to_string(k + 1) + " swapped",
                [=](Bytes &b) {
                    for (int j = 0; j < 4; ++j)
                        std::swap(b[at + j], b[at + 4 + j]);
                });
    }
    add("missing zero node (second zero moved to 0.1)",
        [=](Bytes &b) { put_f32(b, L.nodes + 4 * (first_zero + 1), 0.1f); });
    add("missing zero node (first zero moved to -0.1)",
        [=](Bytes &b) { put_f32(b, L.nodes + 4 * first_zero, -0.1f); });
    add("three zero nodes", [=](Bytes &b) { put_f32(b, L.nodes + 4 * (first_zero + 2), 0.0f); });
    add("duplicated non-zero node", [=](Bytes &b) {
        put_u32(b, L.nodes + 4, get_u32(b, L.nodes));
    });

    // Offset table: offsets past the end, impossible and overlapping orders.
    const size_t W = L.pair_words();
    std::vector<size_t> nonempty;
    for (size_t p = 0; p < size_t(L.n) * L.n; ++p)
        if (get_u32(good, L.offsets + 4 * (W * p + W - 1)) != 0)
            nonempty.push_back(p);
    REQUIRE(nonempty.size() > 8);
    const size_t picks[] = {nonempty.front(), nonempty[nonempty.size() / 2], nonempty.back()};
    for (size_t p : picks) {
        const size_t at = L.offsets + 4 * W * p;
        const std::string e = "pair " + std::to_string(p) + " ";
        set_u32(e + "offset", at, L.ncoeffs);
        set_u32(e + "offset", at, L.ncoeffs - 1);
        set_u32(e + "offset", at, 0x7FFFFFFFu);
        set_u32(e + "offset", at, 0xFFFFFFFFu);
        set_u32(e + "offset", at, 0xFFFFFFFEu);
        const size_t md_at = at + 4 * (W - 1);
        set_u32(e + "md", md_at, get_u32(good, L.f_max_d()) + 1);
        set_u32(e + "md", md_at, 0x80000000u);
        set_u32(e + "md", md_at, 0xFFFFFFFFu);
        // TableData::Pair holds the orders in 16 bits: 2^16 + md would read
        // as md itself (a valid file) if the reader narrowed before checking.
        set_u32(e + "md", md_at, 0x10000u + get_u32(good, md_at));
        if (L.version == 2) {
            const size_t ms_at = at + 4;
            set_u32(e + "ms", ms_at, 2u);
            set_u32(e + "ms", ms_at, get_u32(good, L.f_max_s()) + 2);
            set_u32(e + "ms", ms_at, 0xFFFFFFFFu);
            set_u32(e + "ms", ms_at, 0x55555555u);
            set_u32(e + "ms", ms_at, 0x10000u + get_u32(good, ms_at));
        }
    }
    // Two pairs whose coefficient ranges overlap without being the same
    // range: each pair's coefficients would mean two different things.
    for (size_t k = 1; k < 4; ++k) {
        const size_t p = nonempty[k], q = nonempty[k - 1];
        add("pair " + std::to_string(p) + " overlaps pair " + std::to_string(q), [=](Bytes &b) {
            put_u32(b, L.offsets + 4 * W * p, get_u32(b, L.offsets + 4 * W * q) + 1);
        });
    }

    // Non-finite coefficients.
    for (uint32_t c : {0u, L.ncoeffs / 3, L.ncoeffs / 2, L.ncoeffs - 1}) {
        const size_t at = L.coeffs + 4 * size_t(c);
        const std::string e = "coefficient " + std::to_string(c) + " ";
        add(e + "NaN", [=](Bytes &b) { put_f32(b, at, std::nanf("")); });
        add(e + "+Inf", [=](Bytes &b) { put_f32(b, at, std::numeric_limits<float>::infinity()); });
        add(e + "-Inf",
            [=](Bytes &b) { put_f32(b, at, -std::numeric_limits<float>::infinity()); });
        add(e + "signalling NaN", [=](Bytes &b) { put_u32(b, at, 0x7F800001u); });
        add(e + "1e30", [=](Bytes &b) { put_f32(b, at, 1e30f); });
        add(e + "-3e38", [=](Bytes &b) { put_f32(b, at, -3e38f); });
    }
    return out;
}

// Peak allocation of loading a valid file (bytes).
long long valid_load_peak(const Bytes &b, const std::string &path) {
    write_file(path, b);
    PeakMeter meter;
    fbsdf::Table t = fbsdf::Table::load(path);
    return meter.peak();
}

// Loads every file of the corpus; each must throw fbsdf::Error naming the
// file and a field ("<path>: <field>: <message>"), and allocate no more than
// 1.5 x its size or `valid_peak` (what loading the valid file it was made
// from costs: a malformed file may get as far as building the table), plus a
// fixed allowance for stream buffers and messages. The 1.5 x bound of valid
// loads is the test case "loading a file allocates ..." below.
void check_corpus(const std::vector<Hostile> &corpus, const std::string &stem,
                  long long valid_peak) {
    long long worst_peak = 0;
    size_t rejected = 0;
    for (size_t k = 0; k < corpus.size(); ++k) {
        const Hostile &h = corpus[k];
        const std::string path = out_dir() + "/" + stem + "_" + std::to_string(k) + ".bsdf";
        write_file(path, h.bytes);
        INFO("file " << path << ": " << h.what);
        std::string msg;
        PeakMeter meter;
        try {
            fbsdf::Table t = fbsdf::Table::load(path);
        } catch (const fbsdf::Error &e) {
            msg = e.what();
        }
        const long long peak = meter.peak();
        worst_peak = std::max(worst_peak, peak - (long long)h.bytes.size());
        INFO("message: " << msg);
        REQUIRE(!msg.empty());
        // "<path>: <field>: <what was expected>"
        REQUIRE(msg.rfind(path + ": ", 0) == 0);
        const std::string rest = msg.substr(path.size() + 2);
        CHECK(rest.find(": ") != std::string::npos);
        CHECK(rest.find(": ") > 0);
        CHECK(peak <= std::max((long long)(1.5 * double(h.bytes.size())), valid_peak) + 65536);
        ++rejected;
        std::remove(path.c_str());
    }
    std::printf("hostile %s: %zu files, all rejected; largest allocation peak beyond the file "
                "size: %lld bytes\n",
                stem.c_str(), rejected, worst_peak);
}

}  // namespace

namespace {
void hostile_scatfun(bool aniso, const std::string &stem) {
    std::vector<Hostile> corpus;
    long long valid_peak = 0;
    for (int channels : {1, 3}) {
        const Bytes base = valid_file(channels, aniso, stem + "_base.bsdf");
        valid_peak = std::max(valid_peak, valid_load_peak(base, out_dir() + "/" + stem + "_ok.bsdf"));
        auto part = hostile_corpus(base);
        corpus.insert(corpus.end(), part.begin(), part.end());
    }
    REQUIRE(corpus.size() >= 200);
    check_corpus(corpus, stem, valid_peak);
}
}  // namespace

TEST_CASE("hostile SCATFUN v1 files are rejected with a clear error", "[hostile][scatfun]") {
    hostile_scatfun(false, "hostile_v1");
}

TEST_CASE("hostile SCATFUN v2 files are rejected with a clear error", "[hostile][scatfun]") {
    hostile_scatfun(true, "hostile_v2");
}

TEST_CASE("the valid base files of the hostile corpus load", "[hostile][scatfun]") {
    // Guards the corpus: a mutation is only meaningful if the original loads.
    for (bool aniso : {false, true})
        for (int channels : {1, 3}) {
            const std::string path = out_dir() + "/hostile_base_ok.bsdf";
            write_file(path, valid_file(channels, aniso, "hostile_base_tmp.bsdf"));
            fbsdf::Table t = fbsdf::Table::load(path);
            CHECK(t.node_count() == 8);
            CHECK(t.channels() == channels);
            CHECK(t.anisotropic() == aniso);
        }
}

namespace {
// A table of realistic shape: n nodes (doubled zero), every pair with md
// orders in phi_d and 2K+1 in phi_s; `sparse` empties the transmission pairs.
fbsdf::TableData sized_table(int n_half, int channels, int K, int md, bool sparse) {
    fbsdf::TableData d;
    for (int k = 0; k < n_half; ++k)
        d.nodes.push_back(-1.0f + float(k) / float(n_half - 1));
    for (int k = 0; k < n_half; ++k)
        d.nodes.push_back(float(k) / float(n_half - 1));
    d.channels = channels;
    const int n = int(d.nodes.size());
    d.pairs.resize(size_t(n) * n);
    for (int i = 0; i < n; ++i)
        for (int o = 0; o < n; ++o) {
            if (sparse && (i < n_half) == (o < n_half))
                continue;
            auto &p = d.pairs[size_t(i) * n + o];
            p.offset = uint32_t(d.coeffs.size());
            p.ms = uint32_t(2 * K + 1);
            p.md = uint32_t(md);
            for (int c = 0; c < channels; ++c)
                for (int s = -K; s <= K; ++s)
                    for (int j = 0; j < md; ++j)
                        d.coeffs.push_back((s == 0 ? 1.0f : 0.1f) / float(1 + j * j));
        }
    return d;
}

// Prints the peak of heap allocation while loading `path` without the
// default sampling grid and what the table keeps, and asserts the load's
// bound: peak <= 1.5 x the file size (the
// float32 size for an f16 file loaded widened), with no fixed allowance: the
// stream is closed before the sampling tables are built, and the
// certificates' transforms take about 110 bytes per order (SeriesMinimum::points),
// so a 91 kB f16 file of 172 orders fits too. Checked on tables of a few
// orders per pair (whose pair entry, marginal, CDF and envelope weigh as
// much as their coefficients) and of a few hundred orders.
// `float_size` > 0: the file is f16 and loaded widened to float (keep_f16
// false), so the bound is that of the f32 file. `omits_samp`: an .fbsdf
// file without its SAMP section, so the bound adds what that section
// would hold and the table rebuilds: the marginal and CDF, 8 (K + 1) bytes
// per slot (a SCATFUN file stores them).
void report_load_peak(const std::string &label, const std::string &path, double float_size = 0,
                      bool omits_samp = false) {
    const long long size = (long long)read_file(path).size();
    long long peak = 0, kept = 0;
    int orders = 0;
    double samp = 0;
    {
        fbsdf::LoadOptions options;
        options.keep_f16 = !(float_size > 0);
        // The table's own arrays: the default sampling grid is extra memory
        // of its own budget (GridOptions::memory_ratio, measured by
        // bench/fbsdf_grid).
        options.sampling_grid = false;
        PeakMeter meter;
        fbsdf::Table t = fbsdf::Table::load(path, options);
        peak = meter.peak();
        kept = (long long)t.memory_bytes();
        orders = t.max_order_s() + t.max_order_d();
        samp = omits_samp ? 8.0 * double(fbsdf::detail::table_state(t).slot_count()) * fbsdf::detail::table_state(t).marginal_orders() : 0.0;
    }
    std::printf("load peak %-34s file %10lld B, peak heap %10lld B (%.3f x), table keeps "
                "%10lld B (%.3f x)\n",
                label.c_str(), size, peak, double(peak) / double(size), kept,
                double(kept) / double(size));
    const double reference = float_size > 0 ? float_size : double(size);
    INFO(label << ": peak " << peak << " B, kept " << kept << " B, reference size " << reference
                << " B, orders " << orders);
    CHECK(double(peak) <= 1.5 * reference + samp);
}
}  // namespace

TEST_CASE("loading a file allocates at most about 1.5 times its size", "[hostile][memory]") {
    if (!PeakMeter::enabled) {
        WARN("allocation peak not measured: the counting operator new is off under ASan");
        return;
    }
    struct Case {
        const char *label;
        int n_half, channels, K, md;
        bool sparse;
    };
    // (The anisotropic table of many orders has 24 nodes: with 58, a 63 MB
    // file, its build and each load took 15 s, most of this test's time.)
    const Case cases[] = {
        {"iso RGB 58 nodes x 170 orders", 29, 3, 0, 170, false},
        {"iso Y 114 nodes x 92, sparse", 57, 1, 0, 92, true},
        {"iso Y 200 nodes x 4 orders", 100, 1, 0, 4, false},
        {"aniso RGB 24 nodes, 9 x 172", 12, 3, 4, 172, false},
        {"aniso Y 100 nodes, 5 x 2, sparse", 50, 1, 2, 2, true},
    };
    for (const Case &c : cases) {
        const std::string path = out_dir() + "/load_peak.bsdf";
        fbsdf::save_scatfun(
            fbsdf::Table::from_data(sized_table(c.n_half, c.channels, c.K, c.md, c.sparse)),
            path);
        report_load_peak(c.label, path);
    }
    const std::string shared = FBSDF_SHARED_DATA_DIR;
    for (const char *f : {"roughgold_alpha_0.2.bsdf", "coated_gold.bsdf", "rough_dielectric.bsdf",
                          "aniso_gold_rgb_a0.2_0.4.bsdf"}) {
        const std::string path = shared + "/" + f;
        if (std::ifstream(path).good())
            report_load_peak(f, path);
        else
            WARN("shared data absent, not measured: " << path);
    }
}

// ---------------------------------------------------------------------------
// .fbsdf (docs/format.md): the same treatment. Most edits are made twice:
// as they are (a checksum catches them) and with every CRC-32 rewritten to
// match (a hostile writer), so that the checks behind the checksums are
// reached too.
namespace {

uint64_t get_u64(const Bytes &b, size_t at) {
    return uint64_t(get_u32(b, at)) | uint64_t(get_u32(b, at + 4)) << 32;
}
void put_u64(Bytes &b, size_t at, uint64_t v) {
    put_u32(b, at, uint32_t(v));
    put_u32(b, at + 4, uint32_t(v >> 32));
}
void put_u16(Bytes &b, size_t at, uint16_t v) {
    b[at] = uint8_t(v);
    b[at + 1] = uint8_t(v >> 8);
}

struct Section {
    std::string tag;
    size_t entry, offset, size;
};

std::vector<Section> fbsdf_sections(const Bytes &b) {
    std::vector<Section> s;
    const uint32_t count = get_u32(b, 52);
    for (uint32_t k = 0; k < count; ++k) {
        const size_t e = 64 + 24 * size_t(k);
        s.push_back({std::string(reinterpret_cast<const char *>(&b[e]), 4), e,
                     size_t(get_u64(b, e + 8)), size_t(get_u64(b, e + 16))});
    }
    return s;
}
const Section &section(const std::vector<Section> &s, const char *tag) {
    for (const Section &x : s)
        if (x.tag == tag)
            return x;
    FAIL("no section " << tag);
    return s.front();
}

// Rewrites every section CRC and the header CRC to match the bytes.
void fix_crcs(Bytes &b) {
    const uint32_t count = get_u32(b, 52);
    const size_t dir_end = 64 + 24 * size_t(count);
    if (count > 64 || dir_end > b.size())
        return;
    for (uint32_t k = 0; k < count; ++k) {
        const size_t e = 64 + 24 * size_t(k);
        const uint64_t off = get_u64(b, e + 8), len = get_u64(b, e + 16);
        if (off <= b.size() && len <= b.size() - off)
            put_u32(b, e + 4, fbsdf::crc32(b.data() + off, size_t(len)));
    }
    uint32_t crc = fbsdf::crc32(b.data(), 56);
    crc = fbsdf::crc32(b.data() + 64, dir_end - 64, crc);
    put_u32(b, 56, crc);
}

Bytes valid_fbsdf(int channels, bool aniso, fbsdf::Precision precision, bool samp,
                  const std::string &name) {
    const fbsdf::Table t = fbsdf::Table::from_data(small_table(channels, aniso));
    fbsdf::FbsdfOptions opt;
    opt.precision = precision;
    opt.sampling_tables = samp;
    const std::string path = out_dir() + "/" + name;
    fbsdf::save_fbsdf(t, path, opt);
    Bytes b = read_file(path);
    REQUIRE(b.size() > 64);
    REQUIRE(fbsdf::Table::load(path).node_count() == 8);
    return b;
}

std::vector<Hostile> hostile_fbsdf_corpus(const Bytes &good) {
    std::vector<Hostile> out;
    const std::vector<Section> secs = fbsdf_sections(good);
    const bool f16 = (get_u32(good, 12) & 2u) != 0;
    const bool has_samp = (get_u32(good, 12) & 8u) != 0;
    // edit, and (if `both`) edit + rewritten checksums
    auto add = [&](const std::string &what, const std::function<void(Bytes &)> &edit,
                   bool both = true) {
        Bytes b = good;
        edit(b);
        out.push_back({what + " (checksums stale)", b});
        if (both) {
            fix_crcs(b);
            out.push_back({what + " (checksums rewritten)", b});
        }
    };
    auto u32_field = [&](const std::string &what, size_t at, uint32_t v) {
        add(what + " = " + std::to_string(v), [=](Bytes &b) { put_u32(b, at, v); });
    };
    auto u64_field = [&](const std::string &what, size_t at, uint64_t v) {
        add(what + " = " + std::to_string(v), [=](Bytes &b) { put_u64(b, at, v); });
    };

    // Truncations at, and either side of, every section boundary, and at a stride.
    std::vector<size_t> cuts = {0, 7, 8, 55, 56, 63, 64, 65};
    for (const Section &s : secs)
        for (size_t c : {s.entry, s.entry + 24, s.offset - 1, s.offset, s.offset + 1,
                         s.offset + s.size - 1})
            if (c < good.size())
                cuts.push_back(c);
    for (size_t c = 3; c < good.size(); c += 61)
        cuts.push_back(c);
    for (size_t c : cuts)
        add("truncated to " + std::to_string(c) + " bytes", [=](Bytes &b) { b.resize(c); },
            false);

    // Magic, version, one flipped byte in the header and in every section.
    for (int k = 0; k < 8; ++k)
        add("magic byte " + std::to_string(k) + " changed", [=](Bytes &b) { b[k] ^= 0x01; },
            false);
    for (uint16_t v : {0, 2, 0xFFFF})
        add("major version " + std::to_string(v), [=](Bytes &b) { put_u16(b, 8, v); });
    for (size_t at : {size_t(12), size_t(40), size_t(56), size_t(64), size_t(70)})
        add("header byte " + std::to_string(at) + " flipped", [=](Bytes &b) { b[at] ^= 0x10; },
            false);
    for (const Section &s : secs)
        for (size_t at : {s.offset, s.offset + s.size / 2, s.offset + s.size - 1})
            add("section " + s.tag + " byte " + std::to_string(at) + " flipped (CRC)",
                [=](Bytes &b) { b[at] ^= 0x04; }, false);

    // Header fields (checksums rewritten, so the field checks themselves fire).
    const uint32_t flags = get_u32(good, 12), n = get_u32(good, 20);
    const uint32_t max_k = get_u32(good, 24), max_md = get_u32(good, 28);
    const uint64_t ncoef = get_u64(good, 32);
    for (uint32_t v : {flags ^ 1u, flags ^ 2u, flags | 4u, flags ^ 8u, flags | 16u,
                       flags | 0x80000000u})
        u32_field("flags", 12, v);
    for (uint32_t v : {0u, 2u, 4u, 0xFFFFFFFFu})
        if (v != get_u32(good, 16))
            u32_field("channels", 16, v);
    for (uint32_t v : {0u, 1u, n - 1, n + 1, 65535u, 65536u, 0xFFFFFFFFu})
        u32_field("nodes", 20, v);
    for (uint32_t v : {max_k + 1, 256u, 0xFFFFFFFFu})
        u32_field("max K", 24, v);
    if (max_k > 0)
        u32_field("max K", 24, max_k - 1);
    for (uint32_t v : {max_md - 1, max_md + 1, 4097u, 0xFFFFFFFFu})
        u32_field("max md", 28, v);
    for (uint64_t v : {ncoef - 1, ncoef + 1, uint64_t(1) << 32, uint64_t(1) << 62,
                       ~uint64_t(0)})
        u64_field("coefficients", 32, v);
    for (float v : {std::nanf(""), std::numeric_limits<float>::infinity(), 0.0f, -1.0f})
        add("eta = " + std::to_string(v), [=](Bytes &b) { put_f32(b, 40, v); });
    for (float v : {std::nanf(""), -std::numeric_limits<float>::infinity()})
        add("alpha_v = " + std::to_string(v), [=](Bytes &b) { put_f32(b, 48, v); });
    for (uint32_t v : {0u, 4u, uint32_t(secs.size()) + 1, 65u, 0xFFFFFFFFu})
        u32_field("sections", 52, v);

    // Directory entries.
    for (size_t k = 0; k < secs.size(); ++k) {
        const Section &s = secs[k];
        const std::string e = "entry " + s.tag + " ";
        u64_field(e + "offset", s.entry + 8, s.offset + 1);
        u64_field(e + "offset", s.entry + 8, s.offset + 64);
        u64_field(e + "offset", s.entry + 8, 0);
        u64_field(e + "offset", s.entry + 8, good.size() / 64 * 64 + 64);
        u64_field(e + "offset", s.entry + 8, uint64_t(1) << 63);
        u64_field(e + "size", s.entry + 16, s.size + 1);
        u64_field(e + "size", s.entry + 16, ~uint64_t(0));
        u64_field(e + "size", s.entry + 16, ~uint64_t(0) - s.offset + 1);
        if (s.size > 0)
            u64_field(e + "size", s.entry + 16, s.size - 1);
        add(e + "tag unknown", [=](Bytes &b) { std::memcpy(&b[s.entry], "XXXX", 4); });
        const Section &other = secs[(k + 1) % secs.size()];
        add(e + "tag duplicates " + other.tag,
            [=](Bytes &b) { std::memcpy(&b[s.entry], other.tag.data(), 4); });
        add(e + "overlaps " + other.tag, [=](Bytes &b) {
            put_u64(b, s.entry + 8, other.offset);
        });
    }

    // Section contents (checksums rewritten).
    const Section &node = section(secs, "NODE"), &rows = section(secs, "ROWS");
    const Section &pair = section(secs, "PAIR"), &coef = section(secs, "COEF");
    const Section &meta = section(secs, "META");
    for (uint32_t k = 0; k < n; k += 3) {
        const size_t at = node.offset + 4 * k;
        add("node " + std::to_string(k) + " NaN", [=](Bytes &b) { put_f32(b, at, std::nanf("")); });
        add("node " + std::to_string(k) + " = 1.25", [=](Bytes &b) { put_f32(b, at, 1.25f); });
        add("node " + std::to_string(k) + " = -3", [=](Bytes &b) { put_f32(b, at, -3.0f); });
    }
    add("nodes 0 and 1 swapped", [=](Bytes &b) {
        for (int j = 0; j < 4; ++j)
            std::swap(b[node.offset + j], b[node.offset + 4 + j]);
    });
    add("three zero nodes", [=](Bytes &b) {
        for (uint32_t k = 0; k + 2 < n; ++k)
            if (get_u32(b, node.offset + 4 * k) == 0) {
                put_f32(b, node.offset + 4 * (k + 2), 0.0f);
                return;
            }
    });
    for (uint32_t i = 0; i < n; i += 2) {
        const size_t r = rows.offset + 8 * i;
        const uint16_t begin = uint16_t(get_u32(good, r + 4)), end = uint16_t(get_u32(good, r + 4) >> 16);
        const std::string e = "ROWS[" + std::to_string(i) + "] ";
        add(e + "first + 1", [=](Bytes &b) { put_u32(b, r, get_u32(b, r) + 1); });
        add(e + "begin > end", [=](Bytes &b) {
            put_u16(b, r + 4, uint16_t(end + 1));
        });
        add(e + "end past the nodes", [=](Bytes &b) { put_u16(b, r + 6, uint16_t(n + 1)); });
        add(e + "end = 65535", [=](Bytes &b) { put_u16(b, r + 6, 0xFFFF); });
        if (begin == end)
            add(e + "empty at a non-zero column", [=](Bytes &b) {
                put_u16(b, r + 4, 3);
                put_u16(b, r + 6, 3);
            });
    }
    const size_t entries = pair.size / 8;
    for (size_t p = 0; p < entries; p += std::max<size_t>(1, entries / 6)) {
        const size_t e = pair.offset + 8 * p;
        const uint16_t ms = uint16_t(get_u32(good, e + 4)), md = uint16_t(get_u32(good, e + 4) >> 16);
        const std::string w = "PAIR entry " + std::to_string(p) + " ";
        add(w + "offset + 1", [=](Bytes &b) { put_u32(b, e, get_u32(b, e) + 1); });
        add(w + "offset 0xFFFFFFFF", [=](Bytes &b) { put_u32(b, e, 0xFFFFFFFFu); });
        add(w + "ms even", [=](Bytes &b) { put_u16(b, e + 4, uint16_t(ms + 1)); });
        add(w + "ms = 0xFFFF", [=](Bytes &b) { put_u16(b, e + 4, 0xFFFF); });
        add(w + "md + 1", [=](Bytes &b) { put_u16(b, e + 6, uint16_t(md + 1)); });
        add(w + "md = 0xFFFF", [=](Bytes &b) { put_u16(b, e + 6, 0xFFFF); });
        if (ms)
            add(w + "ms = 0 with md > 0", [=](Bytes &b) { put_u16(b, e + 4, 0); });
    }
    for (uint64_t c : {uint64_t(0), ncoef / 2, ncoef - 1}) {
        const std::string w = "COEF[" + std::to_string(c) + "] ";
        if (f16) {
            const size_t at = coef.offset + 2 * c;
            add(w + "f16 +Inf", [=](Bytes &b) { put_u16(b, at, 0x7C00); });
            add(w + "f16 NaN", [=](Bytes &b) { put_u16(b, at, 0x7E01); });
            add(w + "f16 -Inf", [=](Bytes &b) { put_u16(b, at, 0xFC00); });
        } else {
            const size_t at = coef.offset + 4 * c;
            add(w + "NaN", [=](Bytes &b) { put_f32(b, at, std::nanf("")); });
            add(w + "-Inf", [=](Bytes &b) {
                put_f32(b, at, -std::numeric_limits<float>::infinity());
            });
            add(w + "1e30", [=](Bytes &b) { put_f32(b, at, 1e30f); });
        }
    }
    add("META invalid UTF-8", [=](Bytes &b) { b[meta.offset + 1] = 0xFF; });
    add("META not an object", [=](Bytes &b) { b[meta.offset] = 'x'; });
    add("META unterminated", [=](Bytes &b) { b[meta.offset + meta.size - 1] = ' '; });
    if (has_samp) {
        const Section &samp = section(secs, "SAMP");
        add("SAMP marginal changed", [=](Bytes &b) {
            put_f32(b, samp.offset + 4 * 10, 123.0f);
        });
        add("SAMP CDF changed", [=](Bytes &b) {
            b[samp.offset + samp.size - 3] ^= 0x40;
        });
    }
    return out;
}

void hostile_fbsdf(int channels, bool aniso, const std::string &stem) {
    std::vector<Hostile> corpus;
    long long valid_peak = 0;
    int k = 0;
    for (fbsdf::Precision prec : {fbsdf::Precision::f32, fbsdf::Precision::f16})
        for (bool samp : {false, true}) {
            const Bytes base = valid_fbsdf(channels, aniso, prec, samp,
                                           stem + "_base" + std::to_string(k++) + ".fbsdf");
            valid_peak = std::max(valid_peak,
                                  valid_load_peak(base, out_dir() + "/" + stem + "_ok.fbsdf"));
            auto part = hostile_fbsdf_corpus(base);
            corpus.insert(corpus.end(), part.begin(), part.end());
        }
    REQUIRE(corpus.size() >= 200);
    check_corpus(corpus, stem, valid_peak);
}

}  // namespace

TEST_CASE("hostile .fbsdf files are rejected with a clear error", "[hostile][fbsdf]") {
    hostile_fbsdf(1, false, "hostile_fbsdf_iso");
    hostile_fbsdf(3, true, "hostile_fbsdf_aniso");
}

TEST_CASE(".fbsdf loads allocate at most about 1.5 times the file size", "[hostile][memory]") {
    if (!PeakMeter::enabled) {
        WARN("allocation peak not measured: the counting operator new is off under ASan");
        return;
    }
    struct Case {
        const char *label;
        int n_half, channels, K, md;
        bool sparse;
        fbsdf::Precision prec;
    };
    // (24 nodes for the anisotropic table: see the SCATFUN test above.)
    const Case cases[] = {
        {"fbsdf iso RGB 58 x 170 f32", 29, 3, 0, 170, false, fbsdf::Precision::f32},
        {"fbsdf iso RGB 58 x 170 f16", 29, 3, 0, 170, false, fbsdf::Precision::f16},
        {"fbsdf iso Y 114 x 92 sparse f32", 57, 1, 0, 92, true, fbsdf::Precision::f32},
        {"fbsdf iso Y 114 x 92 sparse f16", 57, 1, 0, 92, true, fbsdf::Precision::f16},
        {"fbsdf aniso RGB 24, 9 x 172 f16", 12, 3, 4, 172, false, fbsdf::Precision::f16},
        {"fbsdf iso Y 200 x 4 f16", 100, 1, 0, 4, false, fbsdf::Precision::f16},
        {"fbsdf aniso Y 100, 5 x 2 sparse f16", 50, 1, 2, 2, true, fbsdf::Precision::f16},
    };
    // The last two have a few orders per pair. A table holds the marginal
    // and its CDF ((K + 1) floats each) per slot; SCATFUN files store them
    // too, an .fbsdf file without SAMP (these) stores only the pairs and
    // coefficients, so the bound allows for those tables.
    for (const Case &c : cases) {
        const std::string path = out_dir() + "/load_peak.fbsdf";
        fbsdf::FbsdfOptions opt;
        opt.precision = c.prec;
        const fbsdf::Table t =
            fbsdf::Table::from_data(sized_table(c.n_half, c.channels, c.K, c.md, c.sparse));
        fbsdf::save_fbsdf(t, path, opt);
        // Kept as binary16 (the default): bounded by the file's own size.
        report_load_peak(c.label, path, 0, true);
        if (c.prec == fbsdf::Precision::f16) {
            // Widened to float: bounded by the size of the f32 file.
            fbsdf::FbsdfOptions f32 = opt;
            f32.precision = fbsdf::Precision::f32;
            const std::string p32 = out_dir() + "/load_peak_f32.fbsdf";
            fbsdf::save_fbsdf(t, p32, f32);
            const double float_size = double(read_file(p32).size());
            std::remove(p32.c_str());
            report_load_peak(std::string(c.label) + " widened", path, float_size, true);
            // With SAMP the file holds the sampling tables: no allowance.
            fbsdf::FbsdfOptions samp = opt;
            samp.sampling_tables = true;
            fbsdf::save_fbsdf(t, path, samp);
            report_load_peak(std::string(c.label) + " SAMP", path);
        }
    }
    // The reference files as .fbsdf (no SAMP either).
    const std::string shared = FBSDF_SHARED_DATA_DIR;
    for (const char *f : {"roughgold_alpha_0.2", "coated_gold", "rough_dielectric",
                          "aniso_gold_rgb_a0.2_0.4"}) {
        const std::string source = shared + "/" + f + ".bsdf";
        if (!std::ifstream(source).good()) {
            WARN("shared data absent, not measured: " << source);
            continue;
        }
        const fbsdf::Table t = fbsdf::Table::load(source);
        for (fbsdf::Precision prec : {fbsdf::Precision::f32, fbsdf::Precision::f16}) {
            const std::string path = out_dir() + "/load_peak_ref.fbsdf";
            fbsdf::FbsdfOptions opt;
            opt.precision = prec;
            fbsdf::save_fbsdf(t, path, opt);
            report_load_peak(std::string(f) + ".fbsdf " + fbsdf::precision_name(prec), path, 0,
                             true);
        }
    }
}

}  // namespace test_hostile_files

namespace test_hostile_files {
namespace {

// A GRID section (docs/format.md section 5.7) broken in every field and
// array, checksums rewritten: a load must fail with a clear error, or (where
// the edit makes the grid another build's or another table's) build the
// grid the file without GRID gets; never take a broken one.
std::vector<Hostile> hostile_grid_corpus(const Bytes &good) {
    std::vector<Hostile> out;
    const std::vector<Section> secs = fbsdf_sections(good);
    const Section &g = section(secs, "GRID");
    auto add = [&](const std::string &what, const std::function<void(Bytes &)> &edit) {
        Bytes b = good;
        edit(b);
        fix_crcs(b);
        out.push_back({what, b});
    };
    const size_t h = g.offset;
    const uint32_t comps = get_u32(good, h + 16), nb = get_u32(good, h + 20);
    const uint64_t bins = get_u64(good, h + 24);
    const size_t marg = h + 104, lbits = marg + 4 * size_t(comps) * (nb + 1);
    const size_t pad = lbits + size_t(comps) * nb, cdf = (pad - h + 1) / 2 * 2 + h;
    for (size_t at : {size_t(0), size_t(4), size_t(8), size_t(12), size_t(16), size_t(20),
                      size_t(100)})
        for (uint32_t v : {get_u32(good, h + at) + 1, 0xFFFFFFFFu})
            add("GRID header word " + std::to_string(at) + " = " + std::to_string(v),
                [=](Bytes &b) { put_u32(b, h + at, v); });
    for (uint64_t v : {bins - 1, bins + 1, uint64_t(1) << 40, ~uint64_t(0)})
        add("GRID bins = " + std::to_string(v), [=](Bytes &b) { put_u64(b, h + 24, v); });
    for (size_t at : {size_t(32), size_t(40), size_t(80), size_t(96)})
        add("GRID header byte " + std::to_string(at) + " flipped",
            [=](Bytes &b) { b[h + at] ^= 0x20; });
    add("GRID section 2 bytes short", [=](Bytes &b) { put_u64(b, g.entry + 16, g.size - 2); });
    add("GRID section of its header only",
        [=](Bytes &b) { put_u64(b, g.entry + 16, 104); });
    add("GRID section shorter than its header",
        [=](Bytes &b) { put_u64(b, g.entry + 16, 50); });
    // The arrays of the first component with density, and of one without.
    int ok = -1, empty = -1;
    for (uint32_t c = 0; c < comps; ++c) {
        const float last = fbsdf::detail::get_f32(&good[marg + 4 * (size_t(c) * (nb + 1) + nb)]);
        if (last == 1.0f && ok < 0)
            ok = int(c);
        if (last != 1.0f && empty < 0)
            empty = int(c);
    }
    REQUIRE(ok >= 0);
    const size_t m = marg + 4 * size_t(ok) * (nb + 1);
    add("marginal starts at 0.25", [=](Bytes &b) { put_f32(b, m, 0.25f); });
    add("marginal ends at 0.5", [=](Bytes &b) { put_f32(b, m + 4 * nb, 0.5f); });
    add("marginal NaN", [=](Bytes &b) { put_f32(b, m + 4, std::nanf("")); });
    add("marginal 2", [=](Bytes &b) { put_f32(b, m + 4 * (nb / 2), 2.0f); });
    add("marginal decreasing", [=](Bytes &b) {
        put_f32(b, m + 4, 1.0f);
        put_f32(b, m + 8, 0.5f);
    });
    if (empty >= 0) {
        const size_t e = marg + 4 * size_t(empty) * (nb + 1);
        add("mass in a component without density", [=](Bytes &b) { put_f32(b, e + 4, 0.5f); });
        add("a row in a component without density",
            [=](Bytes &b) { b[lbits + size_t(empty) * nb] = 1; });
    }
    // Its first bin of mass, its row and that row's units.
    uint32_t jb = 0;
    while (jb < nb && !(fbsdf::detail::get_f32(&good[m + 4 * (jb + 1)]) >
                        fbsdf::detail::get_f32(&good[m + 4 * jb])))
        ++jb;
    REQUIRE(jb < nb);
    const size_t cell = size_t(ok) * nb + jb;
    size_t row = 0;
    for (size_t k = 0; k < cell; ++k)
        row += good[lbits + k] ? size_t(1) << good[lbits + k] : 0;
    const int lb = good[lbits + cell];
    REQUIRE(lb >= 1);
    add("log2 B 0 where the bin has mass", [=](Bytes &b) { b[lbits + cell] = 0; });
    for (uint8_t v : {uint8_t(lb + 1), uint8_t(12), uint8_t(15), uint8_t(255)})
        add("log2 B " + std::to_string(v), [=](Bytes &b) { b[lbits + cell] = v; });
    const size_t r = cdf + 2 * row;
    add("row starts at 1 unit", [=](Bytes &b) { put_u16(b, r, 1); });
    add("row decreasing", [=](Bytes &b) {
        put_u16(b, r + 2, 40000);
        if (lb > 1)
            put_u16(b, r + 4, 30000);
        else
            put_u16(b, r, 40001);
    });
    if (cdf > pad)
        add("padding after the row sizes", [=](Bytes &b) { b[pad] = 1; });
    add("last row unit past the section", [=](Bytes &b) {
        put_u64(b, h + 24, bins + 2);
        put_u64(b, g.entry + 16, g.size + 4);
    });
    return out;
}

}  // namespace

TEST_CASE("hostile GRID sections are rejected with a clear error or rebuilt",
          "[hostile][fbsdf][grid]") {
    size_t rejected = 0, rebuilt = 0;
    for (bool aniso : {false, true}) {
        const fbsdf::Table t = fbsdf::Table::from_data(small_table(1, aniso));
        fbsdf::FbsdfOptions opt;
        opt.sampling_grid = true;
        const std::vector<unsigned char> enc = fbsdf::encode_fbsdf(t, opt);
        const Bytes good(enc.begin(), enc.end());
        // The reference: the same file with GRID under an unknown tag.
        Bytes skipped = good;
        std::memcpy(&skipped[section(fbsdf_sections(good), "GRID").entry], "XGRD", 4);
        fix_crcs(skipped);
        const std::string ref_path = out_dir() + "/hostile_grid_ref.fbsdf";
        write_file(ref_path, skipped);
        const fbsdf::Table ref = fbsdf::Table::load(ref_path);
        REQUIRE(!ref.sampling_grid_stored());
        const std::vector<Hostile> corpus = hostile_grid_corpus(good);
        REQUIRE(corpus.size() >= 30);
        for (size_t k = 0; k < corpus.size(); ++k) {
            const Hostile &hf = corpus[k];
            const std::string path = out_dir() + "/hostile_grid_" + std::to_string(k) + ".fbsdf";
            write_file(path, hf.bytes);
            INFO("file " << path << ": " << hf.what);
            std::string msg;
            try {
                const fbsdf::Table x = fbsdf::Table::load(path);
                REQUIRE(!x.sampling_grid_stored());
                REQUIRE(fbsdf_test::same_grid(fbsdf::detail::table_state(x).grid(),
                                              fbsdf::detail::table_state(ref).grid()));
                ++rebuilt;
            } catch (const fbsdf::Error &e) {
                msg = e.what();
                INFO("message: " << msg);
                REQUIRE(msg.rfind(path + ": ", 0) == 0);
                CHECK(msg.find(": ", path.size() + 2) != std::string::npos);
                ++rejected;
            }
            std::remove(path.c_str());
        }
    }
    std::printf("hostile GRID: %zu rejected, %zu rebuilt\n", rejected, rebuilt);
    CHECK(rejected > 40);
    CHECK(rebuilt >= 4);
}

}  // namespace test_hostile_files
