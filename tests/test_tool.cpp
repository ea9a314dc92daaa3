// The fbsdf tool's command-line contracts (the line formats are a stable
// interface, README.md "The fbsdf tool"): `eval` prints C values
// then the pdf, `sample` prints wo, pdf and C weights (zeros on failure),
// `info --json` describes the table, errors exit non-zero. Runs the built
// executable (FBSDF_TOOL_PATH) on tables written by the tests.

#include <catch2/catch.hpp>

#ifdef FBSDF_TOOL_PATH

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "support/chi2.hpp"
#include "support/grid_checks.hpp"
#include "support/temp_dir.hpp"
#include "support/test_tables.hpp"

namespace test_tool {

using namespace fbsdf_test;

namespace {

// In the running test case's own folder (support/temp_dir.hpp): ctest runs
// the cases side by side, and names such as tool_eval_in.txt were written by
// several of them.
std::string out_path(const std::string &name) { return case_temp_path(name); }

// The whole text of a file ("" if it cannot be read).
std::string read_text(const std::string &path) {
    std::ifstream r(path);
    std::stringstream ss;
    ss << r.rdbuf();
    return ss.str();
}

// Runs `fbsdf ARGS < input`, returns the exit status and stdout. `tag` names
// the run's files within the test case (tool_stderr reads them back).
int run_tool(const std::string &tag, const std::string &args, const std::string &input,
             std::string &out) {
    std::string in = out_path("tool_" + tag + "_in.txt"), res = out_path("tool_" + tag + "_out.txt");
    std::ofstream(in) << input;
    std::string cmd = std::string("\"") + FBSDF_TOOL_PATH + "\" " + args + " < \"" + in + "\" > \"" +
                      res + "\" 2> \"" + res + ".err\"";
    int status = std::system(cmd.c_str());
    out = read_text(res);
    return status;
}

// The stderr of the last run_tool with this tag.
std::string tool_stderr(const std::string &tag) {
    return read_text(out_path("tool_" + tag + "_out.txt.err"));
}

std::vector<std::vector<double>> parse_lines(const std::string &text) {
    std::vector<std::vector<double>> rows;
    std::istringstream in(text);
    std::string line;
    while (std::getline(in, line)) {
        std::istringstream ls(line);
        std::vector<double> row;
        double v;
        while (ls >> v)
            row.push_back(v);
        rows.push_back(row);
    }
    return rows;
}

}  // namespace

TEST_CASE("fbsdf eval prints C values then the pdf, as the library computes them", "[tool]") {
    fbsdf::Table table = transmissive_table(3).table();
    std::string path = out_path("tool_trans.bsdf");
    fbsdf::save_scatfun(fbsdf::Table::from_data(table.copy_data()), path);
    fbsdf::Table loaded = fbsdf::Table::load(path);
    fbsdf::BSDF<double> b(loaded);
    std::mt19937_64 rng(21);
    std::ostringstream input;
    std::vector<std::pair<Vec3, Vec3>> q;
    for (int k = 0; k < 200; ++k) {
        Vec3 wi = direction<Vec3>(2 * uniform01<double>(rng) - 1, 2 * kPi * uniform01<double>(rng));
        Vec3 wo = direction<Vec3>(2 * uniform01<double>(rng) - 1, 2 * kPi * uniform01<double>(rng));
        q.push_back({wi, wo});
        char buf[256];
        std::snprintf(buf, sizeof buf, "%.17g %.17g %.17g %.17g %.17g %.17g\n", wi.x, wi.y, wi.z,
                      wo.x, wo.y, wo.z);
        input << buf;
        if (k == 10)
            input << "# a comment line\n\n";
    }
    for (bool scaled : {false, true}) {
        std::string out;
        REQUIRE(run_tool("eval", std::string("eval \"") + path + "\"" + (scaled ? " --radiance-scale" : ""),
                         input.str(), out) == 0);
        auto rows = parse_lines(out);
        REQUIRE(rows.size() == q.size());
        for (size_t k = 0; k < q.size(); ++k) {
            REQUIRE(rows[k].size() == 4);
            auto ep = b.eval_pdf(q[k].first, q[k].second);
            double s = scaled ? b.radiance_scale(q[k].first, q[k].second) : 1.0;
            for (int c = 0; c < 3; ++c)
                REQUIRE(rows[k][c] == Approx(ep.value[c] * s).epsilon(1e-8).margin(1e-300));
            REQUIRE(rows[k][3] == Approx(ep.pdf).epsilon(1e-8).margin(1e-300));
        }
    }
}

TEST_CASE("fbsdf sample prints wo, pdf and C weights, zeros on failure", "[tool]") {
    fbsdf::Table table = iso_reflection_table(1).table();
    std::string path = out_path("tool_iso.bsdf");
    fbsdf::save_scatfun(table, path);
    fbsdf::Table loaded = fbsdf::Table::load(path);
    fbsdf::BSDF<double> b(loaded);
    std::string input = "0 0 1 0.25 0.5\n0.3 0.1 0.9 0.7 0.1\nnan 0 1 0.5 0.5\n0 0 0 0.5 0.5\n";
    std::string out;
    REQUIRE(run_tool("sample", "sample \"" + path + "\"", input, out) == 0);
    auto rows = parse_lines(out);
    REQUIRE(rows.size() == 4);
    for (const auto &r : rows)
        REQUIRE(r.size() == 5);  // wo (3), pdf, one weight
    auto s = b.sample(Vec3{0.3, 0.1, 0.9}, 0.7, 0.1);
    REQUIRE(s.valid);
    CHECK(rows[1][0] == Approx(s.wo.x).margin(1e-8));
    CHECK(rows[1][1] == Approx(s.wo.y).margin(1e-8));
    CHECK(rows[1][2] == Approx(s.wo.z).margin(1e-8));
    CHECK(rows[1][3] == Approx(s.pdf).epsilon(1e-8));
    CHECK(rows[1][4] == Approx(s.weight[0]).epsilon(1e-8));
    CHECK(rows[0][3] > 0);
    for (int k = 2; k < 4; ++k)
        for (double v : rows[k])
            CHECK(v == 0.0);
}

TEST_CASE("fbsdf eval and sample use the table's grid, --fourier the Fourier density",
          "[tool]") {
    fbsdf::Table table = iso_reflection_table(1).table();
    std::string path = out_path("tool_iso_grid.bsdf");
    fbsdf::save_scatfun(table, path);
    fbsdf::Table loaded = fbsdf::Table::load(path);
    const fbsdf::BSDF<double> g(loaded), f(loaded, fbsdf::Density::fourier);
    REQUIRE(g.density() == fbsdf::Density::grid);
    const Vec3 wi{0.3, 0.1, 0.9};
    // The default, --grid (the default, as before) and --fourier: each the
    // density of the BSDF it names, in sample's pdf and in eval's.
    struct Case {
        const char *flag;
        const fbsdf::BSDF<double> *b;
    };
    for (const Case &c : {Case{"", &g}, Case{" --grid", &g}, Case{" --fourier", &f}}) {
        INFO("flag '" << c.flag << "'");
        auto s = c.b->sample(wi, 0.7, 0.1);
        REQUIRE(s.valid);
        char line[256];
        std::snprintf(line, sizeof line, "%.17g %.17g %.17g %.17g %.17g %.17g\n", wi.x, wi.y,
                      wi.z, s.wo.x, s.wo.y, s.wo.z);
        std::string out;
        REQUIRE(run_tool("sample", "sample \"" + path + "\"" + c.flag, "0.3 0.1 0.9 0.7 0.1\n",
                         out) == 0);
        auto rows = parse_lines(out);
        REQUIRE(rows.size() == 1);
        CHECK(rows[0][2] == Approx(s.wo.z).margin(1e-8));
        CHECK(rows[0][3] == Approx(s.pdf).epsilon(1e-8));
        REQUIRE(run_tool("eval", "eval \"" + path + "\"" + c.flag, line, out) == 0);
        rows = parse_lines(out);
        REQUIRE(rows.size() == 1);
        CHECK(rows[0][1] == Approx(c.b->pdf(wi, s.wo)).epsilon(1e-8));
    }
    // The two densities differ: the flag is not ignored.
    const auto s = g.sample(wi, 0.7, 0.1);
    CHECK(std::fabs(g.pdf(wi, s.wo) - f.pdf(wi, s.wo)) > 1e-6 * f.pdf(wi, s.wo));
}

TEST_CASE("fbsdf info --json describes the table, bad input exits non-zero", "[tool]") {
    fbsdf::Table table = aniso_reflection_table(3).table();
    std::string path = out_path("tool_aniso.bsdf");
    fbsdf::save_scatfun(table, path);
    std::string out;
    REQUIRE(run_tool("info", "info \"" + path + "\" --json", "", out) == 0);
    CHECK(out.find("\"nodes\": " + std::to_string(table.node_count())) != std::string::npos);
    CHECK(out.find("\"channels\": 3") != std::string::npos);
    CHECK(out.find("\"max_order_s\": " + std::to_string(table.max_order_s())) != std::string::npos);
    CHECK(out.find("\"version\": 2") != std::string::npos);
    CHECK(out.find("\"coefficient_storage\": \"f32\"") != std::string::npos);
    // An f16 .fbsdf file is held as binary16.
    const std::string f16_path = out_path("tool_aniso_f16.fbsdf");
    fbsdf::FbsdfOptions f16;
    f16.precision = fbsdf::Precision::f16;
    fbsdf::save_fbsdf(table, f16_path, f16);
    REQUIRE(run_tool("info", "info \"" + f16_path + "\" --json", "", out) == 0);
    CHECK(out.find("\"coefficient_storage\": \"f16\"") != std::string::npos);
    // Every node pair, also of an .fbsdf file (which keeps no pair list).
    const std::string pairs =
        "\"pairs\": " + std::to_string(table.node_count() * table.node_count()) + ",";
    CHECK(out.find(pairs) != std::string::npos);
    REQUIRE(run_tool("info", "info \"" + path + "\" --json", "", out) == 0);
    CHECK(out.find(pairs) != std::string::npos);
    // An empty file is said to be one.
    const std::string empty_path = out_path("tool_empty.bsdf");
    std::ofstream(empty_path).close();
    CHECK(run_tool("empty", "info \"" + empty_path + "\"", "", out) != 0);
    CHECK(tool_stderr("empty").find("no bytes to read") != std::string::npos);
    CHECK(run_tool("info", "eval \"" + path + "\"", "1 2 3\n", out) != 0);
    CHECK(run_tool("info", "sample \"" + path + "\"", "1 2 3 x 5\n", out) != 0);
    // A number beyond double's range, a NUL inside the line.
    CHECK(run_tool("info", "eval \"" + path + "\"", "1e999 0 1 0 0 1\n", out) != 0);
    const std::string nul("0 0 1 0 0 1\0 5\n", 14);
    CHECK(run_tool("info", "eval \"" + path + "\"", nul, out) != 0);
    CHECK(run_tool("info", "eval \"" + path + "\"", "0 0 1 0 0 1\n", out) == 0);
    CHECK(run_tool("info", "eval \"" + out_path("does_not_exist.bsdf") + "\"", "", out) != 0);
    CHECK(run_tool("info", "frobnicate", "", out) != 0);
    CHECK(tool_stderr("info").find("unknown command") != std::string::npos);
}

// Option values beyond an int are usage errors (no undefined cast), and a
// write that fails when the file is flushed (a full disk) is an error too.
TEST_CASE("fbsdf make rejects integers out of range and reports a failed write", "[tool]") {
    std::string out;
    const std::string x = " -o \"" + out_path("tool_range.fbsdf") + "\"";
    CHECK(run_tool("range", "make lambert --nodes 8" + x, "", out) == 0);
    CHECK(run_tool("range", "make lambert --nodes 1e30" + x, "", out) != 0);
    CHECK(tool_stderr("range").find("--nodes") != std::string::npos);
    CHECK(run_tool("range", "make lambert --max-orders 1e30,5" + x, "", out) != 0);
    CHECK(run_tool("range", "make lambert --max-orders 0,1e30" + x, "", out) != 0);
    if (std::ifstream("/dev/full").good())
        CHECK(run_tool("range", "make lambert --nodes 8 -o /dev/full", "", out) != 0);
}

// --floor (docs/format.md section 7): make and convert take it, record it in
// the metadata, reject values outside [0, 1]; a larger floor cuts dim pairs
// against more, so it keeps fewer coefficients.
TEST_CASE("fbsdf make and convert --floor set the truncation reference's floor", "[tool]") {
    std::string out;
    const std::string made = out_path("tool_floor.fbsdf");
    REQUIRE(run_tool("floor", "make conductor --alpha 0.3 --nodes 24 --floor 0.5 -o \"" + made +
                                  "\"",
                     "", out) == 0);
    REQUIRE(run_tool("floor", "info --json \"" + made + "\"", "", out) == 0);
    CHECK(out.find("\\\"reference_floor\\\": 0.5") != std::string::npos);
    auto coefficients_after = [&](const std::string &floor) {
        const std::string cut = out_path("tool_floor_" + floor + ".fbsdf");
        REQUIRE(run_tool("floor", "convert \"" + made + "\" \"" + cut +
                                      "\" --tolerance 1e-2 --floor " + floor,
                         "", out) == 0);
        const size_t at = out.find("coefficients");
        REQUIRE(at != std::string::npos);
        const size_t arrow = out.find("->", at);
        REQUIRE(arrow != std::string::npos);
        const long n = std::stol(out.substr(arrow + 2));
        REQUIRE(run_tool("floor", "info --json \"" + cut + "\"", "", out) == 0);
        CHECK(out.find("\\\"reference_floor\\\": " + floor) != std::string::npos);
        return n;
    };
    CHECK(coefficients_after("1") < coefficients_after("0.01"));
    for (const char *bad : {"2", "-0.1", "x"}) {
        CHECK(run_tool("floor", std::string("make lambert --floor ") + bad + " -o \"" + made + "\"",
                       "", out) != 0);
        CHECK(tool_stderr("floor").find("--floor") != std::string::npos);
        CHECK(run_tool("floor", "convert \"" + made + "\" \"" + made + ".2\" --floor " + bad, "",
                       out) != 0);
    }
}

// A dielectric's automatic floor (1e-4, project.hpp) is recorded;
// --no-continuation leaves out the pairs beyond the horizon that the
// continuation fills (docs/make.md, "What a table cannot follow"), so it
// keeps fewer coefficients; other models reject it.
TEST_CASE("fbsdf make dielectric records its floor and takes --no-continuation", "[tool]") {
    std::string out;
    const std::string made = out_path("tool_continuation.fbsdf");
    auto coefficients = [&](const std::string &options) {
        REQUIRE(run_tool("continuation", "make dielectric --alpha 0.5 --eta 1.33 --nodes 24 " +
                                             options + " -o \"" + made + "\"",
                         "", out) == 0);
        const size_t at = out.find("coefficients");
        REQUIRE(at != std::string::npos);
        return std::stol(out.substr(at + 12));
    };
    const long continued = coefficients(""), plain = coefficients("--no-continuation");
    CHECK(plain < continued);
    REQUIRE(run_tool("continuation", "info --json \"" + made + "\"", "", out) == 0);
    CHECK(out.find("\\\"reference_floor\\\": 0.0001") != std::string::npos);
    CHECK(run_tool("continuation", "make conductor --no-continuation -o \"" + made + "\"", "",
                   out) != 0);
}

}  // namespace test_tool

