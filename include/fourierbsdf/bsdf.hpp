#pragma once

// The BSDF queries a renderer calls: eval, pdf, eval_pdf, sample
// (DESIGN.md sections 2-4, conventions in docs/api.md).
//
// The class and its query code (eval_frame, pdf_frame, sample, density,
// the series sums) are in bsdf_kernels.inl, which this header includes once
// for the build's own target and once more as an AVX2 copy (end of file).
//
// BSDF<T> is a light view of a Table (which must outlive it); T is the
// floating-point type of the queries (float or double). Every query is const,
// thread-safe, allocates nothing, calls no virtual function and no trig
// function per coefficient. Stack use per call stays below ~56 KiB for eval /
// pdf in double, ~36 KiB in float (12 KiB of it for a binary16 pair block
// widened to float, widened(); 4096 * sizeof(T) for the rows s of an
// anisotropic table, kTrigTable) and ~(2 * (kMaxOrderD + kMaxOrderS) + 4096)
// * sizeof(T) more for sample.
//
// Radiance across an interface: eval() returns the table's own value
// f * |wo.z|. For transmission, radiance flowing from the side of wo to the
// side of wi (a path traced from the camera, wi pointing back along the path)
// changes by (eta_wi_side / eta_wo_side)^2; multiply by radiance_scale(wi, wo)
// when the table stores the plain BSDF (importance transport needs no factor).
//
// The density of sample() and pdf() (docs/sampling.md). eval() is the
// clamped F+ = max(0, F). Truncated series and the negative outer Catmull-Rom
// weights make F and its marginal g(mu_o) dip below zero ("ringing"); then
// F / rho is not what a two-step sampler produces. Both queries therefore use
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
#include <limits>

#include "directions.hpp"
#include "detail/math/fourier.hpp"
#include "detail/ringing/ringing.hpp"
#include "sampling_grid.hpp"
#include "detail/simd/simd.hpp"
#include "detail/math/spline.hpp"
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

// The queries for this translation unit's target, then their AVX2 copy:
// the same code (and fourier.hpp's series kernels) with eight-float vectors
// (simd_pack.inl at 32 bytes) and F16C inlined, and without FMA, whose
// contraction would change the rounding: both copies give the same values
// bit for bit (tests/dispatch/test_dispatch.cpp). docs/api.md.
#if FBSDF_DISPATCH_AVX2
namespace fbsdf {
namespace avx2 {
template <typename T>
class BSDF;
}  // namespace avx2
}  // namespace fbsdf
#define FBSDF_KERNELS_DISPATCH 1
#else
#define FBSDF_KERNELS_DISPATCH 0
#endif
#define FBSDF_KERNELS_F16C_AT_RUN_TIME FBSDF_F16C_AT_RUN_TIME
#if defined(__AVX2__)
#define FBSDF_KERNELS_ISA "avx2"
#else
#define FBSDF_KERNELS_ISA "default"
#endif
FBSDF_NO_CONTRACT_BEGIN
namespace fbsdf {
#include "detail/query/query.inl"
}  // namespace fbsdf
FBSDF_NO_CONTRACT_END
#undef FBSDF_KERNELS_DISPATCH
#undef FBSDF_KERNELS_F16C_AT_RUN_TIME
#undef FBSDF_KERNELS_ISA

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
#define FBSDF_KERNELS_DISPATCH 0
#define FBSDF_KERNELS_F16C_AT_RUN_TIME 0
#define FBSDF_KERNELS_ISA "avx2"
// In a no-contraction region as the default copy (the target has no FMA
// anyway): GCC inlines the helpers of spline.hpp, table.hpp, ..., compiled in
// such regions, only into callers with the same optimize options.
FBSDF_NO_CONTRACT_BEGIN
namespace fbsdf {
namespace avx2 {
namespace simd {
#include "detail/simd/pack.inl"
}  // namespace simd
#include "detail/math/fourier_series.inl"
#include "detail/query/query.inl"
}  // namespace avx2
}  // namespace fbsdf
FBSDF_NO_CONTRACT_END
#undef FBSDF_PACK_BYTES
#undef FBSDF_PACK_F16C
#undef FBSDF_PACK_AVX2
#undef FBSDF_KERNELS_DISPATCH
#undef FBSDF_KERNELS_F16C_AT_RUN_TIME
#undef FBSDF_KERNELS_ISA
#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC pop_options
#endif
#endif
