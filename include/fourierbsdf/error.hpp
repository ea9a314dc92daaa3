#pragma once

#include <stdexcept>
#include <string>

namespace fbsdf {

// Every load-time failure (bad file, bad field, bad in-memory table) throws this.
// Queries never throw.
class Error : public std::runtime_error {
public:
    explicit Error(const std::string &what) : std::runtime_error(what) {}
};

}  // namespace fbsdf
