// The queries give the same bits whatever the flags the library is compiled
// with (docs/api.md): this file, built once with the default flags and once
// with -mavx2 -mfma (where the compiler may fuse multiply-adds outside
// FBSDF_NO_CONTRACT regions), prints one hash of many query results; the
// two builds must print the same. A Clang build with FMA differed until
// fp_contract.hpp wrapped the helpers the queries inline and the loads.
//
//   query_bits                 print the hash
//   query_bits --compare PROG  run PROG (the other build), compare its hash
//                              with ours: 0 equal, 1 different, 77 (skip)
//                              where this CPU has no AVX2 + FMA
// No Catch2: two small executables that compile quickly.

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>

#include <cmath>
#include <functional>
#include <map>
#include <utility>
#include <vector>

#include <fourierbsdf/fourierbsdf.hpp>

// The tables and the inputs too are computed without contraction, or they
// could differ between the builds (the headers above are included already).
FBSDF_NO_CONTRACT_BEGIN
#include "../support/test_tables.hpp"

namespace {

struct Dir {
    double x = 0, y = 0, z = 0;
};

struct Hash {
    uint64_t h = 1469598103934665603ull;  // FNV-1a over the bytes
    template <typename T>
    void add(const T &v) {
        unsigned char b[sizeof(T)];
        std::memcpy(b, &v, sizeof(T));
        for (unsigned char c : b)
            h = (h ^ c) * 1099511628211ull;
    }
};

template <typename T>
void queries(const fbsdf::BSDF<T> &b, uint64_t seed, int count, Hash &h) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> U(0, 1);
    auto dir = [&] {
        const double z = 2 * U(rng) - 1, r = std::sqrt(std::max(0.0, 1 - z * z)),
                     p = 2 * fbsdf::kPi * U(rng);
        return Dir{r * std::cos(p), r * std::sin(p), z};
    };
    for (int k = 0; k < count; ++k) {
        const Dir wi = dir(), wo = dir();
        const fbsdf::Spectrum<T> e = b.eval(wi, wo);
        h.add(e.v);
        h.add(b.pdf(wi, wo));
        const fbsdf::EvalPdf<T> ep = b.eval_pdf(wi, wo);
        h.add(ep.value.v);
        h.add(ep.pdf);
        const auto s = b.sample(wi, T(U(rng)), T(U(rng)));
        h.add(s.valid);
        h.add(s.pdf);
        h.add(s.weight.v);
        h.add(s.wo.x);
        h.add(s.wo.y);
        h.add(s.wo.z);
    }
}

uint64_t query_hash() {
    using namespace fbsdf_test;
    Hash h;
    const LobeTable tables[] = {iso_reflection_table(3), aniso_reflection_table(3),
                                transmissive_table(1), ringing_table(false, true, 1)};
    uint64_t seed = 1;
    for (const LobeTable &lt : tables) {
        const fbsdf::Table t = lt.table();
        const fbsdf::SamplingGrid grid(t);
        h.add(t.node_count());
        queries(fbsdf::BSDF<float>(t), seed++, 3000, h);
        queries(fbsdf::BSDF<double>(t), seed++, 3000, h);
        queries(fbsdf::BSDF<float>(t, grid), seed++, 1000, h);
    }
    return h.h;
}

bool cpu_runs_fma_build() {
#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
    return false;
#endif
}

}  // namespace
FBSDF_NO_CONTRACT_END

int main(int argc, char **argv) {
    if (argc == 3 && std::string(argv[1]) == "--compare") {
        if (!cpu_runs_fma_build()) {
            std::printf("query_bits: this CPU does not run the AVX2 + FMA build: skipped\n");
            return 77;
        }
        std::FILE *p = popen((std::string("\"") + argv[2] + "\"").c_str(), "r");
        char line[64] = {0};
        const bool read = p && std::fgets(line, sizeof line, p) != nullptr;
        const int rc = p ? pclose(p) : -1;
        char ours[64];
        std::snprintf(ours, sizeof ours, "%016llx\n", (unsigned long long)query_hash());
        std::printf("query_bits: this build %s          %s: %s", ours, argv[2],
                    read ? line : "(no output)\n");
        return read && rc == 0 && std::strcmp(line, ours) == 0 ? 0 : 1;
    }
    std::printf("%016llx\n", (unsigned long long)query_hash());
    return 0;
}
