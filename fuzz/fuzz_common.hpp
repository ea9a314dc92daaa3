#pragma once

// Shared by the libFuzzer targets: hand the input to a reader through a file
// (the readers take paths), and check that whatever loads answers every query
// with finite, non-negative values; a violation aborts, which libFuzzer
// reports as a crash with the input that caused it.

#include <fourierbsdf/fourierbsdf.hpp>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include <unistd.h>

namespace fbsdf_fuzz {

struct Dir {
    double x, y, z;
};

// One scratch file per process (libFuzzer -jobs / -fork run several).
inline const std::string &scratch_path(const char *ext) {
    static const std::string path = [&] {
        const char *tmp = std::getenv("TMPDIR");
        std::string dir = tmp && *tmp ? tmp : (access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp");
        return dir + "/fbsdf_fuzz_" + std::to_string(long(getpid())) + ext;
    }();
    return path;
}

inline void write_input(const std::string &path, const uint8_t *data, size_t size) {
    FILE *f = std::fopen(path.c_str(), "wb");
    if (!f)
        std::abort();
    if (size && std::fwrite(data, 1, size, f) != size)
        std::abort();
    std::fclose(f);
}

[[noreturn]] inline void fail(const char *what, double value) {
    std::fprintf(stderr, "fbsdf fuzz: %s = %g\n", what, value);
    std::abort();
}

template <typename T>
inline void check_value(const char *what, T v) {
    if (!std::isfinite(double(v)) || v < T(0))
        fail(what, double(v));
}

// Queries on directions that stress the edges (grazing, poles, exact nodes,
// the doubled zero) plus a few taken from the input bytes.
template <typename T>
inline void exercise(const fbsdf::Table &table, const uint8_t *data, size_t size) {
    fbsdf::BSDF<T> bsdf(table);
    const int n = table.node_count();
    double mus[12] = {1.0, -1.0, 0.0, 1e-4, -1e-4, 0.5, -0.3, 0, 0, 0, 0, 0};
    int nm = 7;
    for (int k : {0, 1, n / 2, n - 2, n - 1})
        mus[nm++] = double(table.nodes()[k]);
    uint64_t h = 1469598103934665603ull;
    for (size_t k = 0; k < size; k += 97)
        h = (h ^ data[k]) * 1099511628211ull;
    auto next = [&] {
        h ^= h >> 33;
        h *= 0xff51afd7ed558ccdull;
        h ^= h >> 33;
        return double(h >> 11) * (1.0 / 9007199254740992.0);
    };
    auto dir = [](double mu, double phi) {
        double s = std::sqrt(std::fmax(0.0, 1.0 - mu * mu));
        return Dir{s * std::cos(phi), s * std::sin(phi), mu};
    };
    for (int a = 0; a < nm; ++a) {
        const Dir wi = dir(mus[a], 6.283185307179586 * next());
        for (int b = 0; b < nm; b += 3) {
            const Dir wo = dir(mus[b], 6.283185307179586 * next());
            const fbsdf::Spectrum<T> v = bsdf.eval(wi, wo);
            for (int c = 0; c < 3; ++c)
                check_value("eval", v[c]);
            check_value("pdf", bsdf.pdf(wi, wo));
            const fbsdf::EvalPdf<T> ep = bsdf.eval_pdf(wi, wo);
            check_value("eval_pdf.pdf", ep.pdf);
        }
        for (int k = 0; k < 3; ++k) {
            const fbsdf::BSDFSample<T, Dir> s = bsdf.sample(wi, T(next()), T(next()));
            if (!s.valid)
                continue;
            check_value("sample.pdf", s.pdf);
            if (!(s.pdf > T(0)))
                fail("valid sample with pdf", double(s.pdf));
            for (int c = 0; c < 3; ++c)
                check_value("sample.weight", s.weight[c]);
            const double len = s.wo.x * s.wo.x + s.wo.y * s.wo.y + s.wo.z * s.wo.z;
            if (!(std::fabs(len - 1.0) < 1e-3))
                fail("|sample.wo|^2", len);
        }
    }
}

}  // namespace fbsdf_fuzz
