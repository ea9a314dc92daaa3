// `fbsdf convert IN OUT [options]`: re-truncate, drop channels, change the
// precision or the format of a table (docs/format.md section 7).

#include <cstdio>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include <fourierbsdf/io/fbsdf.hpp>
#include <fourierbsdf/io/load.hpp>
#include <fourierbsdf/build/truncate.hpp>
#include <fourierbsdf/version.hpp>

#include "commands.hpp"
#include "table_output.hpp"

namespace {

using fbsdf_tool::UsageError;

const char *kConvertUsage =
    "usage: fbsdf convert IN OUT [--tolerance t] [--floor X] [--max-orders K,L]\n"
    "                            [--channels 1|3] [--precision f32|f16]\n"
    "                            [--format fbsdf|scatfun] [--sampling-tables] [--no-grid]\n"
    "                            [--quiet]\n"
    "\n"
    "  IN                   SCATFUN v1 / v2 or .fbsdf\n"
    "  --tolerance t        cut each pair to truncation error t (relative to the pair's\n"
    "                       own peak, at least X of its lobe's: docs/format.md\n"
    "                       section 7; default: keep every non-zero term)\n"
    "  --floor X            that floor, a share in [0, 1] of the lobe's reference\n"
    "                       (default 1e-2)\n"
    "  --max-orders K,L     keep at most |s| <= K and d < L\n"
    "  --channels 1|3       1 keeps the luminance Y only\n"
    "  --precision f32|f16  coefficient precision of .fbsdf output (default f32)\n"
    "  --format fbsdf|scatfun   (default from OUT: .bsdf is SCATFUN, else .fbsdf);\n"
    "                       SCATFUN output is version 1 for isotropic tables, else 2\n"
    "  --sampling-tables    store the sampling tables in the .fbsdf file\n"
    "  --no-grid            do not store the sampling grid in the .fbsdf file (loading\n"
    "                       then builds it: docs/format.md section 5.7)\n"
    "Prints coefficients and bytes before and after and the error introduced: the\n"
    "largest sum over a pair's terms of |A_in - A_out|, which bounds the change of\n"
    "the value at every azimuth of that node pair (docs/format.md section 7).\n";

std::string describe_input(const std::string &path) {
    if (fbsdf::is_fbsdf_file(path)) {
        fbsdf::FbsdfHeader h = fbsdf::read_fbsdf_header(path);
        return std::string(".fbsdf ") + fbsdf::precision_name(h.precision());
    }
    std::FILE *f = std::fopen(path.c_str(), "rb");
    unsigned char head[8] = {};
    size_t got = f ? std::fread(head, 1, 8, f) : 0;
    if (f)
        std::fclose(f);
    return got == 8 ? "SCATFUN v" + std::to_string(head[7]) : "?";
}

// The metadata as a JSON object with a "conversion" member recording what
// this run did (docs/format.md section 5.6).
std::string with_conversion(const std::string &metadata, const std::string &in_path,
                            const std::string &in_label, const fbsdf::RetruncateOptions &opt,
                            fbsdf::Precision precision) {
    std::string json = fbsdf::detail::metadata_json(metadata);
    size_t end = json.find_last_of('}');
    std::string body = json.substr(0, end);
    size_t last = body.find_last_not_of(" \t\r\n");
    const bool empty = last == std::string::npos || body[last] == '{';
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "\"conversion\": {\"generator\": \"fbsdf convert\", \"version\": \"%s\", "
                  "\"tolerance\": %.9g, \"reference_floor\": %.9g, \"max_orders\": [%d, %d], "
                  "\"precision\": \"%s\", ",
                  FBSDF_VERSION_STRING, opt.tolerance, opt.floor, opt.max_order_s, opt.max_order_d,
                  fbsdf::precision_name(precision));
    std::string source = fbsdf::json::quote(in_path);
    size_t bad = 0;
    if (!fbsdf::json::valid_utf8(in_path, bad))
        source = "\"?\"";
    return body.substr(0, last + 1) + (empty ? "" : ", ") + buf + "\"source\": " + source +
           ", \"source_format\": " + fbsdf::json::quote(in_label) + "}}";
}

