// fourierbsdf version. This header is the single source of the version number:
// the root CMakeLists.txt reads the three macros below with a regex.
#pragma once

#define FBSDF_VERSION_MAJOR 0
#define FBSDF_VERSION_MINOR 1
#define FBSDF_VERSION_PATCH 0

#define FBSDF_VERSION_STRINGIFY_IMPL_(x) #x
#define FBSDF_VERSION_STRINGIFY_(x) FBSDF_VERSION_STRINGIFY_IMPL_(x)

/// "MAJOR.MINOR.PATCH" as a string literal, e.g. "0.1.0".
#define FBSDF_VERSION_STRING                                                                       \
    FBSDF_VERSION_STRINGIFY_(FBSDF_VERSION_MAJOR)                                                  \
    "." FBSDF_VERSION_STRINGIFY_(FBSDF_VERSION_MINOR) "." FBSDF_VERSION_STRINGIFY_(                \
        FBSDF_VERSION_PATCH)

/// Single integer for comparisons: MAJOR * 10000 + MINOR * 100 + PATCH.
#define FBSDF_VERSION                                                                              \
    (FBSDF_VERSION_MAJOR * 10000 + FBSDF_VERSION_MINOR * 100 + FBSDF_VERSION_PATCH)

namespace fbsdf {

inline constexpr int version_major = FBSDF_VERSION_MAJOR;
inline constexpr int version_minor = FBSDF_VERSION_MINOR;
inline constexpr int version_patch = FBSDF_VERSION_PATCH;
inline constexpr const char* version_string = FBSDF_VERSION_STRING;

} // namespace fbsdf
