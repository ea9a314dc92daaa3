// fbsdf_sweep: speed against error (docs/bench.md). For each table of the fixed
// set (tables.hpp): a reference ("untruncated") table, then for every
// tolerance and precision the truncated table's coefficients, bytes, ns per
// eval and per sample, and its error against the reference and against the
// analytic model. Writes sweep.csv and sweep.md into --out, and with
// --write-tables also the fixed set itself (at the tolerance of `fbsdf make`,
// 1e-3) for fbsdf_bench. See docs/bench.md.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <sys/stat.h>
#include <vector>

#include "cli.hpp"
#include "harness.hpp"
#include "png_plot.hpp"
#include "tables.hpp"

#include <fourierbsdf/io/fbsdf.hpp>

namespace {

#ifndef FBSDF_BENCH_DEFAULT_DATA
#define FBSDF_BENCH_DEFAULT_DATA "../shared/data"
#endif

struct Options {
    std::string data = FBSDF_BENCH_DEFAULT_DATA;
    std::string out = "bench/results";
    std::string cache;  // reference tables (SCATFUN), made once
    std::string write_tables;
    std::string image_tables;  // --image-tables: only write the minipt study's tables
    std::vector<double> image_tolerances = {1e-1, 1e-2, 1e-3, 1e-4};
    double image_reference_tolerance = 1e-5;
    std::vector<std::string> only;
    std::vector<double> tolerances = {1e-1, 3e-2, 1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5, 1e-5};
    double reference_tolerance = 1e-6;
    size_t queries = 100000;  // timed queries per run (at most, with --run-time)
    int runs = 3;
    bench::Budget budget;       // --run-time, --min-queries
    size_t directions = 20000;  // error directions
    int threads = 2;            // for making tables (never while timing)
    bool prepare = false;       // --prepare: only make the cached reference tables
};

[[noreturn]] void usage(int code) {
    std::fprintf(code ? stderr : stdout,
                 "usage: fbsdf_sweep [options]\n"
                 "  --out DIR            results folder (default bench/results)\n"
                 "  --data DIR           shared reference tables (default %s)\n"
                 "  --cache DIR          where made reference tables are kept (default: --out/../tables-cache)\n"
                 "  --write-tables DIR   also write the fixed set at tolerance 1e-3 (.bsdf) there\n"
                 "  --only NAME[,NAME]   only these tables of the fixed set (with --prepare:\n"
                 "                       also of the image study: gold, brushed, glass, matte)\n"
                 "  --tolerances LIST    default 1e-1,3e-2,1e-2,3e-3,1e-3,3e-4,1e-4,3e-5,1e-5\n"
                 "  --reference-tolerance T   tolerance of the made reference tables (default 1e-6)\n"
                 "  --queries N          timed queries per run (default 100000)\n"
                 "  --runs N             timed runs, median reported (default 3)\n"
                 "  --run-time S         each run covers the first queries that take about S\n"
                 "                       seconds (warm-up estimate), at least --min-queries\n"
                 "                       (default 20000), at most --queries; default 0: all\n"
                 "  --threads N          threads that make the truncated tables and their\n"
                 "                       errors between the (1-thread) timings (default 2)\n"
                 "  --prepare            only make the missing cached reference tables (fixed\n"
                 "                       set and image study, or those named by --only),\n"
                 "                       --threads at a time\n"
                 "  --directions N       directions for the error statistics (default 20000)\n"
                 "  --image-tables DIR   instead: write the minipt study's tables there,\n"
                 "                       DIR/<material>_<tolerance>.bsdf and DIR/<material>_ref.bsdf\n"
                 "  --image-tolerances LIST   (default 1e-1,1e-2,1e-3,1e-4)\n"
                 "  --image-reference-tolerance T   (default 1e-5)\n",
                 FBSDF_BENCH_DEFAULT_DATA);
    std::exit(code);
}

using bench::split_list;

std::vector<double> tolerance_list(const bench::Args &args, const std::string &list) {
    std::vector<double> out;
    for (auto &t : split_list(list)) {
        char *end = nullptr;
        double x = std::strtod(t.c_str(), &end);
        if (!end || *end || !(x > 0 && x < 1))
            args.fail("bad tolerance '" + t + "' (expected a number in (0, 1))");
        out.push_back(x);
    }
    if (out.empty())
        args.fail("empty tolerance list");
    return out;
}

Options parse(int argc, char **argv) {
    Options o;
    const bench::Args args{"fbsdf_sweep", argc, argv, usage};
    auto value = [&](int &i) { return args.value(i); };
    auto number = [&](int &i) { return args.number(i); };
    for (int i = 1; i < argc; ++i) {
        std::string a = argv[i];
        if (a == "--out")
            o.out = value(i);
        else if (a == "--data")
            o.data = value(i);
        else if (a == "--cache")
            o.cache = value(i);
        else if (a == "--write-tables")
            o.write_tables = value(i);
        else if (a == "--image-tables")
            o.image_tables = value(i);
        else if (a == "--image-tolerances")
            o.image_tolerances = tolerance_list(args, value(i));
        else if (a == "--image-reference-tolerance")
            o.image_reference_tolerance = number(i);
        else if (a == "--only")
            o.only = split_list(value(i));
        else if (a == "--tolerances")
            o.tolerances = tolerance_list(args, value(i));
        else if (a == "--reference-tolerance")
            o.reference_tolerance = number(i);
        else if (a == "--queries")
            o.queries = size_t(number(i));
        else if (a == "--runs")
            o.runs = int(number(i));
        else if (a == "--run-time")
            o.budget.run_seconds = number(i);
        else if (a == "--min-queries")
            o.budget.min_queries = size_t(number(i));
        else if (a == "--threads")
            o.threads = int(number(i));
        else if (a == "--prepare")
            o.prepare = true;
        else if (a == "--directions")
            o.directions = size_t(number(i));
        else if (a == "-h" || a == "--help")
            usage(0);
        else {
            std::fprintf(stderr, "fbsdf_sweep: unknown argument '%s'\n", a.c_str());
            usage(2);
        }
    }
    if (o.cache.empty())
        o.cache = o.out + "/../tables-cache";
    if (o.tolerances.empty() || o.queries == 0 || o.runs < 1)
        usage(2);
    return o;
}

bool file_exists(const std::string &p) {
    struct stat st;
    return stat(p.c_str(), &st) == 0;
}

void make_dirs(const std::string &p) {
    std::string cur;
    for (size_t i = 0; i <= p.size(); ++i) {
        if (i == p.size() || p[i] == '/') {
            if (!cur.empty())
                mkdir(cur.c_str(), 0755);
        }
        if (i < p.size())
            cur += p[i];
    }
}

std::string fmt(const char *f, double v) {
    char b[64];
    std::snprintf(b, sizeof b, f, v);
    return b;
}

// The fixed directions of the error statistics: half uniform pairs (wi over
// the upper hemisphere, wo over the sphere), half importance-sampled from
// the reference table so that narrow lobes are covered; cosines below 0.05
// (where the splines blur the step at mu = 0) are left out.
struct Directions {
    std::vector<bench::Vec3<double>> wi, wo;
};

Directions make_directions(const fbsdf::Table &ref, size_t n) {
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> U(0.0, 1.0);
    fbsdf::BSDF<double> b(ref);
    Directions d;
    size_t tries = 0;
    while (d.wi.size() < n && tries++ < 50 * n) {
        bench::Vec3<double> wi, wo;
        bench::hemisphere(rng, wi.x, wi.y, wi.z);
        if (d.wi.size() % 2 == 0) {
            bench::hemisphere(rng, wo.x, wo.y, wo.z);
            if (U(rng) < 0.5)
                wo.z = -wo.z;
        } else {
            auto s = b.sample(wi, U(rng), U(rng));
            if (!s.valid)
                continue;
            wo = s.wo;
        }
        if (wi.z < 0.05 || std::abs(wo.z) < 0.05)
            continue;
        d.wi.push_back(wi);
        d.wo.push_back(wo);
    }
    return d;
}

struct Errors {
    double rms = 0, max = 0;  // relative RMS; max |difference| over the peak of the truth
};

Errors compare(const std::vector<double> &a, const std::vector<double> &truth) {
    double num = 0, den = 0, peak = 0, dmax = 0;
    for (size_t k = 0; k < a.size(); ++k) {
        double e = a[k] - truth[k];
        num += e * e;
        den += truth[k] * truth[k];
        peak = std::max(peak, std::abs(truth[k]));
        dmax = std::max(dmax, std::abs(e));
    }
    Errors r;
    r.rms = den > 0 ? std::sqrt(num / den) : 0.0;
    r.max = peak > 0 ? dmax / peak : 0.0;
    return r;
}

std::vector<double> table_values(const fbsdf::Table &t, const Directions &d) {
    fbsdf::BSDF<double> b(t);
    std::vector<double> v;
    v.reserve(d.wi.size() * 3);
    for (size_t k = 0; k < d.wi.size(); ++k) {
        auto e = b.eval(d.wi[k], d.wo[k]);
        for (int c = 0; c < 3; ++c)
            v.push_back(e[c]);
    }
    return v;
}

struct Point {
    std::string table, precision;
    double tolerance;  // 0: the reference itself
    size_t coefficients;
    double bytes, scatfun_bytes;  // as .fbsdf (of the precision) and as SCATFUN
    int max_s, max_d;
    double ns_eval, ns_sample, cpu_eval, cpu_sample;
    size_t queries_eval, queries_sample;  // per timed run
    Errors vs_ref, vs_model;
    bool has_model;
};

void time_table(const fbsdf::Table &t, const Options &o, const bench::Queries<float> &q, Point &p) {
    fbsdf::BSDF<float> b(t);
    auto te = bench::measure(o.queries, 1, o.runs, o.budget, [&](size_t lo, size_t hi) {
        double s = 0;
        for (size_t k = lo; k < hi; ++k)
            s += double(b.eval(q.wi[k], q.wo[k])[0]);
        return s;
    });
    auto ts = bench::measure(o.queries, 1, o.runs, o.budget, [&](size_t lo, size_t hi) {
        double s = 0;
        for (size_t k = lo; k < hi; ++k)
            s += double(b.sample(q.wi[k], q.u1[k], q.u2[k]).pdf);
        return s;
    });
    p.queries_eval = te.queries;
    p.queries_sample = ts.queries;
    p.ns_eval = te.ns_per_call;
    p.cpu_eval = te.cpu_ns;
    p.ns_sample = ts.ns_per_call;
    p.cpu_sample = ts.cpu_ns;
}

// Where a made reference table is cached.
std::string reference_path(const bench::TableSpec &s, const Options &o, double tolerance) {
    return o.cache + "/" + s.name + "_ref" + fmt("%g", tolerance) + ".bsdf";
}

fbsdf::Table reference_table(const bench::TableSpec &s, const Options &o, double tolerance,
                             std::string &note) {
    if (s.kind == bench::TableSpec::Kind::File) {
        note = "the file as shipped";
        return fbsdf::Table::load(o.data + "/" + s.file);
    }
    const std::string path = reference_path(s, o, tolerance);
    note = "projected at tolerance " + fmt("%g", tolerance);
    if (file_exists(path)) {
        try {
            return fbsdf::Table::load(path);
        } catch (const std::exception &e) {
            std::fprintf(stderr, "fbsdf_sweep: %s unreadable (%s), making it again\n",
                         path.c_str(), e.what());
        }
    }
    std::fprintf(stderr, "fbsdf_sweep: projecting %s at tolerance %g ...\n", s.name.c_str(),
                 tolerance);
    fbsdf::Table t = fbsdf::Table::from_data(bench::Model(s).project(tolerance), s.name);
    make_dirs(o.cache);
    fbsdf::save_scatfun(t, path);
    return t;
}

void write_results(const Options &o, const std::vector<Point> &pts,
                   const std::vector<bench::TableSpec> &specs,
                   const std::map<std::string, std::string> &notes) {
    make_dirs(o.out);
    std::ofstream csv(o.out + "/sweep.csv");
    csv << "table,tolerance,precision,coefficients,fbsdf_bytes,scatfun_bytes,max_order_s,max_order_d,"
           "ns_eval,ns_sample,cpu_ns_eval,cpu_ns_sample,rel_rms_vs_reference,"
           "rel_max_vs_reference,rel_rms_vs_model,rel_max_vs_model,queries_eval,queries_sample\n";
    for (const Point &p : pts) {
        csv << p.table << ',' << (p.tolerance > 0 ? fmt("%g", p.tolerance) : "reference") << ','
            << p.precision << ',' << p.coefficients << ',' << p.bytes << ',' << p.scatfun_bytes << ','
            << p.max_s << ','
            << p.max_d << ',' << p.ns_eval << ',' << p.ns_sample << ',' << p.cpu_eval << ','
            << p.cpu_sample << ',' << p.vs_ref.rms << ',' << p.vs_ref.max << ',';
        if (p.has_model)
            csv << p.vs_model.rms << ',' << p.vs_model.max;
        else
            csv << ',';
        csv << ',' << p.queries_eval << ',' << p.queries_sample << '\n';
    }
    std::ofstream md(o.out + "/sweep.md");
    md << "# Speed against error\n\n"
          "Made by `fbsdf_sweep` (scripts/bench-report.sh); see docs/bench.md for the method. "
          "ns are per call, float queries, 1 thread, random reflection queries (both "
          "directions uniform over the upper hemisphere), median of "
       << o.runs << " runs of ";
    if (o.budget.run_seconds > 0)
        md << "the first queries that take about " << o.budget.run_seconds << " s (at least "
           << o.budget.min_queries << ", at most " << o.queries
           << "; the counts are in sweep.csv)";
    else
        md << o.queries << " queries";
    md << "; the CPU column is process CPU time per call (the machine is shared, so "
          "wall time includes waiting for a core). Errors are over "
       << o.directions
       << " fixed directions (cosines >= 0.05): relative RMS and max |difference| over the "
          "peak, against the reference table and against the analytic model. Bytes: the size "
          "of the table as a `.fbsdf` file of that precision (fbsdf_bytes), and as SCATFUN "
          "(always float32).\n\n";
    for (const auto &s : specs) {
        auto it = notes.find(s.name);
        if (it == notes.end())
            continue;
        md << "## " << s.name << "\n\n" << s.what << "; reference: " << it->second << ".\n\n";
        md << "| tolerance | precision | coefficients | .fbsdf bytes | SCATFUN bytes | K | md | "
              "ns/eval (cpu) | ns/sample (cpu) | rms vs ref | max vs ref | rms vs model | "
              "max vs model |\n"
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
        for (const Point &p : pts) {
            if (p.table != s.name)
                continue;
            md << "| " << (p.tolerance > 0 ? fmt("%g", p.tolerance) : "reference") << " | "
               << p.precision << " | " << p.coefficients << " | " << fmt("%.0f", p.bytes) << " | "
               << fmt("%.0f", p.scatfun_bytes) << " | "
               << p.max_s << " | " << p.max_d << " | " << fmt("%.0f", p.ns_eval) << " ("
               << fmt("%.0f", p.cpu_eval) << ") | " << fmt("%.0f", p.ns_sample) << " ("
               << fmt("%.0f", p.cpu_sample) << ") | " << fmt("%.2e", p.vs_ref.rms) << " | "
               << fmt("%.2e", p.vs_ref.max) << " | "
               << (p.has_model ? fmt("%.2e", p.vs_model.rms) : std::string("-")) << " | "
               << (p.has_model ? fmt("%.2e", p.vs_model.max) : std::string("-")) << " |\n";
        }
        md << "\n";
    }
}

void write_plots(const Options &o, const std::vector<Point> &pts,
                 const std::vector<bench::TableSpec> &specs) {
    struct PlotDef {
        const char *file, *title, *ylabel;
        double Point::*y;
    };
    const PlotDef defs[] = {
        {"bytes_vs_error.png", ".FBSDF BYTES VS ERROR (F32 SOLID, F16 DASHED)", "BYTES",
         &Point::bytes},
        {"ns_eval_vs_error.png", "NS PER EVAL VS ERROR (CPU TIME, F32 SOLID, F16 DASHED)", "NS/EVAL",
         &Point::cpu_eval},
        {"ns_sample_vs_error.png", "NS PER SAMPLE VS ERROR (CPU TIME, F32 SOLID, F16 DASHED)",
         "NS/SAMPLE", &Point::cpu_sample},
    };
    for (const PlotDef &def : defs) {
        bench::Plot plot(def.title, "RELATIVE RMS ERROR VS REFERENCE", def.ylabel);
        int colour = 0;
        for (const auto &s : specs) {
            for (const char *prec : {"f32", "f16"}) {
                bench::Series ser;
                ser.label = s.name;
                ser.colour = colour;
                ser.dashed = std::string(prec) == "f16";
                ser.legend = !ser.dashed;
                for (const Point &p : pts)
                    if (p.table == s.name && p.precision == prec && p.tolerance > 0 &&
                        p.vs_ref.rms > 0)
                        ser.points.push_back({p.vs_ref.rms, p.*(def.y)});
                if (!ser.points.empty())
                    plot.add(ser);
            }
            ++colour;
        }
        std::string path = o.out + "/" + def.file;
        if (!plot.write(path))
            std::fprintf(stderr, "fbsdf_sweep: cannot write %s\n", path.c_str());
    }
}

fbsdf::TableData cut(const fbsdf::Table &t, const std::vector<double> &peaks, double tolerance) {
    fbsdf::RetruncateOptions ro;
    ro.tolerance = tolerance;
    return fbsdf::retruncate(t, ro, peaks);
}

// The minipt study's tables: each material's reference and its truncations.
int write_image_tables(const Options &o) {
    make_dirs(o.image_tables);
    for (const auto &s : bench::image_materials()) {
        std::string note;
        const fbsdf::Table ref = reference_table(s, o, o.image_reference_tolerance, note);
        fbsdf::save_scatfun(ref, o.image_tables + "/" + s.name + "_ref.bsdf");
        const std::vector<double> peaks = fbsdf::table_peaks(ref);
        for (double tol : o.image_tolerances) {
            const fbsdf::Table t = fbsdf::Table::from_data(cut(ref, peaks, tol), s.name);
            const std::string path = o.image_tables + "/" + s.name + "_" + fmt("%g", tol) + ".bsdf";
            fbsdf::save_scatfun(t, path);
            std::printf("%s: %zu coefficients (reference %zu)\n", path.c_str(), t.coeff_count(),
                        ref.coeff_count());
        }
    }
    return 0;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// --prepare: projects the reference tables missing from the cache, the
// fixed set's and the image study's, --threads at a time (projection is
// single-threaded and the biggest cost of a first run).
int prepare_references(const Options &o) {
    struct Job {
        bench::TableSpec spec;
        double tolerance;
    };
    std::vector<Job> jobs;
    for (const auto &s : bench::fixed_set())
        if (s.kind != bench::TableSpec::Kind::File)
            jobs.push_back({s, o.reference_tolerance});
    for (const auto &s : bench::image_materials())
        jobs.push_back({s, o.image_reference_tolerance});
    std::vector<Job> missing;
    size_t selected = 0;
    for (const Job &j : jobs)
        if (o.only.empty() ||
            std::find(o.only.begin(), o.only.end(), j.spec.name) != o.only.end()) {
            ++selected;
            if (!file_exists(reference_path(j.spec, o, j.tolerance)))
                missing.push_back(j);
        }
    // Narrowest lobes (the biggest tables) first, so the longest projection
    // does not start last; Lambert is the smallest.
    auto cost = [](const Job &j) {
        if (j.spec.kind == bench::TableSpec::Kind::Lambert)
            return 0.0;
        return 1.0 / (j.spec.alpha_u * j.spec.alpha_v);
    };
    std::stable_sort(missing.begin(), missing.end(),
                     [&](const Job &a, const Job &b) { return cost(a) > cost(b); });
    const auto t0 = std::chrono::steady_clock::now();
    bench::parallel_for(missing.size(), o.threads, [&](size_t k) {
        std::string note;
        reference_table(missing[k].spec, o, missing[k].tolerance, note);
    });
    std::printf("fbsdf_sweep --prepare: %zu of %zu reference tables made (%.1f s wall, %d "
                "threads)\n",
                missing.size(), selected, seconds_since(t0), o.threads);
    return 0;
}

// One point of the sweep once made: the table and its error figures (the
// timings are added afterwards, one table at a time).
struct Made {
    Point point;
    fbsdf::Table table;
};

}  // namespace

int main(int argc, char **argv) {
    Options o = parse(argc, argv);
    if (o.prepare) {
        try {
            return prepare_references(o);
        } catch (const std::exception &e) {
            std::fprintf(stderr, "fbsdf_sweep: %s\n", e.what());
            return 1;
        }
    }
    if (!o.image_tables.empty()) {
        try {
            return write_image_tables(o);
        } catch (const std::exception &e) {
            std::fprintf(stderr, "fbsdf_sweep: %s\n", e.what());
            return 1;
        }
    }
    std::vector<bench::TableSpec> specs;
    for (const auto &s : bench::fixed_set())
        if (o.only.empty() || std::find(o.only.begin(), o.only.end(), s.name) != o.only.end())
            specs.push_back(s);
    if (specs.empty()) {
        std::fprintf(stderr, "fbsdf_sweep: --only matches no table of the fixed set\n");
        return 2;
    }
    const bench::Queries<float> q =
        bench::make_queries<float>(o.queries, bench::Stream::Incoherent, 20140701);
    std::vector<Point> pts;
    std::map<std::string, std::string> notes;
    for (const auto &s : specs) {
        const auto t_spec = std::chrono::steady_clock::now();
        std::string note;
        fbsdf::Table ref;
        try {
            ref = reference_table(s, o, o.reference_tolerance, note);
        } catch (const std::exception &e) {
            std::fprintf(stderr, "fbsdf_sweep: %s: %s (skipped)\n", s.name.c_str(), e.what());
            continue;
        }
        notes[s.name] = note;
        const bench::Model model(s);
        const Directions dirs = make_directions(ref, o.directions);
        const std::vector<double> ref_values = table_values(ref, dirs);
        std::vector<double> model_values;
        if (model.exists())
            for (size_t k = 0; k < dirs.wi.size(); ++k) {
                double v[3];
                model.eval(dirs.wi[k], dirs.wo[k], v);
                model_values.insert(model_values.end(), v, v + 3);
            }
        const std::vector<double> peaks = fbsdf::table_peaks(ref);
        // --write-tables: the file as shipped, or the made table cut to
        // 1e-3 (the f32 point at 1e-3 when the sweep has it, else made here).
        const std::string fixed_path = o.write_tables + "/" + s.name + ".bsdf";
        const bool made_kind = s.kind != bench::TableSpec::Kind::File;
        const bool point_is_fixed =
            std::find(o.tolerances.begin(), o.tolerances.end(), 1e-3) != o.tolerances.end();
        if (!o.write_tables.empty()) {
            make_dirs(o.write_tables);
            if (!made_kind)
                fbsdf::save_scatfun(ref, fixed_path);
            else if (!point_is_fixed)
                fbsdf::save_scatfun(fbsdf::Table::from_data(cut(ref, peaks, 1e-3), s.name),
                                    fixed_path);
        }
        const double setup_s = seconds_since(t_spec);
        struct Want {
            double tolerance;  // 0: the reference itself
            const char *precision;
        };
        std::vector<Want> wants = {{0.0, "f32"}};
        for (double tol : o.tolerances)
            for (const char *prec : {"f32", "f16"})
                wants.push_back({tol, prec});
        double make_s = 0, time_s = 0;
        // Chunks of --threads points: their tables and errors are made in
        // parallel, then timed one after the other with nothing else running.
        const size_t chunk = size_t(std::max(1, o.threads));
        for (size_t first = 0; first < wants.size(); first += chunk) {
            const size_t count = std::min(chunk, wants.size() - first);
            std::vector<Made> made(count);
            const auto t_make = std::chrono::steady_clock::now();
            bench::parallel_for(count, o.threads, [&](size_t k) {
                const Want &w = wants[first + k];
                const bool f16 = std::string(w.precision) == "f16";
                fbsdf::TableData d = w.tolerance > 0 ? cut(ref, peaks, w.tolerance) : ref.float_data();
                if (f16)
                    d = bench::round_to_half(std::move(d));
                Made &m = made[k];
                m.table = w.tolerance > 0 || f16 ? fbsdf::Table::from_data(std::move(d), s.name)
                                                 : ref;
                const fbsdf::Table &t = m.table;
                Point &p = m.point;
                p.table = s.name;
                p.precision = w.precision;
                p.tolerance = w.tolerance;
                p.coefficients = t.coeff_count();
                p.bytes = double(fbsdf::fbsdf_bytes(
                    t, f16 ? fbsdf::Precision::f16 : fbsdf::Precision::f32));
                p.scatfun_bytes = double(fbsdf::scatfun_bytes(t));
                p.max_s = t.max_order_s();
                p.max_d = t.max_order_d();
                if (!o.write_tables.empty() && made_kind && point_is_fixed && !f16 &&
                    w.tolerance == 1e-3)
                    fbsdf::save_scatfun(t, fixed_path);
                const std::vector<double> v = table_values(t, dirs);
                p.vs_ref = compare(v, ref_values);
                p.has_model = model.exists();
                if (p.has_model)
                    p.vs_model = compare(v, model_values);
            });
            make_s += seconds_since(t_make);
            for (Made &m : made) {
                Point &p = m.point;
                const auto t_time = std::chrono::steady_clock::now();
                time_table(m.table, o, q, p);
                time_s += seconds_since(t_time);
                pts.push_back(p);
                std::printf("%-26s tol %-9s %s  coeffs %9zu  K %2d md %4d  eval %7.0f ns "
                            "(cpu %6.0f)  sample %7.0f ns (cpu %6.0f)  rms/ref %.2e  max/ref %.2e",
                            s.name.c_str(),
                            p.tolerance > 0 ? fmt("%g", p.tolerance).c_str() : "reference",
                            p.precision.c_str(), p.coefficients, p.max_s, p.max_d, p.ns_eval,
                            p.cpu_eval, p.ns_sample, p.cpu_sample, p.vs_ref.rms, p.vs_ref.max);
                if (p.has_model)
                    std::printf("  rms/model %.2e  max/model %.2e", p.vs_model.rms, p.vs_model.max);
                std::printf("\n");
                std::fflush(stdout);
            }
        }
        std::printf("%-26s time: reference and setup %.1f s, making %zu tables and their errors "
                    "%.1f s (%d threads), timing %.1f s (wall)\n",
                    s.name.c_str(), setup_s, wants.size() - 1, make_s, o.threads, time_s);
        std::fflush(stdout);
        write_results(o, pts, specs, notes);
    }
    write_plots(o, pts, specs);
    return 0;
}
