#pragma once

#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace fbsdf {

// Every load-time failure (bad file, bad field, bad in-memory table) throws this.
// Queries never throw.
class Error : public std::runtime_error {
public:
    explicit Error(const std::string &what) : std::runtime_error(what) {}
};

namespace detail {
// Where the build has no exceptions (-fno-exceptions), FBSDF_THROW prints the
// error's message ("fourierbsdf: " and the same "file: field: what" text) to
// stderr and aborts: no load returns a half-checked table (docs/api.md).
struct AbortWith {
    [[noreturn]] void operator<<(const std::exception &e) const noexcept {
        std::fprintf(stderr, "fourierbsdf: %s\n", e.what());
        std::fflush(stderr);
        std::abort();
    }
};
}  // namespace detail

}  // namespace fbsdf

#if defined(__cpp_exceptions) || defined(__EXCEPTIONS) || defined(_CPPUNWIND)
#define FBSDF_THROW throw
#else
#define FBSDF_THROW ::fbsdf::detail::AbortWith() <<
#endif
