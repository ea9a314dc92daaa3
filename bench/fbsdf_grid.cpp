// fbsdf_grid: the grid sampler (sampling_grid.hpp) against the Fourier
// density, per table: bytes and build time of the grid, and for each sampler
// the relative variance of the sample weights (the error per sample of an
// estimate of the albedo) and the share of zero weights, over random
// incident directions, plus ns per sample timed in alternating rounds. Not
// a test: it never fails on timing. One line per table and sampler:
//   GRID <table> <sampler> <bytes> <build_ms> <rel_var> <zero_share> <ns_per_sample>
// sampler "fourier" (BSDF(table, Density::fourier): bytes the table's without
// its grid, build 0), "grid" (a SamplingGrid of the command line's
// GridOptions, timed as it is built), "default" (BSDF(table): the table's own
// grid, its build timed as a SamplingGrid of GridOptions() is, the code the
// load runs). Then a line with the ratios and Table::load's time with and
// without the default grid (LoadOptions::sampling_grid; and with it on one
// thread, LoadOptions::threads = 1), which an .fbsdf file
// with a GRID section holds (docs/sampling.md, "The grid sampler";
// docs/format.md section 5.7).

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <fourierbsdf/fourierbsdf.hpp>

#include "cli.hpp"

namespace {

struct Vec {
    float x, y, z;
};

struct Options {
    std::vector<std::string> tables;
    size_t incident = 200, samples = 4000;
    int rounds = 9;
    int load_rounds = 3;
    fbsdf::GridOptions grid;
};

void usage(int code) {
    std::fprintf(code ? stderr : stdout,
                 "usage: fbsdf_grid --table FILE [--table FILE ...] [options]\n"
                 "  --incident N        incident directions, uniform over the upper hemisphere\n"
                 "                      (default 200)\n"
                 "  --samples N         samples per direction (default 4000)\n"
                 "  --rounds N          timing rounds, median reported (default 9)\n"
                 "  --load-rounds N     alternating loads with and without the grid (and with it\n"
                 "                      on one thread), median reported (default 3)\n"
                 "  --mu-bins N         GridOptions: bins per mu_o segment (default 2)\n"
                 "  --bins-per-order X  GridOptions (default 4)\n"
                 "  --min-phi-bins N    GridOptions (default 16)\n"
                 "  --max-phi-bins N    GridOptions (default 1024)\n"
                 "  --defensive X       GridOptions: uniform lobe weight (default 0.001)\n"
                 "  --coarsen X         GridOptions: relative variance the merged bins may add\n"
                 "                      (default 0.005; 1e-12 keeps the fine bins)\n"
                 "  --memory-ratio X    GridOptions: merging stops once the bins fit X times\n"
                 "                      the table's bytes (default 1.49)\n"
                 "  --phi-i-nodes N     GridOptions: phi_i nodes of an anisotropic table (default\n"
                 "                      0: 3 K rounded up to even, in [8, 64])\n");
    std::exit(code);
}

struct Stats {
    double rel_var = 0, zero = 0;
};

// Mean over incident directions of Var[w] / E[w]^2 of the weight sum R + G + B.
Stats weight_stats(const fbsdf::BSDF<float> &b, const std::vector<Vec> &wi, size_t n) {
    Stats s;
    std::mt19937_64 rng(99);
    std::uniform_real_distribution<float> U(0.0f, 1.0f);
    for (const Vec &v : wi) {
        double a = 0, a2 = 0, z = 0;
        for (size_t k = 0; k < n; ++k) {
            const auto r = b.sample(v, U(rng), U(rng));
            const double w = r.valid ? double(r.weight[0] + r.weight[1] + r.weight[2]) : 0.0;
            a += w;
            a2 += w * w;
            z += w == 0.0;
        }
        a /= double(n);
        a2 /= double(n);
        if (a > 0)
            s.rel_var += a2 / (a * a) - 1;
        s.zero += z / double(n);
    }
    s.rel_var /= double(wi.size());
    s.zero /= double(wi.size());
    return s;
}

volatile double g_sink = 0;  // keeps the timed results alive

double time_samples(const fbsdf::BSDF<float> &b, const std::vector<Vec> &wi,
                    const std::vector<float> &u) {
    const auto t0 = std::chrono::steady_clock::now();
    double sink = 0;
    for (size_t k = 0; k + 1 < u.size(); k += 2) {
        const auto r = b.sample(wi[(k / 2) % wi.size()], u[k], u[k + 1]);
        sink += double(r.pdf);
    }
    const auto t1 = std::chrono::steady_clock::now();
    g_sink = g_sink + sink;
    return std::chrono::duration<double, std::nano>(t1 - t0).count() / double(u.size() / 2);
}

}  // namespace

