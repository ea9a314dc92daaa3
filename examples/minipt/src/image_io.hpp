// minipt: image files. OpenEXR (32-bit float R, G, B) in and out, and an 8-bit
// sRGB PNG of the tonemapped image.
#pragma once

#include "common.hpp"

#include <string>
#include <vector>

namespace minipt {

struct Image {
    int width = 0, height = 0;
    std::vector<Color> pixels;  // row-major, row 0 at the top
    Color &at(int x, int y) { return pixels[size_t(y) * size_t(width) + size_t(x)]; }
    const Color &at(int x, int y) const { return pixels[size_t(y) * size_t(width) + size_t(x)]; }
};

// Throw std::runtime_error naming the file on failure.
void write_exr(const std::string &path, const Image &img);
Image read_exr(const std::string &path);  // R, G, B (a missing channel reads as 0)
// Exposure (a factor), then the filmic curve of K. Narkowicz's ACES fit
// (2015), then the sRGB transfer function (IEC 61966-2-1).
void write_png(const std::string &path, const Image &img, float exposure = 1.0f);
uint8_t tonemap_srgb8(float linear);

}  // namespace minipt
