#pragma once

// Option parsing and table output shared by `fbsdf make` and `fbsdf convert`.

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <string>
#include <vector>

#include <fourierbsdf/io/fbsdf.hpp>
#include <fourierbsdf/io/scatfun.hpp>

namespace fbsdf_tool {

struct UsageError {
    std::string message;
};

// A subcommand's exit status: run(argc, argv)'s, or 2 with the usage error
// and a pointer to --help, or 1 with any other error's message. `name` is
// how the command is typed ("fbsdf make").
template <typename Run>
int run_command(const char *name, Run run, int argc, char **argv) {
    try {
        return run(argc, argv);
    } catch (const UsageError &e) {
        std::fprintf(stderr, "%s: %s\n(see %s --help)\n", name, e.message.c_str(), name);
        return 2;
    } catch (const std::exception &e) {
        std::fprintf(stderr, "%s: %s\n", name, e.what());
        return 1;
    }
}

inline double parse_number(const std::string &option, const std::string &text) {
    errno = 0;
    char *end = nullptr;
    double v = std::strtod(text.c_str(), &end);
    if (text.empty() || *end != '\0' || errno == ERANGE || !std::isfinite(v))
        throw UsageError{option + ": expected a number, got '" + text + "'"};
    return v;
}

inline int parse_int(const std::string &option, const std::string &text) {
    double v = parse_number(option, text);
    // (Range first: casting a double beyond int's range is undefined.)
    if (!(std::fabs(v) <= 2147483647.0) || v != double(int(v)))
        throw UsageError{option + ": expected an integer, got '" + text + "'"};
    return int(v);
}

// --floor X: the floor of a pair's truncation reference, a share of its
// lobe's (docs/format.md section 7), in [0, 1]. make and convert take it alike.
inline double parse_floor(const std::string &text) {
    const double v = parse_number("--floor", text);
    if (!(v >= 0.0 && v <= 1.0))
        throw UsageError{"--floor: expected a value in [0, 1], got '" + text + "'"};
    return v;
}

// --max-orders "K,L": integers K >= 0, L >= 1 (range first: casting a
// double beyond int's range is undefined). make and convert take it alike.
inline void parse_max_orders(const std::vector<double> &m, int &K, int &L) {
    if (!(m[0] >= 0 && m[0] <= 1e9 && m[1] >= 1 && m[1] <= 1e9) || m[0] != double(int(m[0])) ||
        m[1] != double(int(m[1])))
        throw UsageError{"--max-orders: expected integers K >= 0, L >= 1"};
    K = int(m[0]);
    L = int(m[1]);
}

// "a,b,c" (or one value, repeated `count` times).
inline std::vector<double> parse_list(const std::string &option, const std::string &text,
                                      size_t count) {
    std::vector<double> v;
    size_t start = 0;
    for (;;) {
        size_t comma = text.find(',', start);
        v.push_back(parse_number(option, text.substr(start, comma - start)));
        if (comma == std::string::npos)
            break;
        start = comma + 1;
    }
    if (v.size() == 1)
        v.assign(count, v[0]);
    if (v.size() != count)
        throw UsageError{option + ": expected 1 or " + std::to_string(count) +
                         " comma-separated values, got '" + text + "'"};
    return v;
}

inline fbsdf::Precision parse_precision(const std::string &text) {
    if (text == "f32")
        return fbsdf::Precision::f32;
    if (text == "f16")
        return fbsdf::Precision::f16;
    throw UsageError{"--precision: expected f32 or f16, got '" + text + "'"};
}

enum class Format { fbsdf, scatfun };

inline Format parse_format(const std::string &text) {
    if (text == "fbsdf")
        return Format::fbsdf;
    if (text == "scatfun")
        return Format::scatfun;
    throw UsageError{"--format: expected fbsdf or scatfun, got '" + text + "'"};
}

// Default format from the extension: .bsdf is SCATFUN, anything else .fbsdf.
inline Format format_for_path(const std::string &path) {
    const std::string ext = ".bsdf";
    bool bsdf = path.size() >= ext.size() && path.compare(path.size() - ext.size(), ext.size(),
                                                          ext) == 0;
    return bsdf ? Format::scatfun : Format::fbsdf;
}

inline std::string format_label(Format f, const fbsdf::Table &t, fbsdf::Precision p) {
    if (f == Format::scatfun)
        return std::string("SCATFUN v") + (t.anisotropic() ? "2" : "1");
    return std::string(".fbsdf ") + fbsdf::precision_name(p);
}

// `grid`: an .fbsdf file also stores the table's sampling grid (GRID,
// docs/format.md section 5.7), which loading then reads instead of building.
inline void write_table(const fbsdf::Table &t, const std::string &path, Format f,
                        fbsdf::Precision p, bool sampling_tables, bool grid) {
    if (f == Format::scatfun) {
        if (p == fbsdf::Precision::f16)
            throw UsageError{"--precision f16: SCATFUN files store float32 coefficients"};
        fbsdf::save_scatfun(t, path);
    } else {
        fbsdf::FbsdfOptions o;
        o.precision = p;
        o.sampling_tables = sampling_tables;
        o.sampling_grid = grid;
        fbsdf::save_fbsdf(t, path, o);
    }
}

inline unsigned long long file_bytes(const std::string &path) {
    std::ifstream in(path, std::ios::binary | std::ios::ate);
    return in ? static_cast<unsigned long long>(in.tellg()) : 0ull;
}

}  // namespace fbsdf_tool
