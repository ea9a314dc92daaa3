// fbsdf_layered: time and memory of make_layered (docs/layered.md section 7)
// on the stacks of the layering benchmark, at the shared tables' quadrature
// (120 nodes) and orders (267) unless told otherwise. Each stack is made
// `--rounds` times, the stacks alternating, and the medians are printed, one
// line per stack:
//   LAYERED <stack> quadrature=<n> orders=<M> threads=<t> total=<s>
//       projection=<s> adding=<s> output=<s> layers=<ts> doubling=<ts>
//       add=<ts> working_mb=<MB> peak_rss_mb=<MB>
// (one line; seconds are wall, ts thread-seconds summed over the threads of
// the per-order phase `adding`; peak_rss_mb is the process's peak so far).
// Not a test: it never fails on timing.

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <fourierbsdf/build/layered.hpp>

#if !defined(_WIN32)
#include <sys/resource.h>
#endif

namespace {

struct Recipe {
    const char *name;
    std::vector<const char *> layers;
};

// layerlab's gold (RGB index integrated against CIE curves), absolute: the
// stack divides by the coating's 1.5 as layerlab does.
#define FBSDF_BENCH_GOLD                                                                       \
    "conductor eta=0.214763,0.559644,2.165741 k=5.974001,3.581166,2.403684 alpha=0.1 "      \
    "distribution=beckmann"

const Recipe kRecipes[] = {
    {"coated_diffuse", {"dielectric eta=1.5 alpha=0.1", "lambert albedo=0.8,0.5,0.2"}},
    {"coated_gold", {"dielectric eta=1.5 alpha=0.1 distribution=beckmann", FBSDF_BENCH_GOLD}},
    {"coated_gold_medium",
     {"dielectric eta=1.5 alpha=0.1 distribution=beckmann",
      "medium tau=0.5 albedo=0.9,0.8,0.7 g=0.5", FBSDF_BENCH_GOLD}},
};

double peak_rss_mb() {
#if !defined(_WIN32)
    struct rusage u;
    if (getrusage(RUSAGE_SELF, &u) == 0)
        return double(u.ru_maxrss) / 1024.0;
#endif
    return 0.0;
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : v[v.size() / 2];
}

void usage(int code) {
    std::fprintf(code ? stderr : stdout,
                 "usage: fbsdf_layered [--rounds R] [--threads T] [--nodes N] [--orders M]\n"
                 "                     [--stack coated_diffuse|coated_gold|coated_gold_medium]\n"
                 "  defaults: 5 rounds, 2 threads, 120 nodes, 267 orders, every stack\n");
    std::exit(code);
}

}  // namespace

int main(int argc, char **argv) {
    int rounds = 5, threads = 2, nodes = 120, orders = 267;
    std::string only;
    for (int k = 1; k < argc; ++k) {
        const std::string a = argv[k];
        auto value = [&]() -> int {
            if (k + 1 >= argc)
                usage(2);
            char *end = nullptr;
            const long v = std::strtol(argv[++k], &end, 10);
            if (!end || *end || v <= 0 || v > 100000)
                usage(2);
            return int(v);
        };
        if (a == "--rounds")
            rounds = value();
        else if (a == "--threads")
            threads = value();
        else if (a == "--nodes")
            nodes = value();
        else if (a == "--orders")
            orders = value();
        else if (a == "--stack" && k + 1 < argc)
            only = argv[++k];
        else if (a == "--help" || a == "-h")
            usage(0);
        else
            usage(2);
    }
    std::vector<const Recipe *> recipes;
    for (const Recipe &r : kRecipes)
        if (only.empty() || only == r.name)
            recipes.push_back(&r);
    if (recipes.empty())
        usage(2);
    std::vector<fbsdf::Stack> stacks;
    for (const Recipe *r : recipes) {
        fbsdf::Stack s;
        for (const char *spec : r->layers)
            s.layers.push_back(fbsdf::parse_layer_spec(spec, s.layers.size()));
        stacks.push_back(s);
    }
    fbsdf::LayeredOptions opt;
    opt.nodes = nodes;
    opt.max_orders = orders;
    opt.threads = threads;
    std::vector<std::vector<fbsdf::LayeredReport>> reports(stacks.size());
    std::vector<double> peaks(stacks.size(), 0.0);
    try {
        for (int round = 0; round < rounds; ++round)
            for (size_t k = 0; k < stacks.size(); ++k) {
                fbsdf::LayeredReport rep;
                const fbsdf::TableData t = fbsdf::make_layered(stacks[k], opt, &rep);
                if (t.coeffs.empty())
                    throw fbsdf::Error("empty table");
                reports[k].push_back(rep);
                peaks[k] = peak_rss_mb();
            }
    } catch (const std::exception &e) {
        std::fprintf(stderr, "fbsdf_layered: %s\n", e.what());
        return 1;
    }
    for (size_t k = 0; k < stacks.size(); ++k) {
        auto med = [&](double fbsdf::LayeredReport::*field) {
            std::vector<double> v;
            for (const fbsdf::LayeredReport &r : reports[k])
                v.push_back(r.*field);
            return median(v);
        };
        const fbsdf::LayeredReport &r = reports[k].front();
        std::printf("LAYERED %s quadrature=%d orders=%d threads=%d total=%.4f projection=%.4f "
                    "adding=%.4f output=%.4f layers=%.4f doubling=%.4f add=%.4f "
                    "working_mb=%.1f peak_rss_mb=%.1f\n",
                    recipes[k]->name, r.quadrature_nodes, r.orders, r.threads,
                    med(&fbsdf::LayeredReport::seconds_total),
                    med(&fbsdf::LayeredReport::seconds_projection),
                    med(&fbsdf::LayeredReport::seconds_adding),
                    med(&fbsdf::LayeredReport::seconds_output),
                    med(&fbsdf::LayeredReport::thread_seconds_layers),
                    med(&fbsdf::LayeredReport::thread_seconds_doubling),
                    med(&fbsdf::LayeredReport::thread_seconds_adding),
                    double(r.working_bytes) / 1e6, peaks[k]);
    }
    return 0;
}
