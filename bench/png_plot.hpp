#pragma once

// A tiny log-log line plotter writing PNG through libpng, for the plots
// under bench/results (no plotting package is needed). Text uses a built-in
// 5 x 7 upper-case bitmap font drawn at twice its size; lower-case letters
// are drawn as upper case.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include <png.h>

namespace bench {

struct Series {
    std::string label;
    int colour = 0;
    bool dashed = false;
    bool legend = true;
    std::vector<std::pair<double, double>> points;  // (x, y), both > 0
};

namespace detail {

// 5 x 7 glyphs, one string of 35 characters per glyph ('#' = ink), rows top
// to bottom.
struct Glyph {
    char c;
    const char *rows;
};

inline const Glyph *font() {
    static const Glyph g[] = {
        {'A', ".###.#...##...#######...##...##...#"}, {'B', "####.#...#####.#...##...##...#####."},
        {'C', ".###.#...##....#....#....#...#.###."}, {'D', "####.#...##...##...##...##...#####."},
        {'E', "######....####.#....#....#....#####"}, {'F', "######....####.#....#....#....#...."},
        {'G', ".###.#...##....#.####...##...#.####"}, {'H', "#...##...#######...##...##...##...#"},
        {'I', ".###...#....#....#....#....#...###."}, {'J', "..###...#....#....#....#.#..#..##.."},
        {'K', "#...##..#.#.#..##...#.#..#..#.#...#"}, {'L', "#....#....#....#....#....#....#####"},
        {'M', "#...###.###.#.##...##...##...##...#"}, {'N', "#...###..##.#.##..###...##...##...#"},
        {'O', ".###.#...##...##...##...##...#.###."}, {'P', "####.#...##...#####.#....#....#...."},
        {'Q', ".###.#...##...##...##.#.##..#..##.#"}, {'R', "####.#...##...#####.#.#..#..#.#...#"},
        {'S', ".#####....#.....###.....#....#####."}, {'T', "#####..#....#....#....#....#....#.."},
        {'U', "#...##...##...##...##...##...#.###."}, {'V', "#...##...##...##...##...#.#.#...#.."},
        {'W', "#...##...##...##.#.##.#.##.#.#.#.#."}, {'X', "#...##...#.#.#...#...#.#.#...##...#"},
        {'Y', "#...##...#.#.#...#....#....#....#.."}, {'Z', "#####....#...#...#...#...#....#####"},
        {'0', ".###.#...##..###.#.###..##...#.###."}, {'1', "..#...##....#....#....#....#...###."},
        {'2', ".###.#...#....#...#...#...#...#####"}, {'3', "#####...#...#.....#.....##...#.###."},
        {'4', "...#...##..#.#.#..#.#####...#....#."}, {'5', "######....####.....#....##...#.###."},
        {'6', "..##..#...#....####.#...##...#.###."}, {'7', "#####....#...#...#...#....#....#..."},
        {'8', ".###.#...##...#.###.#...##...#.###."}, {'9', ".###.#...##...#.####....#...#..##.."},
        {'.', "..........................##...##.."}, {'-', "................###................"},
        {'+', ".......#....#..#####..#....#......."}, {'/', ".........#...#...#...#...#........."},
        {'(', "...#...#...#....#....#.....#.....#."}, {')', ".#.....#.....#....#....#...#...#..."},
        {',', ".....................##...#...#...."}, {':', ".......##...##.......##...##......."},
        {'_', "..............................#####"}, {'=', "..........#####.....#####.........."},
        {'%', "##...##..#...#...#...#...#..##...##"}, {'X', nullptr},
    };
    return g;
}

inline const char *glyph(char c) {
    if (c >= 'a' && c <= 'z')
        c = char(c - 'a' + 'A');
    for (const Glyph *g = font(); g->rows; ++g)
        if (g->c == c)
            return g->rows;
    return nullptr;
}

}  // namespace detail

class Plot {
public:
    Plot(std::string title, std::string xlabel, std::string ylabel)
        : title_(std::move(title)), xlabel_(std::move(xlabel)), ylabel_(std::move(ylabel)) {}
    void add(Series s) { series_.push_back(std::move(s)); }

