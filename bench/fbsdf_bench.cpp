// fbsdf_bench: ns per call of eval, pdf, eval_pdf and sample for the library
// and for the plain reference of plain_bsdf.hpp, float and double, coherent
// and incoherent query streams, 1..N threads.
// Output: a human-readable table per table file and one line per measurement
//   BENCH <table> <query>/<type>/<stream> <impl> <threads> <ns_per_call>
// (see docs/bench.md). Not a test: it never fails on timing.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include <fourierbsdf/fourierbsdf.hpp>

#include "cli.hpp"
#include "harness.hpp"
#include "plain_bsdf.hpp"
#include "tables.hpp"

namespace {

using bench::Stream;

#ifndef FBSDF_BENCH_DEFAULT_DATA
#define FBSDF_BENCH_DEFAULT_DATA "../shared/data"
#endif

const char *const kCalls[] = {"eval", "pdf", "eval_pdf", "sample"};

struct Options {
    std::vector<std::string> tables;
    size_t queries = 1000000;
    size_t plain_queries = 20000;
    size_t check_queries = 5000;
    int runs = 5;
    int plain_runs = 0;      // 0: as many as --runs
    int load_threads = 1;    // tables loaded at once (before any timing)
    bench::Budget budget;    // --run-time, --min-queries (library only)
    std::vector<int> threads = {1, 2};
    std::vector<std::string> types = {"f32", "f64"};
    std::vector<Stream> streams = {Stream::Incoherent, Stream::Coherent};
    std::vector<std::string> calls = {"eval", "pdf", "eval_pdf", "sample"};
    bool plain = true;
    bool grid = false;  // also time BSDF(table, grid), grid = SamplingGrid(table): impl "grid"
    bool fourier = false;  // also time BSDF(table, Density::fourier): impl "fourier"
    bool widen_f16 = false;  // f16 .fbsdf files widened to float at load (LoadOptions)
    bool default_isa = false;  // --isa default: not the AVX2 copy of the queries
    bool selftest = false;
    std::string csv, markdown;
    uint64_t seed = 20140701;
};

struct Row {
    std::string table, call, type, stream, impl;
    int threads;
    double ns, min_ns, max_ns, cpu_ns, bytes;
    size_t queries;  // per timed run