int main(int argc, char **argv) {
    Options o;
    const bench::Args a{"fbsdf_grid", argc, argv, usage};
    for (int i = 1; i < argc; ++i) {
        const std::string s = argv[i];
        if (s == "--table")
            o.tables.push_back(a.value(i));
        else if (s == "--incident")
            o.incident = a.count(i);
        else if (s == "--samples")
            o.samples = a.count(i);
        else if (s == "--rounds")
            o.rounds = int(a.count(i));
        else if (s == "--load-rounds")
            o.load_rounds = std::max(1, int(a.count(i)));
        else if (s == "--mu-bins")
            o.grid.mu_bins = int(a.count(i));
        else if (s == "--bins-per-order")
            o.grid.bins_per_order = a.number(i);
        else if (s == "--min-phi-bins")
            o.grid.min_phi_bins = int(a.count(i));
        else if (s == "--max-phi-bins")
            o.grid.max_phi_bins = int(a.count(i));
        else if (s == "--defensive")
            o.grid.defensive = a.number(i);
        else if (s == "--coarsen")
            o.grid.coarsen = a.number(i);
        else if (s == "--memory-ratio")
            o.grid.memory_ratio = a.number(i);
        else if (s == "--phi-i-nodes")
            o.grid.phi_i_nodes = int(a.count(i));
        else if (s == "-h" || s == "--help")
            usage(0);
        else
            a.fail("unknown option '" + s + "'");
    }
    if (o.tables.empty())
        a.fail("expected --table FILE");
    std::mt19937_64 rng(2014);
    std::uniform_real_distribution<double> U(0.0, 1.0);
    std::vector<Vec> wi(o.incident), wq(4096);
    for (std::vector<Vec> *set : {&wi, &wq})
        for (Vec &v : *set) {
            const double mu = U(rng), ph = 2 * fbsdf::kPi * U(rng), st = std::sqrt(1 - mu * mu);
            v = {float(st * std::cos(ph)), float(st * std::sin(ph)), float(mu)};
        }
    std::vector<float> u(400000);
    for (float &x : u)
        x = float(U(rng));
    auto ms_since = [](std::chrono::steady_clock::time_point t0) {
        return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
            .count();
    };
    for (const std::string &path : o.tables) {
        // Load times, the median of --load-rounds, with and without the
        // default grid, and with it on the calling thread alone.
        fbsdf::LoadOptions bare, one;
        bare.sampling_grid = false;
        one.threads = 1;
        std::vector<double> lw, lo, l1;
        for (int r = 0; r < o.load_rounds; ++r) {
            auto t0 = std::chrono::steady_clock::now();
            { const fbsdf::Table x = fbsdf::Table::load(path); }
            lw.push_back(ms_since(t0));
            t0 = std::chrono::steady_clock::now();
            { const fbsdf::Table x = fbsdf::Table::load(path, bare); }
            lo.push_back(ms_since(t0));
            t0 = std::chrono::steady_clock::now();
            { const fbsdf::Table x = fbsdf::Table::load(path, one); }
            l1.push_back(ms_since(t0));
        }
        std::sort(lw.begin(), lw.end());
        std::sort(lo.begin(), lo.end());
        std::sort(l1.begin(), l1.end());
        const double with_ms = lw[lw.size() / 2], without_ms = lo[lo.size() / 2],
                     one_ms = l1[l1.size() / 2];
        const fbsdf::Table t = fbsdf::Table::load(path);
        auto t0 = std::chrono::steady_clock::now();
        const fbsdf::SamplingGrid grid(t, o.grid);
        const double build_ms = ms_since(t0);
        t0 = std::chrono::steady_clock::now();
        { const fbsdf::SamplingGrid again(t); }
        const double default_ms = ms_since(t0);
        const fbsdf::BSDF<float> fourier(t, fbsdf::Density::fourier), gridded(t, grid), lib(t);
        const fbsdf::BSDF<float> *b[3] = {&fourier, &gridded, &lib};
        std::vector<double> tm[3];
        for (int r = 0; r < o.rounds; ++r)
            for (int k = 0; k < 3; ++k) {
                const int at = (k + r) % 3;
                tm[at].push_back(time_samples(*b[at], wq, u));
            }
        double med[3];
        for (int k = 0; k < 3; ++k) {
            std::sort(tm[k].begin(), tm[k].end());
            med[k] = tm[k][tm[k].size() / 2];
        }
        const Stats sf = weight_stats(fourier, wi, o.samples),
                    sg = weight_stats(gridded, wi, o.samples), sd = weight_stats(lib, wi, o.samples);
        const size_t own = t.sampling_grid_bytes(), table_bytes = t.memory_bytes() - own;
        const std::string l = bench::table_label(path);
        std::printf("GRID %s fourier %zu %.1f %.5f %.5f %.1f\n", l.c_str(), table_bytes, 0.0,
                    sf.rel_var, sf.zero, med[0]);
        std::printf("GRID %s grid %zu %.1f %.5f %.5f %.1f\n", l.c_str(), grid.memory_bytes(),
                    build_ms, sg.rel_var, sg.zero, med[1]);
        std::printf("GRID %s default %zu %.1f %.5f %.5f %.1f\n", l.c_str(), own, default_ms,
                    sd.rel_var, sd.zero, med[2]);
        std::printf("  %s: grid %s, %.2f x the table's bytes; default grid %s, %.2f x; load %.1f "
                    "ms with the default grid, %.1f ms without (its %s %.0f %% of the load; "
                    "%.1f ms on one thread, %.0f %%); relative variance grid / Fourier %.3f, "
                    "default / Fourier %.3f; time per sample grid / Fourier %.3f, default / "
                    "Fourier %.3f\n",
                    l.c_str(), grid.empty() ? "empty (beyond its limits)" : "built",
                    double(grid.memory_bytes()) / double(table_bytes),
                    t.has_sampling_grid() ? "built" : "empty (beyond its limits)",
                    double(own) / double(table_bytes), with_ms, without_ms,
                    t.sampling_grid_stored() ? "read from the file" : "build",
                    100.0 * (with_ms - without_ms) / with_ms, one_ms,
                    100.0 * (one_ms - without_ms) / one_ms, sg.rel_var / sf.rel_var,
                    sd.rel_var / sf.rel_var, med[1] / med[0], med[2] / med[0]);
        std::fflush(stdout);
    }
    return 0;
}
