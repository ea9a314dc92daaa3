// fbsdf_imgerr: RMSE of OpenEXR images against a reference image, for the
// image-error-against-tolerance study of scripts/bench-report.sh and the
// sampler comparison of scripts/sampler-noise.sh.
//   fbsdf_imgerr REF.exr LABEL=IMAGE.exr ... [--region NAME=X0,Y0,X1,Y1 ...]
// prints one CSV line per image: label,rmse,relative_rmse (relative: over the
// RMS of the reference; all pixels, R G B), then with --region one line per
// image and region, labelled LABEL:NAME, over the pixels x0 <= x < x1,
// y0 <= y < y1 (row 0 at the top).

#include <cmath>
#include <cstdio>
#include <exception>
#include <stdexcept>
#include <string>
#include <vector>

#include <ImfArray.h>
#include <ImfRgbaFile.h>

namespace {

struct Image {
    int width = 0, height = 0;
    std::vector<float> rgb;
};

Image read(const std::string &path) {
    Imf::RgbaInputFile file(path.c_str());
    const Imath::Box2i dw = file.dataWindow();
    Image img;
    img.width = dw.max.x - dw.min.x + 1;
    img.height = dw.max.y - dw.min.y + 1;
    Imf::Array2D<Imf::Rgba> px(img.height, img.width);
    file.setFrameBuffer(&px[0][0] - dw.min.x - size_t(dw.min.y) * img.width, 1, size_t(img.width));
    file.readPixels(dw.min.y, dw.max.y);
    img.rgb.reserve(size_t(img.width) * img.height * 3);
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            img.rgb.push_back(float(px[y][x].r));
            img.rgb.push_back(float(px[y][x].g));
            img.rgb.push_back(float(px[y][x].b));
        }
    return img;
}

struct Region {
    std::string name;
    int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};

Region parse_region(const std::string &arg) {
    Region r;
    const size_t eq = arg.find('=');
    char tail = 0;
    const char *v = eq == std::string::npos ? "" : arg.c_str() + eq + 1;
    if (eq == std::string::npos || eq == 0 ||
        std::sscanf(v, "%d,%d,%d,%d%c", &r.x0, &r.y0, &r.x1, &r.y1, &tail) != 4 || r.x0 < 0 ||
        r.y0 < 0 || r.x1 <= r.x0 || r.y1 <= r.y0)
        throw std::runtime_error("--region " + arg +
                                 ": expected NAME=X0,Y0,X1,Y1 with 0 <= X0 < X1, 0 <= Y0 < Y1");
    r.name = arg.substr(0, eq);
    return r;
}

// Root mean square of img - ref (ref alone where img is null) over r's pixels.
double rms(const Image *img, const Image &ref, const Region &r) {
    double sq = 0;
    for (int y = r.y0; y < r.y1; ++y)
        for (int x = r.x0; x < r.x1; ++x)
            for (int c = 0; c < 3; ++c) {
                const size_t k = (size_t(y) * size_t(ref.width) + size_t(x)) * 3 + size_t(c);
                const double d =
                    img ? double(img->rgb[k]) - double(ref.rgb[k]) : double(ref.rgb[k]);
                sq += d * d;
            }
    return std::sqrt(sq / (3.0 * double(r.x1 - r.x0) * double(r.y1 - r.y0)));
}

}  // namespace

int main(int argc, char **argv) {
    std::vector<std::string> images;
    std::vector<std::string> region_args;
    for (int i = 2; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--region" && i + 1 < argc)
            region_args.push_back(argv[++i]);
        else
            images.push_back(a);
    }
    if (argc < 3 || images.empty()) {
        std::fprintf(stderr, "usage: fbsdf_imgerr REF.exr LABEL=IMAGE.exr ... "
                             "[--region NAME=X0,Y0,X1,Y1 ...]\n");
        return 2;
    }
    try {
        std::vector<Region> regions;
        for (const std::string &a : region_args)
            regions.push_back(parse_region(a));
        const Image ref = read(argv[1]);
        Region all;
        all.x1 = ref.width;
        all.y1 = ref.height;
        for (const Region &r : regions)
            if (r.x1 > ref.width || r.y1 > ref.height) {
                std::fprintf(stderr, "fbsdf_imgerr: region %s ends at %d,%d, outside %s (%dx%d)\n",
                             r.name.c_str(), r.x1, r.y1, argv[1], ref.width, ref.height);
                return 1;
            }
        // The reference's own RMS, over the image and each region: the
        // denominators of every image's relative RMSE.
        const double ref_rms = rms(nullptr, ref, all);
        std::vector<double> ref_region_rms;
        for (const Region &r : regions)
            ref_region_rms.push_back(rms(nullptr, ref, r));
        std::printf("label,rmse,relative_rmse\n");
        std::vector<std::pair<std::string, Image>> loaded;
        for (const std::string &arg : images) {
            const size_t eq = arg.find('=');
            const std::string label = eq == std::string::npos ? arg : arg.substr(0, eq);
            const std::string path = eq == std::string::npos ? arg : arg.substr(eq + 1);
            Image img = read(path);
            if (img.width != ref.width || img.height != ref.height) {
                std::fprintf(stderr, "fbsdf_imgerr: %s is %dx%d, the reference %s is %dx%d\n",
                             path.c_str(), img.width, img.height, argv[1], ref.width, ref.height);
                return 1;
            }
            const double rmse = rms(&img, ref, all);
            std::printf("%s,%.6g,%.6g\n", label.c_str(), rmse, ref_rms > 0 ? rmse / ref_rms : 0.0);
            loaded.emplace_back(label, std::move(img));
        }
        for (const auto &li : loaded)
            for (size_t k = 0; k < regions.size(); ++k) {
                const double rmse = rms(&li.second, ref, regions[k]), den = ref_region_rms[k];
                std::printf("%s:%s,%.6g,%.6g\n", li.first.c_str(), regions[k].name.c_str(), rmse,
                            den > 0 ? rmse / den : 0.0);
            }
    } catch (const std::exception &e) {
        std::fprintf(stderr, "fbsdf_imgerr: %s\n", e.what());
        return 1;
    }
    return 0;
}
