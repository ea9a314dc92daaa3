#pragma once

// Fourier series kernels (docs/representation.md sections 2 and 3): cos/sin
// of multiples by rotation (no trig call per term), vector-friendly dot/axpy,
// and the evaluation, integration and inversion of a 1D series with complex
// coefficients  h(phi) = sum_{q>=0} Re(c_q e^{i q phi}).

#include <cmath>
#include <limits>

#include "../simd/simd.hpp"

namespace fbsdf {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 6.28318530717958647692;

FBSDF_NO_CONTRACT_BEGIN
#include "fourier_series.inl"
FBSDF_NO_CONTRACT_END

}  // namespace fbsdf
