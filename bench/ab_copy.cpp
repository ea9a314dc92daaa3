// One copy of the library for fbsdf_ab (fbsdf_ab.cpp), compiled twice:
// -DFBSDF_AB_COPY=a and =b, each against its own include folder (two
// revisions of include/, or the same one), with the namespace renamed so
// that both copies live in one program and are timed side by side.

#ifndef FBSDF_AB_COPY
#error "compile with -DFBSDF_AB_COPY=a or b"
#endif
#define FBSDF_AB_PASTE2(x, y) x##y
#define FBSDF_AB_PASTE(x, y) FBSDF_AB_PASTE2(x, y)
#define fbsdf FBSDF_AB_PASTE(fbsdf_ab_, FBSDF_AB_COPY)

#include <cstdint>
#include <cstring>
#include <exception>
#include <utility>

#include <fourierbsdf/fourierbsdf.hpp>

#include "ab_copy.hpp"

namespace {

template <typename T>
struct Dir {
    T x, y, z;
};

struct Loaded {
    fbsdf::Table table;
    fbsdf::SamplingGrid grid;  // empty without --grid: the table's own grid
    fbsdf::BSDF<float> f;
    fbsdf::BSDF<double> d;
    Loaded(fbsdf::Table t, int density)
        : table(std::move(t)),
          grid(density == fbsdf_ab::kSamplingGrid ? fbsdf::SamplingGrid(table)
                                                  : fbsdf::SamplingGrid()),
          f(make<float>(density)), d(make<double>(density)) {}
    template <typename T>
    fbsdf::BSDF<T> make(int density) const {
#ifdef FBSDF_AB_OLD_API
        // Headers from before fbsdf::Density (scripts/bench-ab.sh defines
        // this for them): BSDF(table) was the Fourier density, the grid
        // sampler opt-in.
        return density == fbsdf_ab::kSamplingGrid ? fbsdf::BSDF<T>(table, grid)
                                                  : fbsdf::BSDF<T>(table);
#else
        return density == fbsdf_ab::kFourier ? fbsdf::BSDF<T>(table, fbsdf::Density::fourier)
                                             : fbsdf::BSDF<T>(table, grid);
#endif
    }
};

// Sum of every output (the timed loop: nothing is optimized away), or with
// hash set, an FNV-1a hash of their bits (the check that both copies agree).
template <typename T>
double run(const fbsdf::BSDF<T> &b, int call, const T *q, size_t n, uint64_t *hash) {
    double sum = 0;
    uint64_t h = 1469598103934665603ull;
    auto add = [&](T v) {
        sum += double(v);
        if (hash) {
            unsigned char bytes[sizeof(T)];
            std::memcpy(bytes, &v, sizeof v);
            for (unsigned char c : bytes)
                h = (h ^ c) * 1099511628211ull;
        }
    };
    for (size_t i = 0; i < n; ++i) {
        const T *x = q + 8 * i;
        const Dir<T> wi{x[0], x[1], x[2]}, wo{x[3], x[4], x[5]};
        if (call == fbsdf_ab::kEval) {
            const auto v = b.eval(wi, wo);
            add(v.v[0]), add(v.v[1]), add(v.v[2]);
        } else if (call == fbsdf_ab::kPdf) {
            add(b.pdf(wi, wo));
        } else if (call == fbsdf_ab::kEvalPdf) {
            const auto v = b.eval_pdf(wi, wo);
            add(v.value.v[0]), add(v.value.v[1]), add(v.value.v[2]), add(v.pdf);
        } else {
            const auto s = b.sample(wi, x[6], x[7]);
            add(s.wo.x), add(s.wo.y), add(s.wo.z), add(s.pdf);
            add(s.weight.v[0]), add(s.weight.v[1]), add(s.weight.v[2]);
        }
    }
    if (hash)
        *hash = h;
    return sum;
}

void *load(const char *path, int density, char *err, size_t err_size) {
    try {
        return new Loaded(fbsdf::Table::load(path), density);
    } catch (const std::exception &e) {
        std::strncpy(err, e.what(), err_size - 1);
        err[err_size - 1] = 0;
        return nullptr;
    }
}

double run_f(const void *p, int call, const float *q, size_t n, uint64_t *hash) {
    return run(static_cast<const Loaded *>(p)->f, call, q, n, hash);
}
double run_d(const void *p, int call, const double *q, size_t n, uint64_t *hash) {
    return run(static_cast<const Loaded *>(p)->d, call, q, n, hash);
}
void release(void *p) { delete static_cast<Loaded *>(p); }

}  // namespace

extern "C" const fbsdf_ab::Copy *FBSDF_AB_PASTE(fbsdf_ab_copy_, FBSDF_AB_COPY)() {
    static const fbsdf_ab::Copy copy{load, run_f, run_d, release};
    return &copy;
}