    void take(const bench::Timing &t) {
        ns = t.ns_per_call;
        min_ns = t.min_ns;
        max_ns = t.max_ns;
        cpu_ns = t.cpu_ns;
        queries = t.queries;
    }
};

using bench::split_list;

[[noreturn]] void usage(int code) {
    std::fprintf(code ? stderr : stdout,
                 "usage: fbsdf_bench [--table FILE]... [options]\n"
                 "  --table FILE         time this table (repeatable); default: the reference\n"
                 "                       tables roughgold_alpha_0.2 and aniso_gold_rgb_a0.2_0.4\n"
                 "                       in --data DIR\n"
                 "  --data DIR           folder of the default tables (default %s)\n"
                 "  --queries N          queries per run for the library (default 1000000)\n"
                 "  --plain-queries N    queries per run for the plain reference (default 20000)\n"
                 "  --runs N             timed runs, the median is reported (default 5)\n"
                 "  --plain-runs N       timed runs of the plain reference (default: --runs)\n"
                 "  --load-threads N     load N tables at once before timing (default 1)\n"
                 "  --run-time S         library: each run covers the first queries that take\n"
                 "                       about S seconds by the warm-up's estimate, at least\n"
                 "                       --min-queries (default 20000) and at most --queries;\n"
                 "                       default 0: every run covers all queries\n"
                 "  --threads LIST       e.g. 1,2 (default 1,2)\n"
                 "  --types LIST         f32,f64 (default both)\n"
                 "  --streams LIST       incoherent,coherent (default both); also transmission\n"
                 "                       (wo uniform over the lower hemisphere) and repeated\n"
                 "                       (each incoherent query 64 times in a row: cached,\n"
                 "                       branches learnt)\n"
                 "  --calls LIST         eval,pdf,eval_pdf,sample (default all)\n"
                 "  --no-plain           skip the plain reference\n"
                 "  --grid               also time the library with a SamplingGrid (the grid\n"
                 "                       sampler of docs/sampling.md): BENCH lines with impl\n"
                 "                       grid, after the library's (the library itself\n"
                 "                       samples the table's own grid, of the same options)\n"
                 "  --fourier            also time BSDF(table, Density::fourier), the Fourier\n"
                 "                       density: BENCH lines with impl fourier\n"
                 "  --widen-f16          hold f16 .fbsdf coefficients as float (default: as\n"
                 "                       binary16, as Table::load does)\n"
                 "  --isa auto|default   auto (default): the queries' AVX2 copy where the build\n"
                 "                       has it and the CPU runs it (BSDF::isa()); default: the\n"
                 "                       code compiled for the build's own target\n"
                 "  --csv FILE           also write every measurement as CSV\n"
                 "  --markdown FILE      also write them as markdown tables\n"
                 "  --seed N             query seed (default 20140701)\n"
                 "  --selftest           small tables made in memory, few queries: checks that\n"
                 "                       the program runs and that library and plain agree on\n"
                 "                       eval in double (exit status 1 otherwise); no timing goal\n",
                 FBSDF_BENCH_DEFAULT_DATA);
    std::exit(code);
}

Options parse(int argc, char **argv) {
    Options o;
    std::string data = FBSDF_BENCH_DEFAULT_DATA;
    const bench::Args args{"fbsdf_bench", argc, argv, usage};
    auto value = [&](int &i) { return args.value(i); };
    auto count = [&](int &i) { return args.count(i); };
    for (int i = 1; i < argc; ++i) {
        std::string a = argv[i];
        if (a == "--table")
            o.tables.push_back(value(i));
        else if (a == "--data")
            data = value(i);
        else if (a == "--queries")
            o.queries = count(i);
        else if (a == "--plain-queries")
            o.plain_queries = count(i);
        else if (a == "--runs")
            o.runs = int(count(i));
        else if (a == "--plain-runs")
            o.plain_runs = int(count(i));
        else if (a == "--load-threads")
            o.load_threads = int(count(i));
        else if (a == "--min-queries")
            o.budget.min_queries = count(i);
        else if (a == "--run-time")
            o.budget.run_seconds = args.number(i);
        else if (a == "--seed")
            o.seed = count(i);
        else if (a == "--grid")
            o.grid = true;
        else if (a == "--fourier")
            o.fourier = true;
        else if (a == "--no-plain")
            o.plain = false;
        else if (a == "--widen-f16")
            o.widen_f16 = true;
        else if (a == "--isa") {
            const std::string v = value(i);
            if (v != "auto" && v != "default") {
                std::fprintf(stderr, "fbsdf_bench: --isa: expected auto or default, got '%s'\n",
                             v.c_str());
                usage(2);
            }
            o.default_isa = v == "default";
        }
        else if (a == "--selftest") {
            o.selftest = true;
            o.queries = 2000;
            o.plain_queries = 200;
            o.check_queries = 500;
            o.runs = 1;
        }
        else if (a == "--csv")
            o.csv = value(i);
        else if (a == "--markdown")
            o.markdown = value(i);
        else if (a == "--threads") {
            o.threads.clear();
            for (auto &t : split_list(value(i))) {
                int n = std::atoi(t.c_str());
                if (n < 1 || n > 256) {
                    std::fprintf(stderr, "fbsdf_bench: --threads: bad count '%s'\n", t.c_str());
                    usage(2);
                }
                o.threads.push_back(n);
            }
        } else if (a == "--types") {
            o.types = split_list(value(i));
            for (auto &t : o.types)
                if (t != "f32" && t != "f64") {
                    std::fprintf(stderr, "fbsdf_bench: --types: expected f32 or f64, got '%s'\n",
                                 t.c_str());
                    usage(2);
                }
        } else if (a == "--streams") {
            o.streams.clear();
            for (auto &s : split_list(value(i))) {
                Stream st;
                if (!bench::stream_from_name(s, st)) {
                    std::fprintf(stderr, "fbsdf_bench: --streams: unknown '%s'\n", s.c_str());
                    usage(2);
                }
                o.streams.push_back(st);
            }
        } else if (a == "--calls") {
            o.calls = split_list(value(i));
            for (auto &c : o.calls)
                if (std::find(std::begin(kCalls), std::end(kCalls), c) == std::end(kCalls)) {
                    std::fprintf(stderr, "fbsdf_bench: --calls: unknown '%s'\n", c.c_str());
                    usage(2);
                }
        } else if (a == "-h" || a == "--help")
            usage(0);
        else {
            std::fprintf(stderr, "fbsdf_bench: unknown argument '%s'\n", a.c_str());
            usage(2);
        }
    }
    if (o.tables.empty() && !o.selftest)
        for (const char *f : {"roughgold_alpha_0.2.bsdf", "aniso_gold_rgb_a0.2_0.4.bsdf"})
            o.tables.push_back(data + "/" + f);
    if (o.threads.empty() || o.types.empty() || o.streams.empty() || o.calls.empty())
        usage(2);
    return o;
}

// Bytes of coefficients (and sampling tables) one query reads, counted from
// the spline weights and the pair orders: the library blends only the pairs
// with a non-zero weight; the plain reference blends all in-range pairs.
struct Bytes {
    double lib = 0, plain = 0;
};

struct Neighbours {
    int off[2];
    double w[2][4];
};

bool neighbours(const fbsdf::Table &t, double mu_i, double mu_o, Neighbours &nb) {
    return fbsdf::catmull_rom_weights(t.nodes(), t.node_count(), mu_i, nb.off[0], nb.w[0]) &&
           fbsdf::catmull_rom_weights(t.nodes(), t.node_count(), mu_o, nb.off[1], nb.w[1]);
}

// Pair coefficient bytes for `channels` channels.
Bytes pair_bytes(const fbsdf::Table &t, const Neighbours &nb, int channels) {
    Bytes b;
    const int n = t.node_count();
    for (int a = 0; a < 4; ++a)
        for (int c = 0; c < 4; ++c) {
            int i = nb.off[0] + a, o = nb.off[1] + c;
            if (i < 0 || i >= n || o < 0 || o >= n)
                continue;
            const auto &p = t.pair(i, o);
            double bytes = double(channels) * p.ms * p.md * sizeof(float);
            b.plain += bytes;
            if (nb.w[0][a] != 0.0 && nb.w[0][a] * nb.w[1][c] != 0.0)
                b.lib += bytes;
        }
    return b;
}

// CDF / marginal entries of one blend over the incident weights.
double cdf_blend_bytes(const fbsdf::Table &t, const double *w, bool skip_zero, size_t entry) {
    int k = 0;
    for (int a = 0; a < 4; ++a)
        k += !skip_zero || w[a] != 0.0;
    return double(k) * fbsdf::detail::table_state(t).marginal_orders() * double(entry);
}

template <typename T>
Bytes query_bytes(const fbsdf::Table &t, const std::string &call, const bench::Queries<T> &q,
                  size_t count) {
    fbsdf::BSDF<T> bsdf(t);
    Bytes total;
    const int C = t.channels();
    const int n = t.node_count();
    int lg = 0;
    while ((1 << lg) < n)
        ++lg;
    count = std::min(count, q.size());
    for (size_t k = 0; k < count; ++k) {
        Neighbours nb;
        double mu_i = double(q.wi[k].z), mu_o = -double(q.wo[k].z);
        if (call == "sample") {
            auto s = bsdf.sample(q.wi[k], q.u1[k], q.u2[k]);
            if (!s.valid)
                continue;
            mu_o = -double(s.wo.z);
        }
        if (!neighbours(t, mu_i, mu_o, nb))
            continue;
        Bytes b;
        if (call == "eval") {
            b = pair_bytes(t, nb, C);
        } else if (call == "pdf" || call == "eval_pdf") {
            b = pair_bytes(t, nb, call == "pdf" ? 1 : C);
            b.lib += cdf_blend_bytes(t, nb.w[0], true, sizeof(double));
            b.plain += cdf_blend_bytes(t, nb.w[0], false, sizeof(double));
        } else {
            // Library: binary search over the CDF (about log2 n + 2 blends),
            // four marginal values, the luminance blend, then all channels.
            Bytes y = pair_bytes(t, nb, 1), all = pair_bytes(t, nb, C);
            b.lib = y.lib + (C > 1 ? all.lib : 0.0) +
                    (lg + 2) * cdf_blend_bytes(t, nb.w[0], true, sizeof(double)) +
                    4 * cdf_blend_bytes(t, nb.w[0], true, sizeof(float));
            // Plain: marginal and CDF at every node, luminance blend, all channels.
            b.plain = y.plain + all.plain +
                      n * cdf_blend_bytes(t, nb.w[0], false, sizeof(double) + sizeof(double));
        }
        total.lib += b.lib;
        total.plain += b.plain;
    }
    if (count) {
        total.lib /= double(count);
        total.plain /= double(count);
    }
    return total;
}

// Bytes a grid query reads (impl "grid"), an estimate as query_bytes' is:
// grid pdf() reads per component of the mixture its row word, two marginal
// floats and (when the row has mass) two 16-bit cumulative masses; sample()
// searches the marginal (log2 of the mu_o bins + 1 floats) and a row (log2 B
// 16-bit masses) of the lower node, reads its row word, then takes eval_pdf
// at the direction. eval is the library's.
template <typename T>
double grid_query_bytes(const fbsdf::Table &t, const fbsdf::SamplingGrid &g,
                        const std::string &call, const bench::Queries<T> &q, size_t count,
                        double eval_bytes) {
    if (g.empty())
        return 0.0;
    const fbsdf::BSDF<T> bsdf(t, g);
    const int S = g.mu_bins(), nb = g.outgoing_bins();
    auto log2_ceil = [](int x) {
        int l = 0;
        while ((1 << l) < x)
            ++l;
        return l;
    };
    count = std::min(count, q.size());
    double total = 0.0;
    size_t used = 0;
    for (size_t k = 0; k < count; ++k) {
        const double mu_i = double(q.wi[k].z);
        double mu_o = -double(q.wo[k].z);
        if (call == "sample") {
            auto s = bsdf.sample(q.wi[k], q.u1[k], q.u2[k]);
            if (!s.valid)
                continue;
            mu_o = -double(s.wo.z);
        }
        const int i = fbsdf::detail::table_state(t).segment(mu_i), j = fbsdf::detail::table_state(t).segment(mu_o);
        if (i < 0 || j < 0)
            continue;
        const double u = (mu_o - double(t.nodes()[j])) * g.inv_bin_width(j * S);
        const int jb = j * S + std::min(S - 1, std::max(0, int(u)));
        // (An anisotropic grid mixes two phi_i components per node: both
        // counted as the first.)
        double pdf = 0.0;
        for (int node = i; node <= i + 1; ++node)
            if (g.node_ok(g.component(node)))
                pdf += (g.full_circle() ? 2 : 1) *
                       (4 + 2 * sizeof(float) +
                        (g.phi_bits(g.component(node), jb) ? 2 * sizeof(uint16_t) : 0));
        double b = call == "pdf" ? pdf : call == "eval" ? eval_bytes : eval_bytes + pdf;
        if (call == "sample")
            b += 4 + sizeof(float) * log2_ceil(nb + 1) +
                 sizeof(uint16_t) * g.phi_bits(g.component(i), jb);
        total += b;
        ++used;
    }
    return used ? total / double(used) : 0.0;
}

// The plain reference and the library must agree, or the ratios mean nothing.
// Returns the largest relative difference of eval.
template <typename T>
double cross_check(const fbsdf::Table &t, const bench::Queries<T> &q, size_t count,
                   const char *type) {
    // The plain reference is a two-step Fourier sampler: the library's
    // Fourier density is what it must agree with.
    fbsdf::BSDF<T> lib(t, fbsdf::Density::fourier);
    bench::PlainBSDF<T> plain(t);
    count = std::min(count, q.size());
    double peak = 0, peak_pdf = 0;
    std::vector<double> pv(count * 3), pp(count);
    for (size_t k = 0; k < count; ++k) {
        auto v = plain.eval(q.wi[k], q.wo[k]);
        for (int c = 0; c < 3; ++c) {
            pv[k * 3 + c] = double(v.v[c]);
            peak = std::max(peak, pv[k * 3 + c]);
        }
        pp[k] = double(plain.pdf(q.wi[k], q.wo[k]));
        peak_pdf = std::max(peak_pdf, pp[k]);
    }
    double de = 0, dp = 0, dw = 0, dsp = 0;
    size_t valid_mismatch = 0, far = 0, valid = 0;
    for (size_t k = 0; k < count; ++k) {
        auto v = lib.eval(q.wi[k], q.wo[k]);
        for (int c = 0; c < 3; ++c)
            de = std::max(de, std::abs(double(v[c]) - pv[k * 3 + c]) /
                                  std::max(std::abs(pv[k * 3 + c]), 1e-3 * peak));
        dp = std::max(dp, std::abs(double(lib.pdf(q.wi[k], q.wo[k])) - pp[k]) /
                              std::max(pp[k], 1e-3 * peak_pdf));
        auto sl = lib.sample(q.wi[k], q.u1[k], q.u2[k]);
        auto sp = plain.sample(q.wi[k], q.u1[k], q.u2[k]);
        if (sl.valid != sp.valid) {
            ++valid_mismatch;
            continue;
        }
        if (!sl.valid)
            continue;
        ++valid;
        double dx = double(sl.wo.x) - double(sp.wo.x), dy = double(sl.wo.y) - double(sp.wo.y),
               dz = double(sl.wo.z) - double(sp.wo.z);
        double dist = std::sqrt(dx * dx + dy * dy + dz * dz);
        dw = std::max(dw, dist);
        if (dist > 1e-3)
            ++far;
        else
            dsp = std::max(dsp, std::abs(double(sl.pdf) - double(sp.pdf)) / double(sp.pdf));
    }
    std::printf("  check %s (library vs plain, %zu queries): eval max rel diff %.2g, pdf %.2g; "
                "sample: %zu valid, %zu validity mismatches, %zu directions > 1e-3 apart "
                "(max %.2g), pdf max rel diff %.2g where they agree\n",
                type, count, de, dp, valid, valid_mismatch, far, dw, dsp);
    return de;
}

template <typename T>
double library_call(const fbsdf::BSDF<T> &b, const std::string &call, const bench::Queries<T> &q,
                    size_t lo, size_t hi) {
    double s = 0;
    if (call == "eval") {
        for (size_t k = lo; k < hi; ++k) {
            auto v = b.eval(q.wi[k], q.wo[k]);
            s += double(v[0]) + double(v[1]) + double(v[2]);
        }
    } else if (call == "pdf") {
        for (size_t k = lo; k < hi; ++k)
            s += double(b.pdf(q.wi[k], q.wo[k]));
    } else if (call == "eval_pdf") {
        for (size_t k = lo; k < hi; ++k) {
            auto v = b.eval_pdf(q.wi[k], q.wo[k]);
            s += double(v.value[0]) + double(v.pdf);
        }
    } else {
        for (size_t k = lo; k < hi; ++k) {
            auto r = b.sample(q.wi[k], q.u1[k], q.u2[k]);
            s += double(r.pdf) + double(r.wo.z) + double(r.weight[0]);
        }
    }
    return s;
}

template <typename T>
double plain_call(const bench::PlainBSDF<T> &b, const std::string &call,
                  const bench::Queries<T> &q, size_t lo, size_t hi) {
    double s = 0;
    if (call == "eval") {
        for (size_t k = lo; k < hi; ++k) {
            auto v = b.eval(q.wi[k], q.wo[k]);
            s += double(v.v[0]) + double(v.v[1]) + double(v.v[2]);
        }
    } else if (call == "pdf") {
        for (size_t k = lo; k < hi; ++k)
            s += double(b.pdf(q.wi[k], q.wo[k]));
    } else if (call == "eval_pdf") {
        for (size_t k = lo; k < hi; ++k) {
            T p;
            auto v = b.eval_pdf(q.wi[k], q.wo[k], p);
            s += double(v.v[0]) + double(p);
        }
    } else {
        for (size_t k = lo; k < hi; ++k) {
            auto r = b.sample(q.wi[k], q.u1[k], q.u2[k]);
            s += double(r.pdf) + double(r.wo.z) + double(r.weight.v[0]);
        }
    }
    return s;
}

// ns/call (min, cpu) Mcalls/s of one measurement.
std::string cells(const Row &r) {
    char buf[128];
    std::snprintf(buf, sizeof buf, "%9.1f (%7.1f %7.1f) %8.3f", r.ns, r.min_ns, r.cpu_ns,
                  1e3 / r.ns);
    return buf;
}

// Throughput with more threads over throughput with the first thread count
// (ns is wall time / all calls, so the ratio of the ns).
double scaling(const Row &first, const Row &r) { return first.ns / r.ns; }

std::string load_average() {
    std::ifstream f("/proc/loadavg");
    std::string a, b, c;
    if (!(f >> a >> b >> c))
        return "unknown";
    return a + " " + b + " " + c;
}

void print_bench(const Row &r) {
    std::printf("BENCH %s %s/%s/%s %s %d %.2f\n", r.table.c_str(), r.call.c_str(), r.type.c_str(),
                r.stream.c_str(), r.impl.c_str(), r.threads, r.ns);
    std::fflush(stdout);
}

// The human table's column heads for one (type, stream) block: per
// implementation, bytes per query, then per thread count ns/call (min, cpu)
// and Mcalls/s, with the scaling over the first thread count; last the
// plain/library ratio of CPU times at the first thread count.
void print_heads(const Options &o, const std::string &type, Stream stream) {
    std::printf("  %s %s (ns/call: median wall time (fastest run, CPU time); scaling: throughput "
                "over %d thread%s)\n",
                type.c_str(), bench::stream_name(stream), o.threads[0],
                o.threads[0] > 1 ? "s" : "");
    std::string line = "  query    ";
    for (int impl = 0; impl < (o.plain ? 2 : 1); ++impl) {
        line += impl ? " | plain  " : " | library";
        line += "  bytes/q";
        for (size_t k = 0; k < o.threads.size(); ++k) {
            char head[64], buf[96];
            std::snprintf(head, sizeof head, "%d thr: ns/call (min, cpu) Mcalls/s", o.threads[k]);
            std::snprintf(buf, sizeof buf, " | %-36s%s", head, k ? "  scaling" : "");
            line += buf;
        }
    }
    if (o.plain)
        line += " | plain/library (cpu)";
    std::printf("%s\n", line.c_str());
}

// A query's name as the human table's lines begin.
std::string call_column(const std::string &call) {
    return "  " + call + std::string(call.size() < 9 ? 9 - call.size() : 0, ' ');
}

// One line of the human table: `rows` holds the call's measurements, per
// thread count the library row then (with the plain reference) the plain one.
void print_line(const Options &o, const std::string &call, const std::vector<Row> &rows) {
    const size_t per = o.plain ? 2 : 1;
    std::string line = call_column(call);
    for (size_t impl = 0; impl < per; ++impl) {
        char buf[160];
        std::snprintf(buf, sizeof buf, " %8.0f", rows[impl].bytes);
        line += std::string(impl ? " | plain  " : " | library") + buf;
        for (size_t k = 0; k < o.threads.size(); ++k) {
            const Row &r = rows[k * per + impl];
            line += " | " + cells(r);
            if (k) {
                std::snprintf(buf, sizeof buf, "  %6.2fx", scaling(rows[impl], r));
                line += buf;
            }
        }
    }
    if (o.plain) {
        char buf[32];
        std::snprintf(buf, sizeof buf, " | %6.2fx", rows[1].cpu_ns / rows[0].cpu_ns);
        line += buf;
    }
    std::printf("%s\n", line.c_str());
    std::fflush(stdout);
}

// Returns the largest eval difference of the library-vs-plain checks (0 if none ran).
template <typename T>
double run_type(const fbsdf::Table &t, const std::string &label, const std::string &type,
                const Options &o, std::vector<Row> &rows) {
    double worst = 0.0;
    fbsdf::BSDF<T> lib(t);
    // (Built for the bytes estimate of the library too, whose default is the
    // table's own grid of the same options.)
    const fbsdf::SamplingGrid grid = o.grid || t.has_sampling_grid() ? fbsdf::SamplingGrid(t)
                                                                     : fbsdf::SamplingGrid();
    const fbsdf::BSDF<T> libg(t, grid), libf(t, fbsdf::Density::fourier);
    if (o.grid)
        std::printf("  grid sampler: %s, %zu bytes\n",
                    grid.empty() ? "empty (beyond its limits: the Fourier density)" : "built",
                    grid.memory_bytes());
    bench::PlainBSDF<T> plain(t);
    const bench::Budget whole;  // the plain reference always runs all its queries
    const int plain_runs = o.plain_runs > 0 ? o.plain_runs : o.runs;
    for (Stream stream : o.streams) {
        bench::Queries<T> q = bench::make_queries<T>(o.queries, stream, o.seed);
        if (stream != Stream::Coherent && o.plain)
            worst = std::max(worst, cross_check(t, q, o.check_queries, type.c_str()));
        print_heads(o, type, stream);
        for (const std::string &call : o.calls) {
            const Bytes bytes = query_bytes(t, call, q, 20000);
            const double gbytes =
                !grid.empty() ? grid_query_bytes(t, grid, call, q, 20000,
                                                 query_bytes(t, "eval", q, 20000).lib)
                              : 0.0;
            const double lib_bytes = lib.density() == fbsdf::Density::grid ? gbytes : bytes.lib;
            std::vector<Row> line;
            // The library (or, impl "grid", the library with a sampling grid)
            // timed on all queries: a row of `rows`, printed as a BENCH line.
            auto library_row = [&](const char *impl, const fbsdf::BSDF<T> &b, int th,
                                   double b_per_query) {
                Row r{label, call, type, bench::stream_name(stream), impl, th, 0, 0, 0, 0,
                      b_per_query, 0};
                r.take(bench::measure(q.size(), th, o.runs, o.budget, [&](size_t lo, size_t hi) {
                    return library_call(b, call, q, lo, hi);
                }));
                rows.push_back(r);
                print_bench(r);
                return r;
            };
            for (int th : o.threads) {
                const Row r = library_row("library", lib, th, lib_bytes);
                line.push_back(r);
                if (o.plain) {
                    Row rp = r;
                    const size_t np = std::min(o.plain_queries, q.size());
                    rp.impl = "plain";
                    rp.bytes = bytes.plain;
                    rp.take(bench::measure(np, th, plain_runs, whole, [&](size_t lo, size_t hi) {
                        return plain_call(plain, call, q, lo, hi);
                    }));
                    rows.push_back(rp);
                    line.push_back(rp);
                    print_bench(rp);
                }
            }
            print_line(o, call, line);
            if (o.grid) {
                const double gb = grid.empty() ? bytes.lib : gbytes;
                char buf[32];
                std::snprintf(buf, sizeof buf, " %8.0f", gb);
                std::string gl = call_column(call) + " | grid   " + buf;
                for (int th : o.threads)
                    gl += " | " + cells(library_row("grid", libg, th, gb));
                std::printf("%s\n", gl.c_str());
            }
            if (o.fourier) {
                char buf[32];
                std::snprintf(buf, sizeof buf, " %8.0f", bytes.lib);
                std::string fl = call_column(call) + " | fourier" + buf;
                for (int th : o.threads)
                    fl += " | " + cells(library_row("fourier", libf, th, bytes.lib));
                std::printf("%s\n", fl.c_str());
            }
        }
    }
    return worst;
}

// Small tables for --selftest: capped nodes and orders so that projecting
// takes milliseconds; isotropic RGB, anisotropic RGB, transmissive mono.
std::vector<bench::TableSpec> selftest_specs() {
    using K = bench::TableSpec::Kind;
    bench::TableSpec iso{K::Conductor, "selftest_conductor", "", "", "Au", 0.3, 0.3, 1.5, 3};
    iso.nodes = 24;
    iso.max_order_d = 48;
    bench::TableSpec aniso{K::Conductor, "selftest_aniso", "", "", "Al", 0.2, 0.4, 1.5, 3};
    aniso.nodes = 16;
    aniso.max_order_d = 24;
    aniso.max_order_s = 3;
    bench::TableSpec glass{K::Dielectric, "selftest_dielectric", "", "", "Au", 0.3, 0.3, 1.5, 1};
    glass.nodes = 16;
    glass.max_order_d = 32;
    return {iso, aniso, glass};
}

const Row *find_row(const std::vector<Row> &rows, const Row &like, const std::string &impl,
                    int threads) {
    for (const Row &q : rows)
        if (q.impl == impl && q.table == like.table && q.call == like.call &&
            q.type == like.type && q.stream == like.stream && q.threads == threads)
            return &q;
    return nullptr;
}

std::string fmt(const char *f, double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, f, v);
    return buf;
}

