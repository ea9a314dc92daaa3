#pragma once

// BSDF<T>: the queries a renderer calls, eval, pdf, eval_pdf and sample
// (docs/representation.md sections 2-4; conventions in docs/api.md).
//
// BSDF<T> is a light view of a Table (which must outlive it) and of the
// sampling density it uses (the table's own grid, a SamplingGrid, or the
// Fourier density); T is the floating-point type of the queries (float
// or double). Every query is const, thread-safe, allocates nothing, calls no
// virtual function and no trig function per coefficient. Stack use per call
// stays below ~56 KiB for eval / pdf in double, ~36 KiB in float (12 KiB of
// it for a binary16 pair block widened to float; 4096 * sizeof(T) for the
// rows s of an anisotropic table) and ~(2 * (kMaxOrderD + kMaxOrderS) +
// 4096) * sizeof(T) more for sample (and 1.3 KiB in float, 2.5 KiB in
// double, for the unproved cells the Fourier density's sample keeps).
//
// The queries' code is detail::Kernels<T> (detail/query/kernels.inl and the
// files it includes; sample() is in detail/query/sample.inl), compiled here
// once for the build's own target and once more as an AVX2 copy that BSDF
// picks on a CPU that runs it (the end of this file's kernel section).
//
// Radiance across an interface: eval() returns the table's own value
// f * |wo.z|. For transmission, radiance flowing from the side of wo to the
// side of wi (a path traced from the camera, wi pointing back along the path)
// changes by (eta_wi_side / eta_wo_side)^2; multiply by radiance_scale(wi, wo)
// when the table stores the plain BSDF (importance transport needs no factor).
//
// The density of sample() and pdf() (docs/sampling.md). By default the
// table's sampling grid (sampling_grid.hpp): piecewise constant bins of
// F+ / rho+, a few table reads per pdf. With Density::fourier the two-step
// Fourier density: eval() is the clamped F+ = max(0, F). Truncated series
// and the negative outer Catmull-Rom weights make F and its marginal
// g(mu_o) dip below zero ("ringing"); then F / rho is not what a two-step
// sampler produces. Both queries therefore use
//   p = (1 - eps) * g+(mu_o) / rho+ * max(0, h + e)(phi_d) / Z(mu_o) + eps / (4 pi)
// g+ = max(0, g), rho+ its integral (exact per spline segment, cubic roots);
// h the azimuthal series, e >= max(0, -h) a piecewise-constant floor from
// per-pair envelopes, Z = 2 pi a_0 + integral of e; eps > 0 only on mu_i
// segments whose marginal is not proved non-negative (a uniform-sphere lobe
// that keeps every direction with F+ > 0 reachable). Per-cell certificates
// prove h >= 0 and g >= 0 in advance: there e = 0, eps = 0, rho+ = rho and
// p = F / rho, at the cost of the plain two-step sampler.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <limits>
#include <type_traits>

#include "detail/math/fourier.hpp"
#include "detail/math/root.hpp"
#include "detail/math/spline.hpp"
#include "detail/simd/simd.hpp"
#include "sampling_grid.hpp"
#include "table.hpp"

namespace fbsdf {

// Per channel value: R, G, B (a one-channel table repeats its value).
template <typename T>
struct Spectrum {
    T v[3] = {T(0), T(0), T(0)};
    T &operator[](int c) noexcept { return v[c]; }
    const T &operator[](int c) const noexcept { return v[c]; }
    bool is_black() const noexcept { return v[0] == T(0) && v[1] == T(0) && v[2] == T(0); }
};

// The density of sample() and pdf() (docs/sampling.md): the grid sampler's
// (the table's own grid, the default) or the two-step Fourier density.
enum class Density { grid, fourier };

template <typename T>
struct EvalPdf {
    Spectrum<T> value;  // f * |wo.z|
    T pdf = T(0);       // per unit solid angle
};

template <typename T, typename V>
struct BSDFSample {
    V wo{};                  // unit vector, pointing away from the surface
    T pdf = T(0);            // per unit solid angle, equal to pdf(wi, wo)
    Spectrum<T> weight;      // eval(wi, wo) / pdf
    bool valid = false;      // false: no direction (zero table, bad input)
    bool reflection = false; // wo on the side of wi
};

}  // namespace fbsdf

// The kernels for this translation unit's target, then their AVX2 copy: the
// same code (and the series kernels of detail/math/fourier_series.inl) with
// eight-float vectors (detail/simd/pack.inl at 32 bytes) and F16C inlined,
// and without FMA, whose contraction would change the rounding: both copies
// give the same values bit for bit (tests/dispatch/test_dispatch.cpp).
#define FBSDF_KERNELS_F16C_AT_RUN_TIME FBSDF_F16C_AT_RUN_TIME
FBSDF_NO_CONTRACT_BEGIN
namespace fbsdf {
#include "detail/query/kernels.inl"
}  // namespace fbsdf
FBSDF_NO_CONTRACT_END
#undef FBSDF_KERNELS_F16C_AT_RUN_TIME

