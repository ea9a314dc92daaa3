#pragma once

// The one bracketed root finder of the samplers (docs/representation.md
// section 3): the zenith step's inversion of a spline segment's integral
// (spline.hpp) and the azimuth step's inversion of the series' integral
// (detail/query/sample.inl).

#include <cmath>
#include <limits>

#include "../fp_contract.hpp"

FBSDF_NO_CONTRACT_BEGIN
namespace fbsdf {
namespace detail {

#include "root.inl"

}  // namespace detail
}  // namespace fbsdf
FBSDF_NO_CONTRACT_END
