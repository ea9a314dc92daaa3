#pragma once

// Umbrella header of fourierbsdf: tabulated Fourier-basis layered BSDFs.
// The public API only; the implementation under detail/ comes with it.

#include "version.hpp"
#include "error.hpp"
#include "directions.hpp"
#include "table.hpp"
#include "sampling_grid.hpp"
#include "bsdf.hpp"

#include "io/load.hpp"
#include "io/scatfun.hpp"
#include "io/fbsdf.hpp"

#include "build/analytic.hpp"
#include "build/truncate.hpp"
#include "build/project.hpp"