// One markdown table per table file: a line per (type, stream, query) with
// every thread count side by side and the scaling over the first one, the
// library, then (with --grid) the library with a sampling grid, then the
// plain reference.
void write_markdown(const std::string &path, const std::vector<Row> &rows, const Options &o,
                    const std::vector<std::string> &headers) {
    std::ofstream f(path);
    if (!f) {
        std::fprintf(stderr, "fbsdf_bench: cannot write %s\n", path.c_str());
        return;
    }
    const std::vector<int> &th = o.threads;
    const std::string t0 = std::to_string(th[0]) + " thr";
    f << "Made by `fbsdf_bench` (library: ";
    if (o.budget.run_seconds > 0)
        f << "each run covers the first queries that take about " << o.budget.run_seconds
          << " s, at least " << o.budget.min_queries << " and at most " << o.queries
          << " (the `queries` column)";
    else
        f << o.queries << " queries per run";
    f << ", median of " << o.runs << " runs; plain reference: " << o.plain_queries
      << " queries, median of " << (o.plain_runs > 0 ? o.plain_runs : o.runs)
      << " runs; load average at start " << load_average()
      << "). ns = wall time per call (with several threads: wall time / all calls, the "
         "inverse of the combined throughput); cpu = process CPU time per call (all threads); "
         "bytes = coefficients and sampling tables read per query.";
    if (th.size() > 1)
        f << " scaling = throughput with N threads over throughput with " << t0
          << " (= ns with " << t0 << " / ns with N); cores = CPU time / wall time with N "
             "threads: N when every thread had a core all the time, less when other jobs took "
             "cores, and then the scaling cannot show.";
    f << "\n";
    size_t h = 0;
    std::string current;
    for (const Row &r : rows) {
        if (r.impl != "library" || r.threads != th[0])
            continue;
        if (r.table != current) {
            current = r.table;
            f << "\n### " << r.table << "\n\n" << (h < headers.size() ? headers[h++] : "")
              << "\n\n| type | stream | query | bytes/query | queries |";
            size_t cols = 5;
            for (size_t k = 0; k < th.size(); ++k) {
                const std::string n = std::to_string(th[k]) + " thr";
                f << " " << n << " ns | " << n << " cpu ns | " << n << " Mcalls/s |";
                cols += 3;
                if (k) {
                    f << " scaling " << th[k] << "/" << th[0] << " | cores (" << n << ") |";
                    cols += 2;
                }
            }
            if (o.grid) {
                f << " grid bytes |";
                ++cols;
                for (size_t k = 0; k < th.size(); ++k) {
                    const std::string n = std::to_string(th[k]) + " thr";
                    f << " grid " << n << " ns | grid " << n << " cpu ns |";
                    cols += 2;
                }
                f << " library/grid (cpu, " << t0 << ") |";
                ++cols;
            }
            if (o.plain) {
                f << " plain bytes |";
                ++cols;
                for (size_t k = 0; k < th.size(); ++k) {
                    const std::string n = std::to_string(th[k]) + " thr";
                    f << " plain " << n << " ns | plain " << n << " cpu ns |";
                    cols += 2;
                    if (k) {
                        f << " plain scaling " << th[k] << "/" << th[0] << " |";
                        ++cols;
                    }
                }
                f << " plain/library (cpu, " << t0 << ") |";
                ++cols;
            }
            f << "\n|";
            for (size_t c = 0; c < cols; ++c)
                f << "---|";
            f << "\n";
        }
        std::string queries;
        for (int n : th) {
            const Row *l = find_row(rows, r, "library", n);
            queries += (queries.empty() ? "" : " / ") + (l ? std::to_string(l->queries) : "-");
        }
        f << "| " << r.type << " | " << r.stream << " | " << r.call << " | "
          << fmt("%.0f", r.bytes) << " | " << queries << " |";
        for (size_t k = 0; k < th.size(); ++k) {
            const Row *l = find_row(rows, r, "library", th[k]);
            if (!l) {
                f << (k ? " - | - | - | - | - |" : " - | - | - |");
                continue;
            }
            f << " " << fmt("%.0f", l->ns) << " | " << fmt("%.0f", l->cpu_ns) << " | "
              << fmt("%.3f", 1e3 / l->ns) << " |";
            if (k)
                f << " " << fmt("%.2fx", scaling(r, *l)) << " | " << fmt("%.2f", l->cpu_ns / l->ns)
                  << " |";
        }
        if (o.grid) {
            const Row *g0 = find_row(rows, r, "grid", th[0]);
            f << " " << (g0 ? fmt("%.0f", g0->bytes) : "-") << " |";
            for (size_t k = 0; k < th.size(); ++k) {
                const Row *g = find_row(rows, r, "grid", th[k]);
                f << (g ? " " + fmt("%.0f", g->ns) + " | " + fmt("%.0f", g->cpu_ns) + " |"
                        : std::string(" - | - |"));
            }
            f << " " << (g0 ? fmt("%.2fx", r.cpu_ns / g0->cpu_ns) : "-") << " |";
        }
        if (o.plain) {
            const Row *p0 = find_row(rows, r, "plain", th[0]);
            f << " " << (p0 ? fmt("%.0f", p0->bytes) : "-") << " |";
            for (size_t k = 0; k < th.size(); ++k) {
                const Row *p = find_row(rows, r, "plain", th[k]);
                if (!p) {
                    f << (k ? " - | - | - |" : " - | - |");
                    continue;
                }
                f << " " << fmt("%.0f", p->ns) << " | " << fmt("%.0f", p->cpu_ns) << " |";
                if (k)
                    f << " " << (p0 ? fmt("%.2fx", scaling(*p0, *p)) : "-") << " |";
            }
            f << " " << (p0 ? fmt("%.2fx", p0->cpu_ns / r.cpu_ns) : "-") << " |";
        }
        f << "\n";
    }
}

}  // namespace