#endif  // FBSDF_TOOL_PATH

namespace test_tool {

TEST_CASE("fbsdf make, make layered and convert store the sampling grid, --no-grid leaves it out",
          "[tool][grid]") {
    std::string out;
    const std::string made = out_path("tool_grid.fbsdf"), bare = out_path("tool_grid_bare.fbsdf");
    const std::string layered = out_path("tool_grid_layered.fbsdf");
    const std::string cut = out_path("tool_grid_cut.fbsdf");
    const std::string cut_bare = out_path("tool_grid_cut_bare.fbsdf");
    REQUIRE(run_tool("grid", "make conductor --alpha 0.4 --nodes 16 --quiet -o \"" + made + "\"",
                     "", out) == 0);
    REQUIRE(run_tool("grid", "make conductor --alpha 0.4 --nodes 16 --quiet --no-grid -o \"" +
                                 bare + "\"",
                     "", out) == 0);
    REQUIRE(run_tool("grid",
                     "make layered --layer \"conductor material=Au alpha=0.4\" --nodes 16 "
                     "--quiet -o \"" + layered + "\"",
                     "", out) == 0);
    REQUIRE(run_tool("grid", "convert \"" + made + "\" \"" + cut + "\" --quiet", "", out) == 0);
    REQUIRE(run_tool("grid", "convert \"" + made + "\" \"" + cut_bare + "\" --no-grid --quiet", "",
                     out) == 0);
    const fbsdf::Table a = fbsdf::Table::load(made), b = fbsdf::Table::load(bare),
                       l = fbsdf::Table::load(layered), c = fbsdf::Table::load(cut),
                       d = fbsdf::Table::load(cut_bare);
    CHECK(a.sampling_grid_stored());
    CHECK(l.sampling_grid_stored());
    CHECK(c.sampling_grid_stored());
    CHECK(!b.sampling_grid_stored());
    CHECK(!d.sampling_grid_stored());
    CHECK(b.has_sampling_grid());
    CHECK(same_grid(fbsdf::detail::table_state(a).grid(), fbsdf::detail::table_state(b).grid()));
    REQUIRE(run_tool("grid", "info --json \"" + made + "\"", "", out) == 0);
    CHECK(out.find("\"sampling_grid\": \"stored\"") != std::string::npos);
    REQUIRE(run_tool("grid", "info --json \"" + bare + "\"", "", out) == 0);
    CHECK(out.find("\"sampling_grid\": \"built\"") != std::string::npos);
    REQUIRE(run_tool("grid", "info \"" + made + "\"", "", out) == 0);
    CHECK(out.find("sampling grid ") != std::string::npos);
}

}  // namespace test_tool
