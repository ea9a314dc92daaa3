// The one Catch2 main of fbsdf_tests. Test files (tests/test_*.cpp) must NOT define
// CATCH_CONFIG_MAIN; they just #include <catch2/catch.hpp>.
#define CATCH_CONFIG_MAIN
#include <catch2/catch.hpp>