// The instruction set the library was compiled for: the figures depend on
// it (simd.hpp uses 32-byte vectors under AVX; FMA lets the compiler fuse).
std::string target_isa() {
    std::string isa =
#if defined(__AVX512F__)
        "AVX-512";
#elif defined(__AVX2__)
        "AVX2";
#elif defined(__AVX__)
        "AVX";
#elif defined(__SSE2__) || defined(_M_X64)
        "SSE2";
#elif defined(__aarch64__)
        "AArch64";
#else
        "generic";
#endif
#if defined(__FMA__)
    isa += "+FMA";
#endif
#if defined(__GNUC__) || defined(__clang__)
    isa += ", " + std::to_string(fbsdf::simd::kVectorBytes) + "-byte vectors";
#endif
    return isa;
}

int main(int argc, char **argv) {
    Options o = parse(argc, argv);
#if FBSDF_DISPATCH_AVX2
    if (o.default_isa)
        fbsdf::simd::avx2_available() = false;  // before any BSDF is made
#endif
    std::vector<Row> rows;
    std::vector<std::string> headers;
    const fbsdf::Table none;
    std::printf("fbsdf_bench: %zu queries per run (plain reference: %zu), median of %d runs "
                "(plain: %d), hardware threads %u, load average %s, compiled for %s, "
                "queries run the %s code\n",
                o.queries, o.plain ? o.plain_queries : size_t(0), o.runs,
                o.plain_runs > 0 ? o.plain_runs : o.runs, std::thread::hardware_concurrency(),
                load_average().c_str(), target_isa().c_str(), fbsdf::BSDF<float>(none).isa());
    if (o.budget.run_seconds > 0)
        std::printf("library runs: the first queries that take about %g s (warm-up estimate), "
                    "at least %zu\n",
                    o.budget.run_seconds, o.budget.min_queries);
    // Each table with its label and the wall and CPU time Table::load took
    // (0 for tables made in memory). Loading is not timed work: with
    // --load-threads several tables load at once, before any measurement.
    struct Loaded {
        std::string label;
        fbsdf::Table table;
        double load_ms = 0, load_cpu_ms = 0;
        long long file_bytes = 0;  // 0 for tables made in memory
    };
    std::vector<Loaded> tables(o.tables.size());
    try {
        bench::parallel_for(o.tables.size(), o.load_threads, [&](size_t k) {
            const double c0 = bench::thread_cpu_seconds();
            const auto t0 = std::chrono::steady_clock::now();
            fbsdf::LoadOptions options;
            options.keep_f16 = !o.widen_f16;
            tables[k].table = fbsdf::Table::load(o.tables[k], options);
            tables[k].load_ms = std::chrono::duration<double, std::milli>(
                                    std::chrono::steady_clock::now() - t0).count();
            tables[k].load_cpu_ms = 1e3 * (bench::thread_cpu_seconds() - c0);
            tables[k].label = bench::table_label(o.tables[k]);
            std::ifstream f(o.tables[k], std::ios::binary | std::ios::ate);
            tables[k].file_bytes = f ? (long long)f.tellg() : 0;
        });
        if (o.selftest)
            for (const bench::TableSpec &s : selftest_specs())
                tables.push_back(
                    {s.name, fbsdf::Table::from_data(bench::Model(s).project(1e-3), s.name), 0, 0, 0});
    } catch (const std::exception &e) {
        std::fprintf(stderr, "fbsdf_bench: %s\n", e.what());
        return 1;
    }
    double worst_f64 = 0.0;
    for (const Loaded &entry : tables) {
        const std::string &label = entry.label;
        const fbsdf::Table &t = entry.table;
        char head[400], kept[96] = "";
        // What the loaded table keeps (a loaded table stays near its file's size).
        if (entry.file_bytes > 0)
            std::snprintf(kept, sizeof kept, ", keeps %.2f MiB (%.2f x the file)",
                          double(t.memory_bytes()) / (1024.0 * 1024.0),
                          double(t.memory_bytes()) / double(entry.file_bytes));
        std::snprintf(head, sizeof head,
                      "%d nodes, %d channel%s, K <= %d, md <= %d, eta %g, %.2f MiB of %s coefficients, "
                      "Table::load %.0f ms (wall), %.0f ms (CPU)%s",
                      t.node_count(), t.channels(), t.channels() > 1 ? "s" : "", t.max_order_s(),
                      t.max_order_d(), double(t.eta()),
                      double(t.coeff_count()) * (t.f16() ? 2.0 : 4.0) / (1024.0 * 1024.0),
                      t.f16() ? "f16" : "f32", entry.load_ms,
                      entry.load_cpu_ms, kept);
        headers.push_back(head);
        std::printf("\n== %s: %s\n", label.c_str(), head);
        for (const std::string &type : o.types) {
            if (type == "f32")
                run_type<float>(t, label, type, o, rows);
            else
                worst_f64 = std::max(worst_f64, run_type<double>(t, label, type, o, rows));
        }
    }
    if (!o.markdown.empty())
        write_markdown(o.markdown, rows, o, headers);
    if (!o.csv.empty()) {
        std::ofstream f(o.csv);
        if (!f) {
            std::fprintf(stderr, "fbsdf_bench: cannot write %s\n", o.csv.c_str());
            return 1;
        }
        f << "table,query,type,stream,impl,threads,ns_per_call,min_ns,max_ns,cpu_ns,calls_per_s,"
             "bytes_per_query,queries_per_run\n";
        for (const Row &r : rows)
            f << r.table << ',' << r.call << ',' << r.type << ',' << r.stream << ',' << r.impl
              << ',' << r.threads << ',' << r.ns << ',' << r.min_ns << ',' << r.max_ns << ','
              << r.cpu_ns << ',' << 1e9 / r.ns << ',' << r.bytes << ',' << r.queries << '\n';
    }
    if (o.selftest) {
        bool ok = worst_f64 <= 1e-9 && !rows.empty();
        for (const Row &r : rows)
            ok = ok && std::isfinite(r.ns) && r.ns > 0 && std::isfinite(r.bytes);
        std::printf("selftest: %s (library vs plain eval in double: max rel diff %.2g, limit 1e-9; "
                    "%zu measurements)\n",
                    ok ? "passed" : "FAILED", worst_f64, rows.size());
        return ok ? 0 : 1;
    }
    return 0;
}
