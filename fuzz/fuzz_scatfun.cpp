// libFuzzer target: the SCATFUN v1 / v2 reader (and, through Table::load,
// format detection), then queries on whatever loads.

#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    const std::string &path = fbsdf_fuzz::scratch_path(".bsdf");
    fbsdf_fuzz::write_input(path, data, size);
    try {
        const fbsdf::Table table = fbsdf::Table::load(path);
        fbsdf_fuzz::exercise<float>(table, data, size);
        fbsdf_fuzz::exercise<double>(table, data, size);
    } catch (const fbsdf::Error &e) {
        // Rejected: the message must name the file.
        if (std::strncmp(e.what(), path.c_str(), path.size()) != 0)
            fbsdf_fuzz::fail("error message without the file name", 0.0);
    }
    return 0;
}
