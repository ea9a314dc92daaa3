#pragma once
// Deprecated include path (fourierbsdf 0.1 kept every header in one folder);
// removed in 0.3. Include <fourierbsdf/build/model_check.hpp> instead.
#include <fourierbsdf/build/model_check.hpp>
