#pragma once
// Deprecated include path (fourierbsdf 0.1 kept every header in one folder);
// removed in 0.3. The ringing certificates are detail now
// (<fourierbsdf/detail/ringing/build.hpp>); the queries are in
// <fourierbsdf/bsdf.hpp>.
#include <fourierbsdf/detail/ringing/build.hpp>
