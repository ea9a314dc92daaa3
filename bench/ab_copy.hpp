#pragma once

// What each copy of the library in fbsdf_ab exports (ab_copy.cpp): plain
// functions over opaque handles, no type of either copy.

#include <cstddef>
#include <cstdint>

namespace fbsdf_ab {

enum Call { kEval = 0, kPdf = 1, kEvalPdf = 2, kSample = 3 };
enum Density { kTableGrid = 0, kSamplingGrid = 1, kFourier = 2 };

struct Copy {
    // A loaded table and its float and double BSDFs: with the table's own
    // grid (kTableGrid, the default path), a SamplingGrid built at load
    // (kSamplingGrid) or the Fourier density (kFourier); nullptr and a
    // message in err on failure.
    void *(*load)(const char *path, int density, char *err, size_t err_size);
    // Runs one call over n queries of eight values (wi, wo, u1, u2); the sum
    // of the outputs, and their bit hash where hash is not null.
    double (*run_f)(const void *h, int call, const float *q, size_t n, uint64_t *hash);
    double (*run_d)(const void *h, int call, const double *q, size_t n, uint64_t *hash);
    void (*release)(void *h);
};

}  // namespace fbsdf_ab

extern "C" const fbsdf_ab::Copy *fbsdf_ab_copy_a();
extern "C" const fbsdf_ab::Copy *fbsdf_ab_copy_b();