    bool write(const std::string &path) {
        pix_.assign(size_t(kW) * kH * 3, 255);
        double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
        for (const auto &s : series_)
            for (auto &p : s.points)
                if (p.first > 0 && p.second > 0) {
                    x0 = std::min(x0, p.first);
                    x1 = std::max(x1, p.first);
                    y0 = std::min(y0, p.second);
                    y1 = std::max(y1, p.second);
                }
        if (!(x0 <= x1)) {
            x0 = y0 = 1;
            x1 = y1 = 10;
        }
        lx0_ = std::floor(std::log10(x0));
        lx1_ = std::max(lx0_ + 1, std::ceil(std::log10(x1)));
        ly0_ = std::floor(std::log10(y0));
        ly1_ = std::max(ly0_ + 1, std::ceil(std::log10(y1)));
        // Frame, decade grid and labels.
        for (double e = lx0_; e <= lx1_ + 1e-9; ++e) {
            int x = px(std::pow(10.0, e));
            line(x, kTop, x, kH - kBottom, 225, 225, 225, false, 1);
            std::string t = "1E" + std::to_string(int(e));
            text(x - int(t.size()) * 6, kH - kBottom + 8, t, 0, 0, 0);
        }
        for (double e = ly0_; e <= ly1_ + 1e-9; ++e) {
            int y = py(std::pow(10.0, e));
            line(kLeft, y, kW - kRight, y, 225, 225, 225, false, 1);
            std::string t = "1E" + std::to_string(int(e));
            text(kLeft - 8 - int(t.size()) * 12, y - 7, t, 0, 0, 0);
        }
        line(kLeft, kTop, kLeft, kH - kBottom, 0, 0, 0, false, 1);
        line(kLeft, kH - kBottom, kW - kRight, kH - kBottom, 0, 0, 0, false, 1);
        line(kLeft, kTop, kW - kRight, kTop, 0, 0, 0, false, 1);
        line(kW - kRight, kTop, kW - kRight, kH - kBottom, 0, 0, 0, false, 1);
        text(kLeft, 12, title_, 0, 0, 0);
        text(kLeft + (kW - kLeft - kRight) / 2 - int(xlabel_.size()) * 6, kH - 30, xlabel_, 0, 0, 0);
        text(8, kTop - 22, ylabel_, 0, 0, 0);
        int ly = kTop + 10;
        for (const auto &s : series_) {
            const unsigned char *c = colour(s.colour);
            auto pts = s.points;
            std::sort(pts.begin(), pts.end());
            for (size_t k = 0; k + 1 < pts.size(); ++k)
                line(px(pts[k].first), py(pts[k].second), px(pts[k + 1].first),
                     py(pts[k + 1].second), c[0], c[1], c[2], s.dashed, 2);
            for (auto &p : pts)
                box(px(p.first), py(p.second), 3, c[0], c[1], c[2]);
            if (s.legend) {
                line(kW - kRight + 12, ly + 7, kW - kRight + 40, ly + 7, c[0], c[1], c[2], false, 2);
                text(kW - kRight + 46, ly, s.label, c[0], c[1], c[2], 1);
                ly += 16;
            }
        }
        return save(path);
    }

private:
    static constexpr int kW = 1000, kH = 640, kLeft = 110, kRight = 250, kTop = 60, kBottom = 60;

    int px(double x) const {
        double t = (std::log10(x) - lx0_) / (lx1_ - lx0_);
        return kLeft + int(std::lround(t * (kW - kLeft - kRight)));
    }
    int py(double y) const {
        double t = (std::log10(y) - ly0_) / (ly1_ - ly0_);
        return kH - kBottom - int(std::lround(t * (kH - kTop - kBottom)));
    }
    static const unsigned char *colour(int i) {
        static const unsigned char pal[][3] = {{31, 119, 180}, {214, 39, 40}, {44, 160, 44},
                                               {148, 103, 189}, {255, 127, 14}, {23, 190, 207},
                                               {140, 86, 75}, {0, 0, 0}};
        return pal[size_t(i) % 8];
    }
    void set(int x, int y, unsigned char r, unsigned char g, unsigned char b) {
        if (x < 0 || y < 0 || x >= kW || y >= kH)
            return;
        unsigned char *p = &pix_[(size_t(y) * kW + x) * 3];
        p[0] = r;
        p[1] = g;
        p[2] = b;
    }
    void box(int x, int y, int h, unsigned char r, unsigned char g, unsigned char b) {
        for (int dy = -h; dy <= h; ++dy)
            for (int dx = -h; dx <= h; ++dx)
                set(x + dx, y + dy, r, g, b);
    }
    // Lines by stepping along the longer axis; dashes of 8 px on, 6 off.
    void line(int xa, int ya, int xb, int yb, unsigned char r, unsigned char g, unsigned char b,
              bool dashed, int width) {
        int n = std::max(std::abs(xb - xa), std::abs(yb - ya));
        for (int k = 0; k <= n; ++k) {
            if (dashed && (k % 14) >= 8)
                continue;
            double t = n ? double(k) / n : 0.0;
            int x = int(std::lround(xa + t * (xb - xa))), y = int(std::lround(ya + t * (yb - ya)));
            for (int dy = 0; dy < width; ++dy)
                for (int dx = 0; dx < width; ++dx)
                    set(x + dx, y + dy, r, g, b);
        }
    }
    void text(int x, int y, const std::string &s, unsigned char r, unsigned char g,
              unsigned char b, int scale = 2) {
        for (char ch : s) {
            if (const char *rows = detail::glyph(ch))
                for (int j = 0; j < 7; ++j)
                    for (int i = 0; i < 5; ++i)
                        if (rows[j * 5 + i] == '#')
                            for (int dy = 0; dy < scale; ++dy)
                                for (int dx = 0; dx < scale; ++dx)
                                    set(x + i * scale + dx, y + j * scale + dy, r, g, b);
            x += 6 * scale;
        }
    }
    bool save(const std::string &path) const {
        FILE *f = std::fopen(path.c_str(), "wb");
        if (!f)
            return false;
        png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
        png_infop info = png ? png_create_info_struct(png) : nullptr;
        if (!png || !info || setjmp(png_jmpbuf(png))) {
            png_destroy_write_struct(&png, info ? &info : nullptr);
            std::fclose(f);
            return false;
        }
        png_init_io(png, f);
        png_set_IHDR(png, info, kW, kH, 8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
                     PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
        png_write_info(png, info);
        for (int y = 0; y < kH; ++y)
            png_write_row(png, const_cast<png_bytep>(&pix_[size_t(y) * kW * 3]));
        png_write_end(png, nullptr);
        png_destroy_write_struct(&png, &info);
        return std::fclose(f) == 0;
    }

    std::string title_, xlabel_, ylabel_;
    std::vector<Series> series_;
    std::vector<unsigned char> pix_;
    double lx0_ = 0, lx1_ = 1, ly0_ = 0, ly1_ = 1;
};

}  // namespace bench
