// Tests against the reference tables of ../shared/data (FBSDF_SHARED_DATA_DIR).
// A fresh clone has no such folder: then nothing runs and the process exits
// with 77, which ctest reports as "Skipped" (SKIP_RETURN_CODE), not passed.

#include <cstdio>
#include <fstream>
#include <string>

int fbsdf_test_skip() {
    std::ifstream readme(std::string(FBSDF_SHARED_DATA_DIR) + "/README.md");
    if (!readme) {
        std::printf("SKIPPED: the shared reference folder %s is absent\n", FBSDF_SHARED_DATA_DIR);
        return 77;
    }
    return 0;
}
