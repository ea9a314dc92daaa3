#pragma once

// What the ringing build leaves in a table for sample() and pdf()
// (docs/sampling.md): per node pair an envelope of its series over bins of
// phi_d, per spline cell a bit saying its blended series is proved
// non-negative (azimuth), per mu_i segment a bit for its marginal (zenith),
// and a floor for the marginal's cells that are not.
// The proofs are in bounds.hpp, series_minimum.hpp and prover.hpp; the
// build that runs them over a table in build.hpp.

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "../fp_contract.hpp"

FBSDF_NO_CONTRACT_BEGIN
namespace fbsdf {

// Envelope bins per pi of phi_d: an isotropic series is even, so its
// envelope covers [0, pi]; an anisotropic one covers [0, 2 pi) with twice as
// many bins.
constexpr int kEnvelopeBinsPerPi = 16;
// Envelope bytes allowed per byte of coefficients (a loaded table stays
// near its file's size).
constexpr double kEnvelopeBudget = 0.35;
// Envelope bytes per byte of coefficients up to which a table's load keeps
// every pair's envelopes while it proves the cells (build_ringing_data).
constexpr double kStoredEnvelopeShare = 0.15;

// One pair's envelope as the queries read it: bins >> shift minima and
// maxima, code q standing for q |q| scale (rounded outwards, so the decoded
// values still bound the series: a square-root companding keeps the small
// values of a lobe's tail, where the floor is decided, to 1 / 127^2 of the
// pair's largest bound). Common bin b is the pair's bin b >> shift.
struct EnvelopeView {
    float scale = 0;
    int shift = 0;
    const int8_t *lo = nullptr, *hi = nullptr;
};

// A bit per spline cell (a byte per cell weighed as much as the
// coefficients of a table of a few orders): cell (ki, ko) of
// mu_i segment ki and mu_o segment ko is bit ki * cols + ko.
struct CellBits {
    std::vector<uint64_t> words;
    size_t count = 0, cols = 0;
    void assign(size_t rows, size_t columns) {
        count = rows * columns;
        cols = columns;
        words.assign((count + 63) / 64, 0);
    }
    bool operator[](size_t k) const noexcept { return (words[k >> 6] >> (k & 63)) & 1u; }
    bool cell(int ki, int ko) const noexcept { return (*this)[index(ki, ko)]; }
    void set(int ki, int ko, bool v) noexcept {
        const size_t k = index(ki, ko);
        const uint64_t m = uint64_t(1) << (k & 63);
        words[k >> 6] = v ? words[k >> 6] | m : words[k >> 6] & ~m;
    }
    size_t index(int ki, int ko) const noexcept { return size_t(ki) * cols + size_t(ko); }
    size_t size() const noexcept { return count; }
    size_t bytes() const noexcept { return words.size() * sizeof(uint64_t); }
    bool operator==(const CellBits &o) const noexcept {
        return count == o.count && cols == o.cols && words == o.words;
    }
};

struct RingingData {
    static constexpr uint16_t kNoEnvelope = 0xffff;
    static constexpr int kHeader = 5;  // scale (float), shift
    static constexpr size_t kGroup = 64;  // pairs per entry of env_base

