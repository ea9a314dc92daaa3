// Hostile files (issue 6): a corpus of malformed SCATFUN v1 / v2 files made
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

// Counting global allocator: every operator new of this test executable
// records its size in a 16-byte header, so the live and peak byte counts are
// exact (whatever the library, the standard library or Catch2 allocate).
namespace {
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

namespace {

using Bytes = std::vector<unsigned char>;

std::string out_dir() { return FBSDF_TEST_OUTPUT_DIR; }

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
        if (L.version == 2) {
            const size_t ms_at = at + 4;
            set_u32(e + "ms", ms_at, 2u);
            set_u32(e + "ms", ms_at, get_u32(good, L.f_max_s()) + 2);
            set_u32(e + "ms", ms_at, 0xFFFFFFFFu);
            set_u32(e + "ms", ms_at, 0x55555555u);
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

// Loads every file of the corpus; each must throw fbsdf::Error naming the
// file and a field ("<path>: <field>: <message>"), and allocate at most
// 1.5 x its size plus a fixed allowance for stream buffers and messages.
void check_corpus(const std::vector<Hostile> &corpus, const std::string &stem) {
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
        CHECK(peak <= (long long)(1.5 * double(h.bytes.size())) + 65536);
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
    for (int channels : {1, 3}) {
        auto part = hostile_corpus(valid_file(channels, aniso, stem + "_base.bsdf"));
        corpus.insert(corpus.end(), part.begin(), part.end());
    }
    REQUIRE(corpus.size() >= 200);
    check_corpus(corpus, stem);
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

void report_load_peak(const std::string &label, const std::string &path) {
    const long long size = (long long)read_file(path).size();
    long long peak = 0, kept = 0;
    {
        PeakMeter meter;
        fbsdf::Table t = fbsdf::Table::load(path);
        peak = meter.peak();
        kept = (long long)t.memory_bytes();
    }
    std::printf("load peak %-34s file %10lld B, peak heap %10lld B (%.3f x), table keeps "
                "%10lld B\n",
                label.c_str(), size, peak, double(peak) / double(size), kept);
    CHECK(peak <= (long long)(1.5 * double(size)) + 65536);
}
}  // namespace

TEST_CASE("loading a file allocates at most about 1.5 times its size", "[hostile][memory]") {
    struct Case {
        const char *label;
        int n_half, channels, K, md;
        bool sparse;
    };
    const Case cases[] = {
        {"iso RGB 58 nodes x 170 orders", 29, 3, 0, 170, false},
        {"iso Y 114 nodes x 92, sparse", 57, 1, 0, 92, true},
        {"iso Y 200 nodes x 4 orders", 100, 1, 0, 4, false},
        {"aniso RGB 58 nodes, 9 x 172", 29, 3, 4, 172, false},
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
