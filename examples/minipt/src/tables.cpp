#include "tables.hpp"

#include <chrono>
#include <cstdio>
#include <functional>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <system_error>

#include <unistd.h>

#ifndef MINIPT_PROJECTOR_HASH
#define MINIPT_PROJECTOR_HASH ""
#endif

#if __has_include(<fourierbsdf/build/project.hpp>)
#include <fourierbsdf/build/analytic.hpp>
#include <fourierbsdf/build/layered.hpp>
#include <fourierbsdf/build/project.hpp>
#define MINIPT_HAVE_PROJECT 1
#else
#define MINIPT_HAVE_PROJECT 0
#endif

namespace minipt {

fbsdf::Table make_lambert_table(const Color &albedo) {
    const float side[] = {1e-3f, 0.25f, 0.5f, 0.75f, 1.0f};
    std::vector<float> nodes;
    for (int k = 4; k >= 0; --k) nodes.push_back(-side[k]);
    nodes.push_back(-0.0f);  // first zero: end of the lower hemisphere
    nodes.push_back(0.0f);   // second zero: start of the upper one
    for (float x : side) nodes.push_back(x);
    const int n = int(nodes.size());

    fbsdf::TableData d;
    d.nodes = nodes;
    d.channels = 3;
    d.pairs.resize(size_t(n) * n);
    const float chan[3] = {table_luminance(albedo), albedo.r, albedo.b};  // Y, R, B
    const int first_zero = 5;
    for (int i = 0; i < n; ++i) {
        const bool lower = i <= first_zero;  // mu_i < 0, or the first zero
        for (int o = 0; o < n; ++o) {
            // Reflection pairs have mu_i and mu_o of opposite signs.
            const bool reflection = lower ? o > first_zero + 1 : o < first_zero;
            if (!reflection)
                continue;
            fbsdf::TableData::Pair &p = d.pairs[size_t(i) * n + o];
            p.offset = uint32_t(d.coeffs.size());
            p.ms = 1;
            p.md = 1;
            for (float c : chan) d.coeffs.push_back(c * std::abs(nodes[o]) * kInvPi);
        }
    }
    std::ostringstream meta;
    meta << "{\"made_by\": \"minipt make_lambert_table\", \"albedo\": [" << albedo.r << ", "
         << albedo.g << ", " << albedo.b << "]}";
    d.metadata = meta.str();
    return fbsdf::Table::from_data(std::move(d), "<lambert table>");
}

bool have_projection() { return MINIPT_HAVE_PROJECT != 0; }

std::string default_cache_dir() {
    if (const char *env = std::getenv("MINIPT_CACHE_DIR"))
        return env;
#ifdef MINIPT_DEFAULT_CACHE_DIR
    return MINIPT_DEFAULT_CACHE_DIR;
#else
    return "";
#endif
}

namespace {

// FNV-1a, 64 bit: names a cache file after everything that determines it.
uint64_t fnv1a(const std::string &s) {
    uint64_t h = 1469598103934665603ull;
    for (unsigned char c : s) {
        h ^= c;
        h *= 1099511628211ull;
    }
    return h;
}

#if MINIPT_HAVE_PROJECT
template <class Model>
fbsdf::TableData project_model(const Model &model, const AnalyticSpec &spec, int channels) {
    fbsdf::ProjectOptions opt;
    opt.nodes = spec.nodes;
    opt.max_order_d = spec.max_order_d;
    opt.max_order_s = spec.max_order_s;
    opt.tolerance = spec.tolerance;
    opt.channels = channels;  // 1 for monochrome models: a third of the work per query
    return fbsdf::project(model, opt);
}
#endif

#if MINIPT_HAVE_PROJECT
// The table of `key` from cache_dir (empty: no cache), or make()'s, then
// cached under stem-<hash of key>.bsdf. `verb` says how make() makes it.
std::shared_ptr<const fbsdf::Table> cached_table(const std::string &stem, const std::string &key,
                                                 const std::string &cache_dir,
                                                 const std::function<fbsdf::TableData()> &make,
                                                 const char *verb, std::string *what) {
    char name[64];
    std::snprintf(name, sizeof name, "%s-%016llx.bsdf", stem.c_str(),
                  static_cast<unsigned long long>(fnv1a(key)));
    namespace fs = std::filesystem;
    const fs::path file = cache_dir.empty() ? fs::path() : fs::path(cache_dir) / name;
    std::error_code ec;
    if (!file.empty() && fs::exists(file, ec)) {
        try {
            auto t = std::make_shared<const fbsdf::Table>(fbsdf::Table::load(file.string()));
            if (what)
                *what = "cached " + file.string();
            return t;
        } catch (const std::exception &e) {
            std::fprintf(stderr, "minipt: ignoring unreadable cache file (%s)\n", e.what());
        }
    }
    const auto t0 = std::chrono::steady_clock::now();
    auto t = std::make_shared<const fbsdf::Table>(fbsdf::Table::from_data(make(), stem));
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::ostringstream msg;
    msg.precision(3);
    msg << verb << " in " << secs << " s";
    if (!file.empty()) {
        // Write to a name of this process first, then rename: concurrent runs
        // (ctest -j) never read or write half a file.
        fs::create_directories(file.parent_path(), ec);
        const fs::path tmp = file.string() + ".tmp" + std::to_string(long(getpid()));
        try {
            fbsdf::save_scatfun(*t, tmp.string());
            fs::rename(tmp, file, ec);
            if (ec) {
                fs::remove(tmp, ec);
                msg << " (not cached: cannot rename into " << file.string() << ")";
            } else {
                msg << ", cached as " << file.string();
            }
        } catch (const std::exception &e) {
            msg << " (not cached: " << e.what() << ")";
        }
    }
    if (what)
        *what = msg.str();
    return t;
}
#endif

}  // namespace

std::shared_ptr<const fbsdf::Table> project_cached(const AnalyticSpec &spec,
                                                   const std::string &cache_dir,
                                                   std::string *what) {
#if MINIPT_HAVE_PROJECT
    namespace an = fbsdf::analytic;
    const an::Distribution dist = spec.ggx ? an::Distribution::GGX : an::Distribution::Beckmann;
    an::Lambert lambert;
    an::Conductor conductor;
    an::Dielectric dielectric;
    std::string describe, stem;
    switch (spec.model) {
    case AnalyticSpec::Model::Lambert:
        lambert.albedo = {spec.albedo.r, spec.albedo.g, spec.albedo.b};
        describe = lambert.describe();
        stem = "lambert";
        break;
    case AnalyticSpec::Model::Conductor:
        conductor.distribution = dist;
        conductor.alpha_u = spec.alpha_u;
        conductor.alpha_v = spec.alpha_v;
        if (spec.custom_ior) {
            conductor.eta = {spec.ior_eta.r, spec.ior_eta.g, spec.ior_eta.b};
            conductor.k = {spec.ior_k.r, spec.ior_k.g, spec.ior_k.b};
        } else if (!an::find_metal(spec.metal, conductor.eta, conductor.k))
            throw std::runtime_error("conductor: unknown metal '" + spec.metal +
                                     "' (expected Au, Ag, Al, Cu, Cr or mirror)");
        conductor.two_sided = false;  // minipt turns opaque frames towards wi
        describe = conductor.describe();
        stem = "conductor";
        break;
    case AnalyticSpec::Model::Dielectric:
        dielectric.distribution = dist;
        dielectric.alpha = spec.alpha_u;
        dielectric.eta = spec.eta;
        describe = dielectric.describe();
        stem = "dielectric";
        break;
    }
    std::ostringstream key;
    key << describe << " nodes=" << spec.nodes << " md=" << spec.max_order_d
        << " ms=" << spec.max_order_s << " tol=" << spec.tolerance << " channels="
        << (spec.model == AnalyticSpec::Model::Dielectric ? 1 : 3) << " fbsdf "
        << FBSDF_VERSION_STRING << " projector " << MINIPT_PROJECTOR_HASH;
    return cached_table(stem, key.str(), cache_dir, [&] {
        fbsdf::TableData data;
        switch (spec.model) {
        case AnalyticSpec::Model::Lambert: data = project_model(lambert, spec, 3); break;
        case AnalyticSpec::Model::Conductor: data = project_model(conductor, spec, 3); break;
        case AnalyticSpec::Model::Dielectric: data = project_model(dielectric, spec, 1); break;
        }
        return data;
    }, "projected", what);
#else
    (void)spec;
    (void)cache_dir;
    (void)what;
    throw std::runtime_error("this minipt was built without fourierbsdf/project.hpp: analytic "
                             "materials other than 'lambert' / 'lambert_table' need it");
#endif
}

std::shared_ptr<const fbsdf::Table> layered_cached(const LayeredSpec &spec,
                                                   const std::string &cache_dir,
                                                   std::string *what) {
#if MINIPT_HAVE_PROJECT
    fbsdf::Stack stack;
    for (size_t k = 0; k < spec.layers.size(); ++k)
        stack.layers.push_back(fbsdf::parse_layer_spec(spec.layers[k], k));
    fbsdf::validate_stack(stack);
    fbsdf::LayeredOptions opt;
    opt.nodes = spec.nodes;
    opt.max_orders = spec.max_orders;
    if (spec.tolerance > 0.0f)
        opt.tolerance = spec.tolerance;
    std::ostringstream key;
    key << "layered " << fbsdf::describe_stack(stack) << " nodes=" << opt.nodes
        << " orders=" << opt.max_orders << " tol=" << opt.tolerance << " fbsdf "
        << FBSDF_VERSION_STRING << " projector " << MINIPT_PROJECTOR_HASH;
    return cached_table("layered", key.str(), cache_dir,
                        [&] { return fbsdf::make_layered(stack, opt); }, "layered", what);
#else
    (void)spec;
    (void)cache_dir;
    (void)what;
    throw std::runtime_error("this minipt was built without fourierbsdf/build/project.hpp: "
                             "layered materials need it");
#endif
}

}  // namespace minipt
