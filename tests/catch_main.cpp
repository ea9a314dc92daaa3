// Catch2's implementation and the main of every test executable here,
// compiled once (the object library fbsdf_catch_main; it took ~30 s per
// executable). Test files include <catch2/catch.hpp> without
// CATCH_CONFIG_MAIN or CATCH_CONFIG_RUNNER.
#define CATCH_CONFIG_RUNNER
#include <catch2/catch.hpp>

// Defined once per executable: 0 to run its tests, or 77 (ctest's
// SKIP_RETURN_CODE) after printing why this machine or build cannot.
int fbsdf_test_skip();

int main(int argc, char **argv) {
    if (const int code = fbsdf_test_skip())
        return code;
    return Catch::Session().run(argc, argv);
}
