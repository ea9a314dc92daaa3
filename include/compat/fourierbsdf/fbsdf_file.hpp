#pragma once
// Deprecated include path (fourierbsdf 0.1 kept every header in one folder);
// removed in 0.3. Include <fourierbsdf/io/fbsdf.hpp> instead.
#include <fourierbsdf/io/fbsdf.hpp>
