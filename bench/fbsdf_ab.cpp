// fbsdf_ab: two copies of the library (two revisions of include/, see
// scripts/bench-ab.sh) timed side by side in one process. Each round runs
// the same chunk of queries through copy a and copy b, in alternating order,
// and the ratio of the two times is kept: a host whose speed drifts over
// seconds (a shared VM) slows both sides of a round alike, so the median of
// the per-round ratios resolves a 1-2 % difference where separate runs of
// fbsdf_bench scatter by 20 % or more (docs/bench.md). Output, per call and
// type:
//   AB <table> <call>/<type>/<stream> <ns_a> <ns_b> <b_over_a> <q25> <q75> <rounds> <same|differ>
// ns_a, ns_b: median ns per call; b_over_a: median per-round ratio, q25 and
// q75 its quartiles; same: both copies' outputs agree bit for bit on the
// whole query set.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "ab_copy.hpp"
#include "cli.hpp"
#include "harness.hpp"

namespace {

[[noreturn]] void usage(int code) {
    std::fprintf(code ? stderr : stdout,
                 "usage: fbsdf_ab --table FILE [options]\n"
                 "  --table FILE     table to time (SCATFUN or .fbsdf; repeatable)\n"
                 "  --rounds N       rounds per call and type (default 300)\n"
                 "  --chunk N        queries per round and copy (default 4000)\n"
                 "  --queries N      size of the query set the chunks walk (default 200000)\n"
                 "  --calls LIST     eval,pdf,eval_pdf,sample (default all)\n"
                 "  --types LIST     f32,f64 (default f32)\n"
                 "  --streams LIST   incoherent,coherent,transmission,repeated (default\n"
                 "                   incoherent)\n"
                 "  --seed N         query seed (default 20140701)\n"
                 "  --grid           both copies sample and give the pdf with a SamplingGrid\n"
                 "                   built at load (the grid sampler; eval is unchanged)\n"
                 "  --fourier        both copies with Density::fourier, the two-step\n"
                 "                   Fourier density (eval is unchanged)\n"
                 "  --expect-same    exit status 1 unless both copies agree bit for bit (an\n"
                 "                   a/a build: the check that the two copies are kept apart)\n"
                 "Exit status 1 when a table does not load in either copy.\n");
    std::exit(code);
}

double quantile(std::vector<double> v, double f) {
    std::sort(v.begin(), v.end());
    return v[size_t(f * double(v.size() - 1) + 0.5)];
}

template <typename T>
std::vector<T> flat(const bench::Queries<T> &q) {
    std::vector<T> out(8 * q.size());
    for (size_t i = 0; i < q.size(); ++i) {
        T *x = &out[8 * i];
        x[0] = q.wi[i].x, x[1] = q.wi[i].y, x[2] = q.wi[i].z;
        x[3] = q.wo[i].x, x[4] = q.wo[i].y, x[5] = q.wo[i].z;
        x[6] = q.u1[i], x[7] = q.u2[i];
    }
    return out;
}

template <typename T>
double run(const fbsdf_ab::Copy *c, const void *h, int call, const T *q, size_t n, uint64_t *hash) {
    if constexpr (sizeof(T) == 4)
        return c->run_f(h, call, q, n, hash);
    else
        return c->run_d(h, call, q, n, hash);
}

struct Options {
    std::vector<std::string> tables, calls{"eval", "pdf", "eval_pdf", "sample"}, types{"f32"};
    std::vector<bench::Stream> streams{bench::Stream::Incoherent};
    size_t rounds = 300, chunk = 4000, queries = 200000, seed = 20140701;
    bool expect_same = false, grid = false, fourier = false;
};

// Returns the number of calls whose outputs differ between the copies.
template <typename T>
int measure(const Options &o, const std::string &name, const void *ha, const void *hb,
             bench::Stream stream) {
    const fbsdf_ab::Copy *ca = fbsdf_ab_copy_a(), *cb = fbsdf_ab_copy_b();
    const std::vector<T> q = flat(bench::make_queries<T>(o.queries, stream, o.seed));
    const size_t n = o.queries, chunk = std::min(o.chunk, n);
    const char *type = sizeof(T) == 4 ? "f32" : "f64";
    int differ = 0;
    for (const std::string &call_name : o.calls) {
        const int call = call_name == "eval" ? fbsdf_ab::kEval
                         : call_name == "pdf" ? fbsdf_ab::kPdf
                         : call_name == "eval_pdf" ? fbsdf_ab::kEvalPdf
                                                   : fbsdf_ab::kSample;
        uint64_t hash_a = 0, hash_b = 0;
        run<T>(ca, ha, call, q.data(), n, &hash_a);  // also the warm-up
        run<T>(cb, hb, call, q.data(), n, &hash_b);
        differ += hash_a != hash_b;
        std::vector<double> ta, tb, ratio;
        double sink = 0;
        size_t at = 0;
        for (size_t r = 0; r < o.rounds; ++r) {
            double t[2];
            for (int k = 0; k < 2; ++k) {
                const bool a = (r % 2 == 0) == (k == 0);  // a first in even rounds
                const auto t0 = std::chrono::steady_clock::now();
                sink += run<T>(a ? ca : cb, a ? ha : hb, call, q.data() + 8 * at, chunk, nullptr);
                const auto t1 = std::chrono::steady_clock::now();
                const double ns = std::chrono::duration<double, std::nano>(t1 - t0).count();
                t[a ? 0 : 1] = ns / double(chunk);
            }
            ta.push_back(t[0]);
            tb.push_back(t[1]);
            ratio.push_back(t[1] / t[0]);
            at = at + 2 * chunk <= n ? at + chunk : 0;
        }
        std::printf("AB %s %s/%s/%s %.2f %.2f %.4f %.4f %.4f %zu %s\n", name.c_str(),
                    call_name.c_str(), type, bench::stream_name(stream), bench::median(ta),
                    bench::median(tb), bench::median(ratio), quantile(ratio, 0.25),
                    quantile(ratio, 0.75), o.rounds, hash_a == hash_b ? "same" : "differ");
        std::fflush(stdout);
        if (sink != sink)  // keeps the sums alive; NaN outputs would also show here
            std::printf("# %s %s: NaN in the outputs\n", name.c_str(), call_name.c_str());
    }
    return differ;
}

}  // namespace

