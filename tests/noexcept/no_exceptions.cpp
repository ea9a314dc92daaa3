// Built with -fno-exceptions (tests/CMakeLists.txt, test no_exceptions_build):
// the headers compile without exceptions, tables load and answer queries as
// in a build with them, and a load-time error prints its message and aborts
// (FBSDF_THROW, error.hpp).
//   no_exceptions write DIR   writes DIR/good.fbsdf, DIR/good.bsdf, DIR/bad.fbsdf
//   no_exceptions load FILE   loads FILE and checks it against the table it
//                             was written from; prints "ok" and exits 0
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include "../support/chi2.hpp"
#include "../support/test_tables.hpp"

namespace {

int fail(const char *what) {
    std::fprintf(stderr, "no_exceptions: %s\n", what);
    return 1;
}

fbsdf::Table source() { return fbsdf_test::aniso_reflection_table(3, 12).table(); }

// Every query of `got` equals that of `want` bit for bit, on directions that
// include the poles, grazing and invalid ones.
template <typename T>
bool same_queries(const fbsdf::Table &want, const fbsdf::Table &got) {
    struct V {
        T x, y, z;
    };
    const fbsdf::BSDF<T> a(want), b(got);
    std::mt19937_64 rng(77);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    long valid = 0;
    for (int k = 0; k < 4000; ++k) {
        const double mi = k == 0 ? 1.0 : k == 1 ? 0.0 : u(rng), mo = 2 * u(rng) - 1;
        const V wi = fbsdf_test::direction<V>(mi, 2 * fbsdf::kPi * u(rng));
        const V wo = k == 2 ? V{T(0), T(0), T(0)} : fbsdf_test::direction<V>(mo, 7 * u(rng));
        const auto ea = a.eval_pdf(wi, wo), eb = b.eval_pdf(wi, wo);
        if (std::memcmp(&ea, &eb, sizeof ea) != 0 || !std::isfinite(eb.pdf))
            return false;
        const T u1 = T(u(rng)), u2 = T(u(rng));
        const auto sa = a.sample(wi, u1, u2), sb = b.sample(wi, u1, u2);
        if (sa.valid != sb.valid || (sb.valid && (std::memcmp(&sa.wo, &sb.wo, sizeof sa.wo) != 0 ||
                                                  sa.pdf != sb.pdf || !(sb.pdf > T(0)))))
            return false;
        valid += sb.valid;
    }
    return valid > 1000;
}

}  // namespace

int main(int argc, char **argv) {
#if defined(__cpp_exceptions) || defined(__EXCEPTIONS)
    return fail("built with exceptions: this test needs -fno-exceptions");
#else
    if (argc != 3)
        return fail("usage: no_exceptions write DIR | load FILE");
    const std::string mode = argv[1], arg = argv[2];
    if (mode == "write") {
        const fbsdf::Table t = source();
        fbsdf::save_fbsdf(t, arg + "/good.fbsdf");
        fbsdf::save_scatfun(t, arg + "/good.bsdf");
        // The first 100 bytes of a good file: its header promises more.
        std::ifstream in(arg + "/good.fbsdf", std::ios::binary);
        std::vector<char> bytes((std::istreambuf_iterator<char>(in)), {});
        std::ofstream(arg + "/bad.fbsdf", std::ios::binary).write(bytes.data(), 100);
        return bytes.size() > 100 ? 0 : fail("good.fbsdf is too short");
    }
    if (mode != "load")
        return fail("unknown mode");
    const fbsdf::Table got = fbsdf::Table::load(arg);  // aborts on a bad file
    const fbsdf::Table want = source();
    if (!same_queries<float>(want, got) || !same_queries<double>(want, got))
        return fail("the loaded table answers differently from the one written");
    std::printf("ok\n");
    return 0;
#endif
}
