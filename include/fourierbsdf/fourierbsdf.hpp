#pragma once

// Umbrella header of fourierbsdf: tabulated Fourier-basis layered BSDFs.

#include "version.hpp"
#include "error.hpp"
#include "spline.hpp"
#include "fourier.hpp"
#include "sampling.hpp"
#include "sampling_grid.hpp"
#include "directions.hpp"
#include "table.hpp"
#include "scatfun.hpp"
#include "load.hpp"
#include "half.hpp"
#include "crc32.hpp"
#include "json.hpp"
#include "fbsdf_file.hpp"
#include "fft.hpp"
#include "truncate.hpp"
#include "analytic.hpp"
#include "project.hpp"
#include "bsdf.hpp"