#if FBSDF_DISPATCH_AVX2
// Every function of the copy compiled for AVX2 and F16C: GCC's target
// pragma, or Clang's equivalent, the target attribute on each function
// declared up to the pop.
#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx2,f16c"))), apply_to = function)
#else
#pragma GCC push_options
#pragma GCC target("avx2,f16c")
#endif
#define FBSDF_PACK_BYTES 32
#define FBSDF_PACK_F16C 1
#define FBSDF_PACK_AVX2 1
#define FBSDF_KERNELS_F16C_AT_RUN_TIME 0
// In a no-contraction region as the default copy (the target has no FMA
// anyway): GCC inlines the helpers of detail/math/spline.hpp, detail/table/,
// ..., compiled in such regions, only into callers with the same optimize
// options.
FBSDF_NO_CONTRACT_BEGIN
namespace fbsdf {
namespace avx2 {
namespace simd {
#include "detail/simd/pack.inl"
}  // namespace simd
#include "detail/math/fourier_series.inl"
namespace detail {
#include "detail/math/root.inl"
}  // namespace detail
#include "detail/query/kernels.inl"
}  // namespace avx2
}  // namespace fbsdf
FBSDF_NO_CONTRACT_END
#undef FBSDF_PACK_BYTES
#undef FBSDF_PACK_F16C
#undef FBSDF_PACK_AVX2
#undef FBSDF_KERNELS_F16C_AT_RUN_TIME
#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC pop_options
#endif
#endif

FBSDF_NO_CONTRACT_BEGIN
namespace fbsdf {

template <typename T>
class BSDF {
public:
    // An empty BSDF (a default-constructed Table's): every query gives
    // nothing. For arrays of materials filled later by assignment.
    BSDF() noexcept : BSDF(detail::empty_table(), Density::grid) {}
    // sample() and pdf() use the table's own sampling grid (built at load,
    // docs/sampling.md "The grid sampler"), or the Fourier density where the
    // table has none (LoadOptions::sampling_grid false, or beyond the
    // grid's limits).
    explicit BSDF(const Table &table) noexcept : BSDF(table, Density::grid) {}
    // Density::fourier: the two-step Fourier density (docs/sampling.md),
    // pdf = F / rho where the table is proved non-negative.
    BSDF(const Table &table, Density density) noexcept
        : BSDF(table, density == Density::grid ? &detail::table_state(table).grid() : nullptr,
               0) {}
    // With a sampling grid built from the same table (sampling_grid.hpp)
    // with other options: sample() and pdf() use its density. An empty grid
    // or nullptr, or a grid whose shape is not the table's (built from
    // another table: its arrays are sized by its own node count), leaves the
    // table's own. Both objects must outlive the BSDF.
    BSDF(const Table &table, const SamplingGrid &grid) noexcept : BSDF(table, &grid) {}
    BSDF(const Table &table, const SamplingGrid *grid) noexcept
        : BSDF(table,
               fits(table, grid ? &grid->data() : nullptr)
                   ? &grid->data()
                   : &detail::table_state(table).grid(),
               0) {}
    // A BSDF keeps pointers: a temporary table or grid would be gone before
    // the first query, so binding one does not compile.
    explicit BSDF(const Table &&) = delete;
    BSDF(const Table &&, Density) = delete;
    BSDF(const Table &&, const SamplingGrid &) = delete;
    BSDF(const Table &, const SamplingGrid &&) = delete;
    BSDF(const Table &&, const SamplingGrid &&) = delete;
    BSDF(const Table &&, const SamplingGrid *) = delete;

    // The density sample() and pdf() use: Density::grid (the table's or a
    // SamplingGrid's) or Density::fourier.
    Density density() const noexcept { return g_ ? Density::grid : Density::fourier; }
    const Table &table() const noexcept { return *t_; }
    int channels() const noexcept { return t_->channels(); }
    // The code the queries run: "avx2" for the copy compiled for AVX2, which
    // this header adds to a GCC or Clang x86-64 build without AVX2 and picks
    // on a CPU that runs it, or for a build whose own target has AVX2
    // (-mavx2, -march=haswell); else "default", the build's own target. Both
    // copies give the same results, bit for bit.
    const char *isa() const noexcept {
#if defined(__AVX2__)
        return "avx2";
#else
        return avx2_ ? "avx2" : "default";
#endif
    }

