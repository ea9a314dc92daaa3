// fbsdf_imgerr: RMSE of OpenEXR images against a reference image, for the
// image-error-against-tolerance study of scripts/bench-report.sh.
//   fbsdf_imgerr REF.exr LABEL=IMAGE.exr ...
// prints one CSV line per image: label,rmse,relative_rmse
// (relative: over the RMS of the reference; all pixels, R G B).

#include <cmath>
#include <cstdio>
#include <exception>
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

}  // namespace

int main(int argc, char **argv) {
    if (argc < 3) {
        std::fprintf(stderr, "usage: fbsdf_imgerr REF.exr LABEL=IMAGE.exr ...\n");
        return 2;
    }
    try {
        const Image ref = read(argv[1]);
        double ref_sq = 0;
        for (float v : ref.rgb)
            ref_sq += double(v) * v;
        const double ref_rms = std::sqrt(ref_sq / double(ref.rgb.size()));
        std::printf("label,rmse,relative_rmse\n");
        for (int i = 2; i < argc; ++i) {
            const std::string arg = argv[i];
            const size_t eq = arg.find('=');
            const std::string label = eq == std::string::npos ? arg : arg.substr(0, eq);
            const std::string path = eq == std::string::npos ? arg : arg.substr(eq + 1);
            const Image img = read(path);
            if (img.width != ref.width || img.height != ref.height) {
                std::fprintf(stderr, "fbsdf_imgerr: %s is %dx%d, the reference %s is %dx%d\n",
                             path.c_str(), img.width, img.height, argv[1], ref.width, ref.height);
                return 1;
            }
            double sq = 0;
            for (size_t k = 0; k < img.rgb.size(); ++k) {
                const double d = double(img.rgb[k]) - double(ref.rgb[k]);
                sq += d * d;
            }
            const double rmse = std::sqrt(sq / double(img.rgb.size()));
            std::printf("%s,%.6g,%.6g\n", label.c_str(), rmse, ref_rms > 0 ? rmse / ref_rms : 0.0);
        }
    } catch (const std::exception &e) {
        std::fprintf(stderr, "fbsdf_imgerr: %s\n", e.what());
        return 1;
    }
    return 0;
}
