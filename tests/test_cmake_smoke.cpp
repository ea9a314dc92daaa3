// Checks that the build wiring is right: the include path, the version macros (read
// by CMake from version.hpp) and the compile definitions every test may rely on.
#include <catch2/catch.hpp>

#if __has_include(<fourierbsdf/fourierbsdf.hpp>)
#include <fourierbsdf/fourierbsdf.hpp>
#define FBSDF_SMOKE_HAVE_UMBRELLA 1
#else
#include <fourierbsdf/version.hpp>
#define FBSDF_SMOKE_HAVE_UMBRELLA 0
#endif

#include <cstring>
#include <fstream>
#include <string>

#include "support/temp_dir.hpp"

namespace test_cmake_smoke {

TEST_CASE("cmake smoke: the umbrella header provides the version macros", "[cmake]") {
#ifndef FBSDF_VERSION_MAJOR
    FAIL("<fourierbsdf/fourierbsdf.hpp> does not include <fourierbsdf/version.hpp>");
#else
    INFO("umbrella header present: " << FBSDF_SMOKE_HAVE_UMBRELLA);
    SUCCEED();
#endif
}

#ifdef FBSDF_VERSION_MAJOR
TEST_CASE("cmake smoke: version macros match the CMake project version", "[cmake]") {
    STATIC_REQUIRE(FBSDF_VERSION_MAJOR == FBSDF_EXPECTED_VERSION_MAJOR);
    STATIC_REQUIRE(FBSDF_VERSION_MINOR == FBSDF_EXPECTED_VERSION_MINOR);
    STATIC_REQUIRE(FBSDF_VERSION_PATCH == FBSDF_EXPECTED_VERSION_PATCH);
    CHECK(std::string(fbsdf::version_string) == FBSDF_EXPECTED_VERSION_STRING);
    CHECK(std::string(FBSDF_VERSION_STRING) == FBSDF_EXPECTED_VERSION_STRING);
    CHECK(fbsdf::version_major == FBSDF_VERSION_MAJOR);
    CHECK(fbsdf::version_minor == FBSDF_VERSION_MINOR);
    CHECK(fbsdf::version_patch == FBSDF_VERSION_PATCH);
}
#endif

TEST_CASE("cmake smoke: FBSDF_SOURCE_DIR points at this source tree", "[cmake]") {
    const std::string header = std::string(FBSDF_SOURCE_DIR) + "/include/fourierbsdf/version.hpp";
    std::ifstream in(header);
    INFO("looked for " << header);
    REQUIRE(in.good());
    std::string line;
    bool found = false;
    while (std::getline(in, line)) {
        if (line.rfind("#define FBSDF_VERSION_MAJOR", 0) == 0) found = true;
    }
    CHECK(found);
}

TEST_CASE("cmake smoke: data and output folder definitions are set", "[cmake]") {
    // The shared data folder may be absent on a fresh checkout; tests that need it skip.
    CHECK(std::strlen(FBSDF_SHARED_DATA_DIR) > 0);
    const std::string probe = fbsdf_test::case_temp_path("cmake_smoke_probe.txt");
    {
        std::ofstream out(probe);
        INFO("could not write " << probe);
        REQUIRE(out.good());
        out << "ok\n";
    }
    std::ifstream in(probe);
    std::string word;
    in >> word;
    CHECK(word == "ok");
}

}  // namespace test_cmake_smoke
