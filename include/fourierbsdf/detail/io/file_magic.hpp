#pragma once

// The magic bytes that open the two file formats Table::load tells apart
// (io/load.hpp): SCATFUN (docs/representation.md section 5) and .fbsdf
// (docs/format.md section 3). A header of their own so that io/load.hpp
// needs neither reader.

namespace fbsdf {
namespace detail {

constexpr char kScatfunMagic[7] = {'S', 'C', 'A', 'T', 'F', 'U', 'N'};
constexpr char kFbsdfMagic[8] = {'\x89', 'F', 'B', 'S', 'D', 'F', '\r', '\n'};

}  // namespace detail
}  // namespace fbsdf
