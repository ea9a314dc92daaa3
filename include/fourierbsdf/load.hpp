#pragma once

// Table::load: the file format is detected by its magic bytes.

#include <fstream>
#include <string>

#include "scatfun.hpp"
#include "table.hpp"

namespace fbsdf {

inline Table Table::load(const std::string &path) {
    std::ifstream in(path, std::ios::binary);
    if (!in)
        throw Error(path + ": cannot open file");
    char magic[8] = {};
    in.read(magic, 8);
    if (in.gcount() >= 7 && std::memcmp(magic, detail::kScatfunMagic, 7) == 0)
        return read_scatfun(path);
    throw Error(path + ": header: unknown file format (expected the magic bytes of SCATFUN)");
}

}  // namespace fbsdf