int main(int argc, char **argv) {
    Options o;
    const bench::Args args{"fbsdf_ab", argc, argv, usage};
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--table")
            o.tables.push_back(args.value(i));
        else if (a == "--rounds")
            o.rounds = args.count(i);
        else if (a == "--chunk")
            o.chunk = args.count(i);
        else if (a == "--queries")
            o.queries = args.count(i);
        else if (a == "--seed")
            o.seed = args.count(i);
        else if (a == "--expect-same")
            o.expect_same = true;
        else if (a == "--grid")
            o.grid = true;
        else if (a == "--fourier")
            o.fourier = true;
        else if (a == "--calls") {
            o.calls = bench::split_list(args.value(i));
            for (const auto &c : o.calls)
                if (c != "eval" && c != "pdf" && c != "eval_pdf" && c != "sample")
                    args.fail("--calls: expected eval, pdf, eval_pdf or sample, got '" + c + "'");
        } else if (a == "--types") {
            o.types = bench::split_list(args.value(i));
            for (const auto &t : o.types)
                if (t != "f32" && t != "f64")
                    args.fail("--types: expected f32 or f64, got '" + t + "'");
        } else if (a == "--streams") {
            o.streams.clear();
            for (const auto &s : bench::split_list(args.value(i))) {
                bench::Stream st;
                if (!bench::stream_from_name(s, st))
                    args.fail("--streams: expected incoherent, coherent, transmission or repeated, "
                              "got '" + s + "'");
                o.streams.push_back(st);
            }
        } else if (a == "--help" || a == "-h")
            usage(0);
        else
            args.fail("unknown option '" + a + "'");
    }
    if (o.tables.empty() || o.calls.empty() || o.types.empty() || o.streams.empty())
        usage(2);
    std::printf("# fbsdf_ab: %zu rounds of %zu queries per copy, a and b alternating first%s\n",
                o.rounds, std::min(o.chunk, o.queries),
                o.fourier ? ", Fourier density" : o.grid ? ", grid sampler" : "");
    const int density = o.fourier ? fbsdf_ab::kFourier
                        : o.grid  ? fbsdf_ab::kSamplingGrid
                                  : fbsdf_ab::kTableGrid;
    int status = 0, differ = 0;
    for (const std::string &path : o.tables) {
        char err[512] = {0};
        void *ha = fbsdf_ab_copy_a()->load(path.c_str(), density, err, sizeof err);
        if (!ha) {
            std::fprintf(stderr, "fbsdf_ab: copy a: %s\n", err);
            status = 1;
            continue;
        }
        void *hb = fbsdf_ab_copy_b()->load(path.c_str(), density, err, sizeof err);
        if (!hb) {
            std::fprintf(stderr, "fbsdf_ab: copy b: %s\n", err);
            fbsdf_ab_copy_a()->release(ha);
            status = 1;
            continue;
        }
        std::string name = path.substr(path.find_last_of('/') + 1);
        name = name.substr(0, name.find_last_of('.'));
        for (bench::Stream s : o.streams)
            for (const std::string &t : o.types) {
                differ += t == "f32" ? measure<float>(o, name, ha, hb, s)
                                     : measure<double>(o, name, ha, hb, s);
            }
        fbsdf_ab_copy_a()->release(ha);
        fbsdf_ab_copy_b()->release(hb);
    }
    if (o.expect_same && differ) {
        std::fprintf(stderr, "fbsdf_ab: the copies differ on %d call(s)\n", differ);
        status = 1;
    }
    return status;
}
