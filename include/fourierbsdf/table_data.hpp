#pragma once

// TableData: a coefficient table as plain arrays, what the readers, the
// projector and the writers exchange and Table::from_data checks
// (docs/representation.md section 1, docs/format.md), and the limits of
// what the queries accept.

#include <cstdint>
#include <string>
#include <vector>

#include "detail/math/half.hpp"

namespace fbsdf {

// Limits of what the queries' stack buffers hold (see detail/query/): orders in
// phi_d up to kMaxOrderD, in phi_s up to kMaxOrderS (|s| <= K).
constexpr int kMaxOrderD = 4096;
constexpr int kMaxOrderS = 255;
// Largest coefficient magnitude accepted. A very specular BSDF peaks near
// 1 / (pi alpha^2) (about 3e5 at alpha 0.001); the bound keeps a blend of 16
// arrays summed over 511 x 4096 orders (< 1e23) far from float overflow.
constexpr float kMaxCoefficient = 1e15f;
static_assert(2 * kMaxOrderS + 1 <= 0xffff && kMaxOrderD <= 0xffff,
              "TableData::Pair holds the orders in 16 bits");

// A table as plain arrays, in the table convention of docs/api.md:
//   F(mu_i, phi_i, mu_o, phi_o) = sum_{s=-K..K} sum_{d=0..md-1} A[s,d] cos(s phi_s + d phi_d)
struct TableData {
    // 8 bytes: on tables of a few orders per pair the pair entries weigh as
    // much as the coefficients. The orders' limits (kMaxOrderS, kMaxOrderD)
    // fit 16 bits; the readers check a file's orders before they are
    // narrowed.
    struct Pair {
        uint32_t offset = 0;  // index into coeffs of channel 0, row s = -K, column 0
        uint16_t ms = 0;      // rows: 2K + 1 (odd), or 0 for an empty pair
        uint16_t md = 0;      // columns d = 0 .. md-1, or 0 for an empty pair
    };
    std::vector<float> nodes;    // ascending in [-1, 1]; only 0 may appear twice
    int channels = 1;            // 1 (Y) or 3 (Y, R, B)
    float eta = 1.0f;            // interior (z < 0) over exterior (z > 0) index
    float alpha[2] = {0.0f, 0.0f};  // informative roughness (SCATFUN header)
    std::vector<Pair> pairs;     // n * n, index i * n + o
    std::vector<float> coeffs;   // per pair: [channel][s + K][d]
    // The same coefficients as binary16 (half.hpp), for a table kept at the
    // precision of an f16 file: half the bytes, decoded by the
    // queries as they read them. At most one of the two vectors is non-empty.
    std::vector<uint16_t> coeffs_f16;
    std::string metadata;

    bool f16() const noexcept { return !coeffs_f16.empty(); }
    size_t coeff_count() const noexcept { return f16() ? coeffs_f16.size() : coeffs.size(); }
    size_t coeff_bytes() const noexcept {
        return coeffs.size() * sizeof(float) + coeffs_f16.size() * sizeof(uint16_t);
    }
    // Pair p's coefficients as floats: in place, or decoded into `scratch`
    // (for code that reads a pair at a time: builders, writers, tools).
    const float *pair_coeffs(const Pair &p, std::vector<float> &scratch) const {
        if (!f16())
            return coeffs.data() + p.offset;
        const size_t count = size_t(channels) * p.ms * p.md;
        scratch.resize(count);
        const uint16_t *h = coeffs_f16.data() + p.offset;
        for (size_t k = 0; k < count; ++k)
            scratch[k] = half_to_float(h[k]);
        return scratch.data();
    }
};

}  // namespace fbsdf
