// The fbsdf command-line tool: inspect a table, evaluate it and sample it from
// scripts. The line formats of `eval` and `sample` are a stable interface
// (README.md, "The fbsdf tool"): extend them only compatibly.

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <fourierbsdf/fourierbsdf.hpp>

#include "commands.hpp"

namespace {

struct Vec {
    double x = 0, y = 0, z = 0;
};

int usage(std::FILE *out) {
    std::fprintf(out,
                 "usage: fbsdf COMMAND [options]\n"
                 "\n"
                 "  info FILE [--json]            describe a table (SCATFUN v1/v2 or .fbsdf)\n"
                 "  eval FILE [--radiance-scale]  read 'wix wiy wiz wox woy woz' lines from stdin,\n"
                 "                                print the C values (R G B if C = 3) and the pdf\n"
                 "  sample FILE                   read 'wix wiy wiz u1 u2' lines from stdin,\n"
                 "                                print 'wox woy woz pdf w_1 .. w_C'\n"
                 "                                (eval, sample: the density of the table's own\n"
                 "                                sampling grid; --fourier: the two-step Fourier\n"
                 "                                density, docs/sampling.md; --grid: the default)\n"
                 "  make MODEL [options] -o OUT   project an analytic BSDF (fbsdf make --help)\n"
                 "  convert IN OUT [options]      truncate / convert a table (fbsdf convert --help)\n"
                 "  version                       print the library version\n"
                 "\n"
                 "Directions: local frame, z = normal, both pointing away from the surface.\n"
                 "Values are f * |cos theta_o| as stored in the table.\n");
    return out == stdout ? 0 : 2;
}

int fail(const std::string &msg) {
    std::fprintf(stderr, "fbsdf: %s\n", msg.c_str());
    return 1;
}

// The file's own description, read from its first bytes.
struct FileKind {
    std::string format = "unknown";
    int version = 0;
    unsigned long long bytes = 0;
};

FileKind file_kind(const std::string &path) {
    FileKind k;
    std::ifstream in(path, std::ios::binary | std::ios::ate);
    if (!in)
        return k;
    k.bytes = static_cast<unsigned long long>(in.tellg());
    in.seekg(0);
    char head[8] = {};
    in.read(head, 8);
    if (in.gcount() == 8 && std::memcmp(head, "SCATFUN", 7) == 0) {
        k.format = "SCATFUN";
        k.version = static_cast<unsigned char>(head[7]);
    } else if (fbsdf::is_fbsdf_file(path)) {
        k.format = "fbsdf";
        k.version = fbsdf::read_fbsdf_header(path).version_major;
    }
    return k;
}

std::string json_escape(const std::string &s) {
    std::string r;
    for (char c : s) {
        unsigned char u = static_cast<unsigned char>(c);
        if (c == '"' || c == '\\') {
            r += '\\';
            r += c;
        } else if (u < 0x20) {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\u%04x", u);
            r += buf;
        } else {
            r += c;
        }
    }
    return r;
}

// Number of (mu_i, mu_o) pairs that hold at least one coefficient.
size_t nonempty_pairs(const fbsdf::Table &t) {
    size_t count = 0;
    for (int i = 0; i < t.node_count(); ++i)
        for (int o = 0; o < t.node_count(); ++o)
            count += t.pair(i, o).ms > 0 && t.pair(i, o).md > 0;
    return count;
}

int cmd_info(int argc, char **argv) {
    std::string path;
    bool json = false;
    for (int a = 1; a < argc; ++a) {
        std::string arg = argv[a];
        if (arg == "--json")
            json = true;
        else if (path.empty() && (arg.empty() || arg[0] != '-'))
            path = arg;
        else
            return fail("info: unexpected argument '" + arg + "'");
    }
    if (path.empty())
        return fail("info: expected a FILE");
    fbsdf::Table t = fbsdf::Table::load(path);
    FileKind k = file_kind(path);
    const auto &d = t.data();
    // Every (mu_i, mu_o) node pair (an .fbsdf table keeps no pair list).
    const size_t all_pairs = size_t(t.node_count()) * size_t(t.node_count());
    const char *kind = t.anisotropic() ? "anisotropic" : "isotropic";
    // The default sampling grid: read from the file's GRID section
    // (docs/format.md section 5.7), built at load, or none (beyond its limits).
    const char *grid = !t.has_sampling_grid()     ? "none"
                       : t.sampling_grid_stored() ? "stored"
                                                  : "built";
    if (json) {
        std::printf("{\n");
        std::printf("  \"file\": \"%s\",\n", json_escape(path).c_str());
        std::printf("  \"format\": \"%s\",\n", k.format.c_str());
        std::printf("  \"version\": %d,\n", k.version);
        std::printf("  \"kind\": \"%s\",\n", kind);
        std::printf("  \"nodes\": %d,\n", t.node_count());
        std::printf("  \"max_order_s\": %d,\n", t.max_order_s());
        std::printf("  \"max_order_d\": %d,\n", t.max_order_d());
        std::printf("  \"channels\": %d,\n", t.channels());
        std::printf("  \"eta\": %.9g,\n", double(t.eta()));
        std::printf("  \"alpha\": [%.9g, %.9g],\n", double(d.alpha[0]), double(d.alpha[1]));
        std::printf("  \"pairs\": %zu,\n", all_pairs);
        std::printf("  \"nonempty_pairs\": %zu,\n", nonempty_pairs(t));
        std::printf("  \"coefficients\": %zu,\n", t.coeff_count());
        std::printf("  \"coefficient_storage\": \"%s\",\n", t.f16() ? "f16" : "f32");
        std::printf("  \"bytes\": %llu,\n", k.bytes);
        std::printf("  \"memory_bytes\": %zu,\n", t.memory_bytes());
        std::printf("  \"sampling_grid\": \"%s\",\n", grid);
        std::printf("  \"sampling_grid_bytes\": %zu,\n", t.sampling_grid_bytes());
        std::printf("  \"scatfun_bytes\": %llu,\n",
                    static_cast<unsigned long long>(fbsdf::scatfun_bytes(t)));
        std::printf("  \"fbsdf_bytes\": [%llu, %llu],\n",
                    static_cast<unsigned long long>(fbsdf::fbsdf_bytes(t, fbsdf::Precision::f32)),
                    static_cast<unsigned long long>(fbsdf::fbsdf_bytes(t, fbsdf::Precision::f16)));
        std::printf("  \"metadata\": \"%s\"\n", json_escape(t.metadata()).c_str());
        std::printf("}\n");
    } else {
        std::printf("file          %s\n", path.c_str());
        std::printf("format        %s version %d\n", k.format.c_str(), k.version);
        std::printf("kind          %s\n", kind);
        std::printf("nodes         %d\n", t.node_count());
        std::printf("max orders    %d in phi_s (|s| <= K), %d in phi_d\n", t.max_order_s(),
                    t.max_order_d());
        std::printf("channels      %d%s\n", t.channels(), t.channels() == 3 ? " (Y, R, B)" : " (Y)");
        std::printf("eta           %.9g\n", double(t.eta()));
        std::printf("alpha         %.9g %.9g\n", double(d.alpha[0]), double(d.alpha[1]));
        std::printf("pairs         %zu (%zu non-empty)\n", all_pairs, nonempty_pairs(t));
        std::printf("coefficients  %zu\n", t.coeff_count());
        std::printf("storage       %s in memory\n", t.f16() ? "f16 (binary16)" : "f32");
        std::printf("bytes         %llu (file), %zu (in memory)\n", k.bytes, t.memory_bytes());
        std::printf("sampling grid %zu bytes in memory, %s\n", t.sampling_grid_bytes(),
                    grid[0] == 's' ? "read from the file" : grid[0] == 'b' ? "built at load"
                                                                           : "none");
        std::printf("same table    %llu as SCATFUN v%d, %llu as .fbsdf f32, %llu as .fbsdf f16\n",
                    static_cast<unsigned long long>(fbsdf::scatfun_bytes(t)),
                    t.anisotropic() ? 2 : 1,
                    static_cast<unsigned long long>(fbsdf::fbsdf_bytes(t, fbsdf::Precision::f32)),
                    static_cast<unsigned long long>(fbsdf::fbsdf_bytes(t, fbsdf::Precision::f16)));
        if (!t.metadata().empty())
            std::printf("metadata      %s\n", t.metadata().c_str());
    }
    return 0;
}

// Parses exactly `n` numbers from a line; false on too few, too many or junk,
// on a number beyond double's range (1e999; "inf" and "nan" as written are
// numbers, which the queries answer with zeros) and on a NUL inside the line.
bool parse_numbers(const std::string &line, int n, double *out) {
    const char *p = line.c_str();
    for (int k = 0; k < n; ++k) {
        char *end = nullptr;
        errno = 0;
        out[k] = std::strtod(p, &end);
        if (end == p || (errno == ERANGE && std::isinf(out[k])))
            return false;
        p = end;
    }
    while (*p == ' ' || *p == '\t' || *p == '\r')
        ++p;
    return *p == '\0' && size_t(p - line.c_str()) == line.size();
}

bool skip_line(const std::string &line) {
    size_t first = line.find_first_not_of(" \t\r");
    return first == std::string::npos || line[first] == '#';
}

// Loads FILE (argv[1]) and parses the flags of eval / sample.
struct QueryArgs {
    std::string path;
    bool radiance_scale = false;
    bool fourier = false;  // --fourier: the Fourier density (else the table's grid)
};

bool parse_query_args(const char *cmd, int argc, char **argv, bool allow_scale, QueryArgs &q,
                      int &status) {
    for (int a = 1; a < argc; ++a) {
        std::string arg = argv[a];
        if (allow_scale && arg == "--radiance-scale")
            q.radiance_scale = true;
        else if (arg == "--fourier")
            q.fourier = true;
        else if (arg == "--grid")  // the default; accepted as before
            q.fourier = false;
        else if (q.path.empty() && (arg.empty() || arg[0] != '-'))
            q.path = arg;
        else {
            status = fail(std::string(cmd) + ": unexpected argument '" + arg + "'");
            return false;
        }
    }
    if (q.path.empty()) {
        status = fail(std::string(cmd) + ": expected a FILE");
        return false;
    }
    return true;
}

// Reads stdin line by line (blank and '#' lines skipped); each line must hold
// exactly N numbers, handed to `query`. A malformed line stops with an error.
template <int N, typename F>
int for_each_line(const char *cmd, const char *fields, F query) {
    std::string line;
    long lineno = 0;
    while (std::getline(std::cin, line)) {
        ++lineno;
        if (skip_line(line))
            continue;
        double v[N];
        if (!parse_numbers(line, N, v))
            return fail(std::string(cmd) + ": stdin line " + std::to_string(lineno) + ": expected " +
                        std::to_string(N) + " numbers '" + fields + "'");
        query(v);
    }
    return 0;
}

int cmd_eval(int argc, char **argv) {
    QueryArgs q;
    int status = 0;
    if (!parse_query_args("eval", argc, argv, true, q, status))
        return status;
    fbsdf::Table t = fbsdf::Table::load(q.path);
    fbsdf::BSDF<double> bsdf(t, q.fourier ? fbsdf::Density::fourier : fbsdf::Density::grid);
    const int C = t.channels();
    return for_each_line<6>("eval", "wix wiy wiz wox woy woz", [&](const double *v) {
        Vec wi{v[0], v[1], v[2]}, wo{v[3], v[4], v[5]};
        fbsdf::EvalPdf<double> ep = bsdf.eval_pdf(wi, wo);
        double scale = q.radiance_scale ? bsdf.radiance_scale(wi, wo) : 1.0;
        for (int c = 0; c < C; ++c)
            std::printf("%.9g ", ep.value[c] * scale);
        std::printf("%.9g\n", ep.pdf);
    });
}

int cmd_sample(int argc, char **argv) {
    QueryArgs q;
    int status = 0;
    if (!parse_query_args("sample", argc, argv, false, q, status))
        return status;
    fbsdf::Table t = fbsdf::Table::load(q.path);
    fbsdf::BSDF<double> bsdf(t, q.fourier ? fbsdf::Density::fourier : fbsdf::Density::grid);
    const int C = t.channels();
    return for_each_line<5>("sample", "wix wiy wiz u1 u2", [&](const double *v) {
        Vec wi{v[0], v[1], v[2]};
        fbsdf::BSDFSample<double, Vec> s = bsdf.sample(wi, v[3], v[4]);
        if (!s.valid) {
            std::printf("0 0 0 0");
            for (int c = 0; c < C; ++c)
                std::printf(" 0");
            std::printf("\n");
            return;
        }
        std::printf("%.9g %.9g %.9g %.9g", s.wo.x, s.wo.y, s.wo.z, s.pdf);
        for (int c = 0; c < C; ++c)
            std::printf(" %.9g", s.weight[c]);
        std::printf("\n");
    });
}

#if !defined(FBSDF_TOOL_HAS_MAKE) || !defined(FBSDF_TOOL_HAS_CONVERT)
int missing(const char *cmd) { return fail(std::string(cmd) + ": not built into this fbsdf"); }
#endif

}  // namespace

int main(int argc, char **argv) {
    if (argc < 2)
        return usage(stderr);
    std::string cmd = argv[1];
    try {
        if (cmd == "info")
            return cmd_info(argc - 1, argv + 1);
        if (cmd == "eval")
            return cmd_eval(argc - 1, argv + 1);
        if (cmd == "sample")
            return cmd_sample(argc - 1, argv + 1);
        if (cmd == "make")
#ifdef FBSDF_TOOL_HAS_MAKE
            return fbsdf_make_main(argc - 1, argv + 1);
#else
            return missing("make");
#endif
        if (cmd == "convert")
#ifdef FBSDF_TOOL_HAS_CONVERT
            return fbsdf_convert_main(argc - 1, argv + 1);
#else
            return missing("convert");
#endif
        if (cmd == "version" || cmd == "--version") {
            std::printf("fbsdf %s\n", FBSDF_VERSION_STRING);
            return 0;
        }
        if (cmd == "help" || cmd == "--help" || cmd == "-h")
            return usage(stdout);
    } catch (const std::exception &e) {
        return fail(e.what());
    }
    std::fprintf(stderr, "fbsdf: unknown command '%s'\n\n", cmd.c_str());
    return usage(stderr);
}
