// fbsdf_tests runs everywhere. Its main and Catch2 are in catch_main.cpp:
// test files (tests/test_*.cpp) define neither CATCH_CONFIG_MAIN nor
// CATCH_CONFIG_RUNNER; they just #include <catch2/catch.hpp>.
int fbsdf_test_skip() { return 0; }
