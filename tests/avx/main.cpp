// The library compiled for AVX2 + FMA + F16C (tests/avx/test_avx_paths.cpp
// is built with -mavx2 -mfma -mf16c, this file without): on a CPU without
// them the process exits with 77, which ctest reports as skipped, before any AVX instruction.

#include <cstdio>

int fbsdf_test_skip() {
    __builtin_cpu_init();
    if (!__builtin_cpu_supports("avx2") || !__builtin_cpu_supports("fma") ||
        !__builtin_cpu_supports("f16c")) {
        std::printf("SKIPPED: this CPU has no AVX2 + FMA + F16C\n");
        return 77;
    }
    return 0;
}