    // f * |wo.z| per channel (R, G, B), and the density of sample() per unit
    // solid angle; wi and wo point away from the surface (docs/api.md).
    template <typename V>
    Spectrum<T> eval(const V &wi, const V &wo) const noexcept {
        return run([&](const auto &k) { return k.eval(wi, wo); });
    }
    template <typename V>
    T pdf(const V &wi, const V &wo) const noexcept {
        return run([&](const auto &k) { return k.pdf(wi, wo); });
    }
    template <typename V>
    EvalPdf<T> eval_pdf(const V &wi, const V &wo) const noexcept {
        return run([&](const auto &k) { return k.eval_pdf(wi, wo); });
    }

    // Two-step sampling of the density documented in docs/sampling.md (for a
    // table that does not ring: f * |wo.z| / rho): u1 picks the zenith
    // cosine, u2 the azimuth; both in [0, 1). detail/query/sample.inl.
    template <typename V>
    BSDFSample<T, V> sample(const V &wi, T u1, T u2) const noexcept {
        return run([&](const auto &k) { return k.sample(wi, u1, u2); });
    }

    // See the header comment: 1 for reflection, 1/eta^2 when wi is outside
    // (z > 0) and wo inside, eta^2 the other way round.
    template <typename V>
    T radiance_scale(const V &wi, const V &wo) const noexcept {
        // Signs, not the product zi * zo: it underflows for tiny components.
        const T zi = T(wi.z), zo = T(wo.z);
        if (!((zi > T(0) && zo < T(0)) || (zi < T(0) && zo > T(0))))
            return T(1);
        const T eta = T(t_->eta());
        return zi > T(0) ? T(1) / (eta * eta) : eta * eta;
    }

    // Angle-level API in the API convention: mu = z and phi = atan2(y, x) of
    // each direction (wo pointing away from the surface).
    Spectrum<T> eval_angles(T mu_i, T phi_i, T mu_o, T phi_o) const noexcept {
        return eval_table(mu_i, phi_i, -mu_o, phi_o + T(kPi));
    }
    T pdf_angles(T mu_i, T phi_i, T mu_o, T phi_o) const noexcept {
        return pdf_table(mu_i, phi_i, -mu_o, phi_o + T(kPi));
    }

    // Table-convention queries (docs/api.md): mu_o, phi_o of -wo.
    Spectrum<T> eval_table(T mu_i, T phi_i, T mu_o, T phi_o) const noexcept {
        return run([&](const auto &k) { return k.eval_table(mu_i, phi_i, mu_o, phi_o); });
    }
    T pdf_table(T mu_i, T phi_i, T mu_o, T phi_o) const noexcept {
        return run([&](const auto &k) { return k.pdf_table(mu_i, phi_i, mu_o, phi_o); });
    }
    EvalPdf<T> eval_pdf_table(T mu_i, T phi_i, T mu_o, T phi_o) const noexcept {
        return run([&](const auto &k) { return k.eval_pdf_table(mu_i, phi_i, mu_o, phi_o); });
    }

    // Normalisation rho(mu_i, phi_i) = integral of F over the outgoing
    // sphere (docs/representation.md section 4). The signed integral; the
    // sampling density uses the integral of the positive part
    // (docs/sampling.md), equal to it where no ringing is.
    T rho(T mu_i, T phi_i) const noexcept {
        return detail::Kernels<T>(*t_, g_).rho(mu_i, phi_i);
    }

private:
    // grid (or nullptr) if it is non-empty and of the table's shape, else
    // nullptr: the Fourier density.
    static bool fits(const Table &table, const detail::GridData *grid) noexcept {
        return grid && !grid->empty() && grid->node_count() == table.node_count() &&
               grid->full_circle() == table.anisotropic();
    }
    BSDF(const Table &table, const detail::GridData *grid, int) noexcept
        : t_(&table), g_(fits(table, grid) ? grid : nullptr) {
#if FBSDF_DISPATCH_AVX2
        avx2_ = simd::avx2_available();
#endif
    }

    // f(kernels) with the kernels of the copy this CPU runs.
    template <typename F>
    auto run(const F &f) const noexcept {
#if FBSDF_DISPATCH_AVX2
        if (avx2_)
            return f(avx2::detail::Kernels<T>(*t_, g_));
#endif
        return f(detail::Kernels<T>(*t_, g_));
    }

    const Table *t_;
    const detail::GridData *g_ = nullptr;  // non-empty, or nullptr (Fourier density)
    // The CPU runs the AVX2 copy. Present in every build, so that files
    // compiled with and without -mavx2 or FBSDF_NO_DISPATCH agree on the
    // layout of a BSDF.
    bool avx2_ = false;
};

}  // namespace fbsdf
FBSDF_NO_CONTRACT_END
