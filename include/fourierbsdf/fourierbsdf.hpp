#pragma once

// Umbrella header of fourierbsdf: tabulated Fourier-basis layered BSDFs.

#include "version.hpp"
#include "error.hpp"
#include "spline.hpp"
#include "fourier.hpp"
#include "directions.hpp"
#include "table.hpp"
#include "scatfun.hpp"
#include "load.hpp"
#include "bsdf.hpp"
