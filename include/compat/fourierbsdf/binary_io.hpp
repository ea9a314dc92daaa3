#pragma once
// Deprecated include path (fourierbsdf 0.1 kept every header in one folder);
// removed in 0.3. Include <fourierbsdf/detail/io/bytes.hpp> instead.
#include <fourierbsdf/detail/io/bytes.hpp>
