#pragma once
// Deprecated include path (fourierbsdf 0.1 kept every header in one folder);
// removed in 0.3. Include <fourierbsdf/detail/io/file_magic.hpp> instead.
#include <fourierbsdf/detail/io/file_magic.hpp>