    int bins = 0;                       // common envelope bins over [0, pi] or [0, 2 pi)
    bool symmetric = true;              // bins cover [0, pi] (even series)
    // Per pair slot k (TableState::slot): its envelope block starts at
    // env_base[k / kGroup] + env_at[k] in env (kNoEnvelope: none, for an
    // empty pair or one that no query reads, see build_ringing_data; all
    // three are empty where no query reads any). A block is the scale, the shift,
    // then the codes of the minima and of the maxima. A pair gets fewer bins
    // than `bins` where its highest harmonic is low (a coarse bin loses
    // little on a slow series), a byte per bound instead of a float, and two
    // bytes of offset: the envelopes must not make a table far larger than
    // its file.
    std::vector<uint16_t> env_at;
    std::vector<uint32_t> env_base;
    std::vector<int8_t> env;
    CellBits azimuth_ok;     // per cell (ki, ko): h >= 0 proved
    CellBits marginal_ok;    // per cell: marginal >= 0 proved
    std::vector<uint8_t> marginal_row_ok;  // per mu_i segment: every cell proved
    bool all_marginal_ok = true;
    // The cells of marginal_ok == 0, row by row: row ki's are the ko in
    // unproved_ko[unproved_at[ki] .. unproved_at[ki + 1]), ascending. The
    // incident normaliser and the zenith search visit only these (a scan of
    // the row's bytes cost every query O(n)).
    std::vector<uint32_t> unproved_at;
    std::vector<uint16_t> unproved_ko;
    // Per unproved cell (parallel to unproved_ko) its zenith floor
    // f >= max(0, -g) over the whole cell, every phi_i (g in the units of the
    // marginal table, g(mu_o) / 2 pi): the sampler's zenith density is g + f
    // there (docs/sampling.md, "The density"). Per row ki, from
    // unproved_cum[unproved_at[ki] + ki] on, the floors' mass
    // f (x_{ko+1} - x_ko) summed over the row's unproved cells before each
    // (one entry more than the row has cells: the last is the row's total).
    std::vector<float> unproved_floor;
    std::vector<float> unproved_cum;
    // Row ki's unproved cells' floors (parallel to unproved(ki)).
    const float *floors(int ki) const noexcept {
        return unproved_floor.data() + unproved_at[size_t(ki)];
    }
    // Row ki's floor masses before each unproved cell, and after the last.
    const float *floor_cum(int ki) const noexcept {
        return unproved_cum.data() + unproved_at[size_t(ki)] + size_t(ki);
    }
    float row_floor_mass(int ki) const noexcept {
        return unproved_cum[unproved_at[size_t(ki) + 1] + size_t(ki)];
    }
    // Row ki's unproved cells as [first, last).
    void unproved(int ki, const uint16_t *&first, const uint16_t *&last) const noexcept {
        first = unproved_ko.data() + unproved_at[size_t(ki)];
        last = unproved_ko.data() + unproved_at[size_t(ki) + 1];
    }
    // The zenith floor of cell (ki, ko): 0 where its marginal is proved.
    float zenith_floor(int ki, int ko) const noexcept {
        if (marginal_ok.cell(ki, ko))
            return 0.0f;
        const uint16_t *first, *last;
        unproved(ki, first, last);
        // Ascending ko: halve to the cell (a row holds few).
        const uint16_t *lo = first;
        size_t len = size_t(last - first);
        while (len > 0) {
            const size_t half = len / 2;
            if (lo[half] < ko) {
                lo += half + 1;
                len -= half + 1;
            } else {
                len = half;
            }
        }
        return lo != last && *lo == ko ? floors(ki)[lo - first] : 0.0f;
    }

    // False for a pair without an envelope (it contributes nothing; env_at
    // is empty where no query reads one).
    bool envelope(size_t pair_index, EnvelopeView &v) const noexcept {
        if (pair_index >= env_at.size())
            return false;
        const uint16_t at = env_at[pair_index];
        if (at == kNoEnvelope)
            return false;
        const int8_t *b = env.data() + env_base[pair_index / kGroup] + at;
        std::memcpy(&v.scale, b, sizeof(float));
        v.shift = b[4];
        v.lo = b + kHeader;
        v.hi = v.lo + (bins >> v.shift);
        return true;
    }
    // Code q stands for square(q) x scale.
    static constexpr int square(int q) noexcept { return q * (q < 0 ? -q : q); }
    static double decode(int q) noexcept { return double(square(q)); }
    // Decoded bounds of common bin `bin` (zero for a pair without an
    // envelope), in double as the load-time proofs use them.
    void envelope_bounds(size_t pair_index, int bin, double &lo, double &hi) const noexcept {
        lo = hi = 0;
        if (pair_index < env_at.size() && env_at[pair_index] != kNoEnvelope)
            block_bounds(env.data() + env_base[pair_index / kGroup] + env_at[pair_index], bins,
                         bin, lo, hi);
    }
    // The same from block b.
    static void block_bounds(const int8_t *b, int bins, int bin, double &lo, double &hi) noexcept {
        float scale;
        std::memcpy(&scale, b, sizeof(float));
        const int shift = b[4];
        lo = decode(b[kHeader + (bin >> shift)]) * double(scale);
        hi = decode(b[kHeader + (bins >> shift) + (bin >> shift)]) * double(scale);
    }
    // Bytes of a block of pb bins.
    static constexpr size_t block_bytes(int pb) noexcept { return kHeader + 2 * size_t(pb); }
    size_t memory_bytes() const noexcept {
        return env_at.size() * sizeof(uint16_t) + env_base.size() * sizeof(uint32_t) +
               env.size() + azimuth_ok.bytes() + marginal_ok.bytes() + marginal_row_ok.size() +
               unproved_at.size() * sizeof(uint32_t) + unproved_ko.size() * sizeof(uint16_t) +
               (unproved_floor.size() + unproved_cum.size()) * sizeof(float);
    }
};
// A group's blocks must stay within reach of 16-bit offsets.
static_assert(RingingData::kGroup * (RingingData::kHeader + 2 * 2 * kEnvelopeBinsPerPi) <
                  RingingData::kNoEnvelope,
              "envelope offsets overflow 16 bits");

}  // namespace fbsdf
FBSDF_NO_CONTRACT_END
