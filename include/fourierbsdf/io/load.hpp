#pragma once

// Table::load: the file format is detected by its magic bytes.

#include <cstring>
#include <fstream>
#include <string>

#include "../detail/io/file_magic.hpp"
#include "../error.hpp"
#include "../table.hpp"
#include "fbsdf.hpp"
#include "scatfun.hpp"

namespace fbsdf {

inline Table Table::load(const std::string &path, const LoadOptions &options) {
    char magic[8] = {};
    std::streamsize got = 0;
    {
        // Closed before the reader opens the file again: its stream buffer
        // would be held through the load.
        std::ifstream in(path, std::ios::binary);
        if (!in)
            FBSDF_THROW Error(path + ": cannot open file");
        in.read(magic, 8);
        got = in.gcount();
    }
    // (A directory opens on Linux but reads nothing.)
    if (got == 0)
        FBSDF_THROW Error(path + ": header: no bytes to read (an empty file, or a directory)");
    if (got >= 7 && std::memcmp(magic, detail::kScatfunMagic, 7) == 0)
        return read_scatfun(path, options);
    if (got == 8 && std::memcmp(magic, detail::kFbsdfMagic, 8) == 0)
        return read_fbsdf(path, options);
    FBSDF_THROW Error(path + ": header: unknown file format (expected the magic bytes of SCATFUN "
                             "or .fbsdf)");
}

}  // namespace fbsdf