int run(int argc, char **argv) {
    std::vector<std::string> pos;
    fbsdf::RetruncateOptions opt;
    fbsdf::Precision precision = fbsdf::Precision::f32;
    fbsdf_tool::Format format = fbsdf_tool::Format::fbsdf;
    bool have_format = false, sampling = false, quiet = false, grid = true;
    for (int k = 1; k < argc; ++k) {
        const std::string arg = argv[k];
        auto value = [&]() -> std::string {
            if (k + 1 >= argc)
                throw UsageError{arg + ": expected a value"};
            return argv[++k];
        };
        if (arg == "--help" || arg == "-h") {
            std::fputs(kConvertUsage, stdout);
            return 0;
        } else if (arg == "--tolerance") {
            opt.tolerance = fbsdf_tool::parse_number(arg, value());
            if (!(opt.tolerance >= 0.0 && opt.tolerance < 1.0))
                throw UsageError{"--tolerance: expected a value in [0, 1)"};
        } else if (arg == "--floor") {
            opt.floor = fbsdf_tool::parse_floor(value());
        } else if (arg == "--max-orders") {
            fbsdf_tool::parse_max_orders(fbsdf_tool::parse_list(arg, value(), 2),
                                         opt.max_order_s, opt.max_order_d);
        } else if (arg == "--channels") {
            opt.channels = fbsdf_tool::parse_int(arg, value());
            if (opt.channels != 1 && opt.channels != 3)
                throw UsageError{"--channels: expected 1 or 3"};
        } else if (arg == "--precision") {
            precision = fbsdf_tool::parse_precision(value());
        } else if (arg == "--format") {
            format = fbsdf_tool::parse_format(value());
            have_format = true;
        } else if (arg == "--sampling-tables") {
            sampling = true;
        } else if (arg == "--no-grid") {
            grid = false;
        } else if (arg == "--quiet") {
            quiet = true;
        } else if (!arg.empty() && arg[0] == '-') {
            throw UsageError{"unexpected option '" + arg + "'"};
        } else {
            pos.push_back(arg);
        }
    }
    if (pos.size() != 2)
        throw UsageError{"expected IN and OUT"};
    const std::string &in_path = pos[0], &out_path = pos[1];
    std::error_code ec;
    if (in_path == out_path ||
        (std::filesystem::exists(out_path, ec) && std::filesystem::equivalent(in_path, out_path, ec)))
        throw UsageError{"IN and OUT must differ (they name the same file)"};
    if (!have_format)
        format = fbsdf_tool::format_for_path(out_path);

    const std::string in_label = describe_input(in_path);
    // (The input and the file read back are only measured, never sampled:
    // no grid. The one stored is built for `cut`, the table written.)
    fbsdf::LoadOptions measured;
    measured.sampling_grid = false;
    fbsdf::LoadOptions to_write;
    to_write.sampling_grid = grid && format == fbsdf_tool::Format::fbsdf;
    fbsdf::Table in = fbsdf::Table::load(in_path, measured);
    if (opt.channels == 3 && in.channels() == 1)
        throw UsageError{"--channels 3: " + in_path + " has one channel"};
    const std::vector<double> peaks = fbsdf::table_peaks(in);
    fbsdf::TableData data = fbsdf::retruncate(in, opt, peaks);
    data.metadata = with_conversion(data.metadata, in_path, in_label, opt, precision);
    fbsdf::Table cut = fbsdf::Table::from_data(std::move(data), out_path, to_write);
    fbsdf_tool::write_table(cut, out_path, format, precision, sampling, grid);
    // Measure what was written: read the file back.
    fbsdf::Table out = fbsdf::Table::load(out_path, measured);
    const fbsdf::ConversionError err = fbsdf::conversion_error(in, out, peaks, opt.floor);
    if (!quiet) {
        const unsigned long long b0 = fbsdf_tool::file_bytes(in_path),
                                 b1 = fbsdf_tool::file_bytes(out_path);
        std::printf("fbsdf convert: %s (%s) -> %s (%s)\n", in_path.c_str(), in_label.c_str(),
                    out_path.c_str(), fbsdf_tool::format_label(format, out, precision).c_str());
        std::printf("  channels      %d -> %d\n", in.channels(), out.channels());
        std::printf("  max orders    K %d -> %d, md %d -> %d\n", in.max_order_s(),
                    out.max_order_s(), in.max_order_d(), out.max_order_d());
        std::printf("  coefficients  %zu -> %zu\n", in.coeff_count(), out.coeff_count());
        std::printf("  bytes         %llu -> %llu (%.3fx)\n", b0, b1,
                    b0 ? double(b1) / double(b0) : 0.0);
        std::printf("  error         %.3g of the pair reference (max relative), %.3g absolute\n",
                    err.max_relative, err.max_absolute);
    }
    return 0;
}

}  // namespace

int fbsdf_convert_main(int argc, char **argv) {
    return fbsdf_tool::run_command("fbsdf convert", run, argc, argv);
}
