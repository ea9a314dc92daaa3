#include "image_io.hpp"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>
#include <png.h>

#include <csetjmp>
#include <cstdio>
#include <memory>
#include <stdexcept>

namespace minipt {

void write_exr(const std::string &path, const Image &img) {
    try {
        Imf::Header header(img.width, img.height);
        const char *names[3] = {"R", "G", "B"};
        for (const char *c : names) header.channels().insert(c, Imf::Channel(Imf::FLOAT));
        Imf::OutputFile file(path.c_str(), header);
        Imf::FrameBuffer fb;
        const size_t xs = sizeof(Color), ys = sizeof(Color) * size_t(img.width);
        char *base = const_cast<char *>(reinterpret_cast<const char *>(img.pixels.data()));
        for (int c = 0; c < 3; ++c)
            fb.insert(names[c], Imf::Slice(Imf::FLOAT, base + c * sizeof(float), xs, ys));
        file.setFrameBuffer(fb);
        file.writePixels(img.height);
    } catch (const std::exception &e) {
        throw std::runtime_error(path + ": cannot write OpenEXR image: " + e.what());
    }
}

Image read_exr(const std::string &path) {
    Image img;
    try {
        Imf::InputFile file(path.c_str());
        const Imath::Box2i dw = file.header().dataWindow();
        img.width = dw.max.x - dw.min.x + 1;
        img.height = dw.max.y - dw.min.y + 1;
        if (img.width <= 0 || img.height <= 0 || img.width > 65536 || img.height > 65536)
            throw std::runtime_error("data window: unsupported size");
        img.pixels.assign(size_t(img.width) * size_t(img.height), Color(0.0f));
        Imf::FrameBuffer fb;
        const size_t xs = sizeof(Color), ys = sizeof(Color) * size_t(img.width);
        // The slice base is the address of pixel (0, 0), which the data window may not contain.
        char *base = reinterpret_cast<char *>(img.pixels.data()) -
                     ptrdiff_t(dw.min.x) * ptrdiff_t(xs) -
                     ptrdiff_t(dw.min.y) * ptrdiff_t(ys);
        const char *names[3] = {"R", "G", "B"};
        for (int c = 0; c < 3; ++c)
            fb.insert(names[c],
                      Imf::Slice(Imf::FLOAT, base + c * sizeof(float), xs, ys, 1, 1, 0.0));
        file.setFrameBuffer(fb);
        file.readPixels(dw.min.y, dw.max.y);
    } catch (const std::exception &e) {
        throw std::runtime_error(path + ": cannot read OpenEXR image: " + e.what());
    }
    return img;
}

uint8_t tonemap_srgb8(float x) {
    if (!(x > 0.0f))
        return 0;  // also NaN
    const float a = x * (2.51f * x + 0.03f), b = x * (2.43f * x + 0.59f) + 0.14f;
    const float t = std::min(1.0f, a / b);
    const float s = t <= 0.0031308f ? 12.92f * t : 1.055f * std::pow(t, 1.0f / 2.4f) - 0.055f;
    return uint8_t(std::min(255.0f, std::max(0.0f, s * 255.0f + 0.5f)));
}

namespace {

struct PngState {
    std::FILE *file = nullptr;
    png_structp png = nullptr;
    png_infop info = nullptr;
    ~PngState() {
        if (png)
            png_destroy_write_struct(&png, info ? &info : nullptr);
        if (file)
            std::fclose(file);
    }
};

// libpng reports errors by longjmp; keep this frame free of C++ objects with destructors.
bool png_write_rows(png_structp png, png_infop info, int w, int h, png_bytepp rows) {
    if (setjmp(png_jmpbuf(png)))
        return false;
    png_set_IHDR(png, info, png_uint_32(w), png_uint_32(h), 8, PNG_COLOR_TYPE_RGB,
                 PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_set_sRGB(png, info, PNG_sRGB_INTENT_PERCEPTUAL);
    png_write_info(png, info);
    png_write_image(png, rows);
    png_write_end(png, nullptr);
    return true;
}

}  // namespace

void write_png(const std::string &path, const Image &img, float exposure) {
    std::vector<uint8_t> bytes(size_t(img.width) * size_t(img.height) * 3);
    for (size_t k = 0; k < img.pixels.size(); ++k)
        for (int c = 0; c < 3; ++c)
            bytes[3 * k + size_t(c)] = tonemap_srgb8(exposure * img.pixels[k][c]);
    std::vector<png_bytep> rows(size_t(img.height));
    for (int y = 0; y < img.height; ++y)
        rows[size_t(y)] = bytes.data() + size_t(y) * size_t(img.width) * 3;

    PngState s;
    s.file = std::fopen(path.c_str(), "wb");
    if (!s.file)
        throw std::runtime_error(path + ": cannot open for writing");
    s.png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
    if (s.png)
        s.info = png_create_info_struct(s.png);
    if (!s.png || !s.info)
        throw std::runtime_error(path + ": libpng initialisation failed");
    png_init_io(s.png, s.file);
    if (!png_write_rows(s.png, s.info, img.width, img.height, rows.data()))
        throw std::runtime_error(path + ": libpng failed while writing");
}

}  // namespace minipt
