// minipt: a small Embree path tracer rendering fourierbsdf materials.
// Usage: minipt [--scene FILE] [--width N] [--height N] [--spp N] [--threads N]
//               [--seed N] [--sampler grid|fourier] [-o|--output FILE.exr]

#include "image_io.hpp"
#include "render.hpp"
#include "scene_file.hpp"
#include "tables.hpp"

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <string>
#include <thread>

namespace {

void usage(std::FILE *f) {
    std::fprintf(f,
                 "usage: minipt [options]\n"
                 "  --scene FILE     scene description (docs/minipt.md);\n"
                 "                   default: the built-in scene\n"
                 "  --width N        image width in pixels (default: from the scene, 640)\n"
                 "  --height N       image height in pixels (default: from the scene, 360)\n"
                 "  --spp N          samples per pixel (default: from the scene, 64)\n"
                 "  --threads N      worker threads (default: all hardware threads)\n"
                 "  --seed N         random seed (default 1); same seed + scene = same image\n"
                 "  --sampler S      grid (default): sample the tables' own sampling grids (the\n"
                 "                   library's default, docs/sampling.md); fourier: their\n"
                 "                   two-step Fourier density\n"
                 "  -o, --output F   OpenEXR output (default minipt.exr); a tonemapped PNG is\n"
                 "                   written beside it (F with .png instead of .exr)\n"
                 "  -h, --help       this text\n"
                 "Environment: MINIPT_CACHE_DIR = folder of cached projected tables.\n");
}

bool parse_int(const std::string &s, long long lo, long long hi, long long &out) {
    if (s.empty())
        return false;
    char *end = nullptr;
    errno = 0;
    const long long v = std::strtoll(s.c_str(), &end, 10);
    if (*end != 0 || errno == ERANGE || v < lo || v > hi)
        return false;
    out = v;
    return true;
}

std::string human(double x) {
    char buf[32];
    if (x >= 1e9)
        std::snprintf(buf, sizeof buf, "%.2f G", x / 1e9);
    else if (x >= 1e6)
        std::snprintf(buf, sizeof buf, "%.2f M", x / 1e6);
    else if (x >= 1e3)
        std::snprintf(buf, sizeof buf, "%.1f k", x / 1e3);
    else
        std::snprintf(buf, sizeof buf, "%.0f ", x);
    return buf;
}

}  // namespace

int main(int argc, char **argv) {
    using namespace minipt;
    std::string scene_path, output = "minipt.exr";
    long long width = -1, height = -1, spp = -1, threads = 0, seed = -1;
    bool fourier = false;
    for (int i = 1; i < argc; ++i) {
        std::string arg = argv[i], value;
        const size_t eq = arg.find('=');
        const bool inline_value = arg.rfind("--", 0) == 0 && eq != std::string::npos;
        if (inline_value) {
            value = arg.substr(eq + 1);
            arg.resize(eq);
        }
        if (arg == "-h" || arg == "--help") {
            usage(stdout);
            return 0;
        }
        const bool known = arg == "--scene" || arg == "--width" || arg == "--height" ||
                           arg == "--spp" || arg == "--threads" || arg == "--seed" ||
                           arg == "-o" || arg == "--output" || arg == "--sampler";
        if (!known) {
            std::fprintf(stderr, "minipt: unknown option '%s'\n", argv[i]);
            usage(stderr);
            return 2;
        }
        if (!inline_value) {
            if (i + 1 >= argc) {
                std::fprintf(stderr, "minipt: %s expects a value\n", arg.c_str());
                return 2;
            }
            value = argv[++i];
        }
        auto number = [&](long long lo, long long hi, long long &out) {
            if (!parse_int(value, lo, hi, out)) {
                std::fprintf(stderr, "minipt: %s: expected an integer in [%lld, %lld], got '%s'\n",
                             arg.c_str(), lo, hi, value.c_str());
                std::exit(2);
            }
        };
        if (arg == "--scene")
            scene_path = value;
        else if (arg == "-o" || arg == "--output")
            output = value;
        else if (arg == "--width")
            number(1, 16384, width);
        else if (arg == "--height")
            number(1, 16384, height);
        else if (arg == "--spp")
            number(1, 1 << 20, spp);
        else if (arg == "--threads")
            number(0, 1024, threads);
        else if (arg == "--seed")
            number(0, (1ll << 62), seed);
        else if (arg == "--sampler") {
            if (value != "fourier" && value != "grid") {
                std::fprintf(stderr, "minipt: --sampler: expected fourier or grid, got '%s'\n",
                             value.c_str());
                return 2;
            }
            fourier = value == "fourier";
        }
    }
    if (output.empty()) {
        std::fprintf(stderr, "minipt: --output: expected a file name\n");
        return 2;
    }

    try {
        Scene scene;
        SceneSettings st;
        st.render.width = 640;
        st.render.height = 360;
        LoadOptions lo;
        lo.cache_dir = default_cache_dir();
        lo.fourier = fourier;
        if (scene_path.empty())
            parse_scene(kDefaultScene, "<default scene>", "", lo, scene, st);
        else
            load_scene_file(scene_path, lo, scene, st);
        scene.commit();

        RenderOptions opt = st.render;
        if (width > 0)
            opt.width = int(width);
        if (height > 0)
            opt.height = int(height);
        if (spp > 0)
            opt.spp = int(spp);
        if (seed >= 0)
            opt.seed = uint64_t(seed);
        opt.threads =
            threads > 0 ? int(threads) : int(std::max(1u, std::thread::hardware_concurrency()));
        opt.progress = true;
        std::fprintf(stderr, "minipt: %s, %zu shapes (%zu triangles), %zu area lights%s%s\n",
                     scene_path.empty() ? "default scene" : scene_path.c_str(),
                     scene.shapes().size(), scene.triangle_count(), scene.area_lights().size(),
                     scene.environment() ? ", " : "",
                     scene.environment() ? scene.environment()->description().c_str() : "");
        std::fprintf(stderr, "minipt: %dx%d, %d spp, %d threads, seed %llu\n", opt.width,
                     opt.height, opt.spp, opt.threads, static_cast<unsigned long long>(opt.seed));

        const RenderResult r = render(scene, opt);
        const double secs = std::max(r.stats.seconds, 1e-9);
        std::fprintf(stderr, "minipt: %.2f s, %ssamples/s, %srays/s (%llu samples, %llu rays)\n",
                     r.stats.seconds, human(double(r.stats.samples) / secs).c_str(),
                     human(double(r.stats.rays) / secs).c_str(),
                     static_cast<unsigned long long>(r.stats.samples),
                     static_cast<unsigned long long>(r.stats.rays));

        if (r.stats.nonfinite > 0)
            std::fprintf(stderr, "minipt: warning: %llu samples were NaN or Inf (set to 0)\n",
                         static_cast<unsigned long long>(r.stats.nonfinite));
        namespace fs = std::filesystem;
        const fs::path out(output);
        if (out.has_parent_path()) {
            std::error_code ec;
            fs::create_directories(out.parent_path(), ec);
        }
        fs::path png = out;
        png.replace_extension(".png");
        if (png == out)
            png += ".png";
        write_exr(out.string(), r.image);
        write_png(png.string(), r.image, st.exposure);
        std::fprintf(stderr, "minipt: wrote %s and %s\n", out.string().c_str(),
                     png.string().c_str());
    } catch (const std::exception &e) {
        std::fprintf(stderr, "minipt: error: %s\n", e.what());
        return 1;
    }
    return 0;
}
