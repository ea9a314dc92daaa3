// Python bindings of fourierbsdf (nanobind): the module `fourierbsdf._core`.
// The Python package (python/fourierbsdf/) checks shapes and dtypes and calls
// these functions with C-contiguous arrays of the BSDF's own precision.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <fourierbsdf/fourierbsdf.hpp>
#include <fourierbsdf/build/analytic.hpp>
#include <fourierbsdf/build/layer_spec.hpp>
#include <fourierbsdf/build/layered.hpp>
#include <fourierbsdf/build/project.hpp>
#include <fourierbsdf/io/fbsdf.hpp>
#include <fourierbsdf/io/scatfun.hpp>

namespace nb = nanobind;
using namespace nb::literals;

namespace {

// ---------------------------------------------------------------------------
// Table

struct PyTable {
    std::shared_ptr<const fbsdf::Table> t;
};

PyTable load_table(const std::string &path, bool keep_f16, int threads) {
    if (threads < 0)
        throw nb::value_error("threads: expected 0 (automatic) or a positive count");
    fbsdf::LoadOptions o;
    o.keep_f16 = keep_f16;
    o.threads = threads;
    fbsdf::Table t;
    {
        nb::gil_scoped_release release;
        t = fbsdf::Table::load(path, o);
    }
    return PyTable{std::make_shared<const fbsdf::Table>(std::move(t))};
}

void save_table(const PyTable &pt, const std::string &path, const std::string &format,
                const std::string &precision, bool sampling_tables) {
    fbsdf::Precision p;
    if (precision == "f32")
        p = fbsdf::Precision::f32;
    else if (precision == "f16")
        p = fbsdf::Precision::f16;
    else
        throw nb::value_error(("precision: expected 'f32' or 'f16', got '" + precision + "'").c_str());
    if (format == "scatfun") {
        if (p == fbsdf::Precision::f16)
            throw nb::value_error("precision 'f16': SCATFUN files store float32 coefficients");
        nb::gil_scoped_release release;
        fbsdf::save_scatfun(*pt.t, path);
    } else if (format == "fbsdf") {
        fbsdf::FbsdfOptions o;
        o.precision = p;
        o.sampling_tables = sampling_tables;
        nb::gil_scoped_release release;
        fbsdf::save_fbsdf(*pt.t, path, o);
    } else {
        throw nb::value_error(("format: expected 'fbsdf' or 'scatfun', got '" + format + "'").c_str());
    }
}

size_t nonempty_pairs(const fbsdf::Table &t) {
    size_t n = 0;
    for (int i = 0; i < t.node_count(); ++i)
        for (int o = 0; o < t.node_count(); ++o)
            n += t.pair(i, o).ms != 0;
    return n;
}

nb::dict table_info(const PyTable &pt) {
    const fbsdf::Table &t = *pt.t;
    nb::dict d;
    d["name"] = t.name();
    d["kind"] = t.anisotropic() ? "anisotropic" : "isotropic";
    d["nodes"] = t.node_count();
    d["max_order_s"] = t.max_order_s();
    d["max_order_d"] = t.max_order_d();
    d["channels"] = t.channels();
    d["eta"] = double(t.eta());
    d["alpha"] = nb::make_tuple(double(t.data().alpha[0]), double(t.data().alpha[1]));
    d["pairs"] = size_t(t.node_count()) * size_t(t.node_count());
    d["nonempty_pairs"] = nonempty_pairs(t);
    d["coefficients"] = t.coeff_count();
    d["coefficient_storage"] = t.f16() ? "f16" : "f32";
    d["memory_bytes"] = t.memory_bytes();
    d["scatfun_bytes"] = fbsdf::scatfun_bytes(t);
    d["fbsdf_bytes"] = nb::make_tuple(fbsdf::fbsdf_bytes(t, fbsdf::Precision::f32),
                                      fbsdf::fbsdf_bytes(t, fbsdf::Precision::f16));
    d["metadata"] = t.metadata();
    // Which parts hold coefficients: (wi side, wo side) with the table's
    // mu_i = wi.z, mu_o = -wo.z (docs/api.md), so reflection is mu_i * mu_o < 0.
    bool part[2][2] = {{false, false}, {false, false}};  // [front?][reflection?]
    const float *x = t.nodes();
    for (int i = 0; i < t.node_count(); ++i)
        for (int o = 0; o < t.node_count(); ++o)
            if (t.pair(i, o).ms != 0 && x[i] != 0.0f && x[o] != 0.0f)
                part[x[i] > 0.0f][(x[i] > 0.0f) != (x[o] > 0.0f)] = true;
    d["front_reflection"] = part[1][1];
    d["front_transmission"] = part[1][0];
    d["back_reflection"] = part[0][1];
    d["back_transmission"] = part[0][0];
    return d;
}

nb::ndarray<nb::numpy, float, nb::shape<-1>> table_nodes(const PyTable &pt) {
    const size_t n = size_t(pt.t->node_count());
    float *p = new float[n];
    std::copy(pt.t->nodes(), pt.t->nodes() + n, p);
    nb::capsule owner(p, [](void *q) noexcept { delete[] static_cast<float *>(q); });
    return nb::ndarray<nb::numpy, float, nb::shape<-1>>(p, {n}, owner);
}

// ---------------------------------------------------------------------------
// make: the models of `fbsdf make` (tools/make.cpp), with its checks.

namespace an = fbsdf::analytic;

struct Params {
    nb::dict d;
    bool has(const char *k) const { return d.contains(k) && !d[k].is_none(); }
    double number(const char *k) const { return nb::cast<double>(d[k]); }
    int integer(const char *k) const { return nb::cast<int>(d[k]); }
    std::vector<double> list(const char *k, size_t count) const {
        nb::handle h = d[k];
        std::vector<double> v;
        if (nb::isinstance<nb::float_>(h) || nb::isinstance<nb::int_>(h))
            v.assign(count, nb::cast<double>(h));
        else
            v = nb::cast<std::vector<double>>(h);
        if (v.size() != count)
            throw nb::value_error((std::string(k) + ": expected 1 or " + std::to_string(count) +
                                   " values, got " + std::to_string(v.size()))
                                      .c_str());
        return v;
    }
};

[[noreturn]] void bad(const std::string &msg) { throw nb::value_error(msg.c_str()); }

double positive(const Params &p, const char *k) {
    double v = p.number(k);
    if (!(v > 0.0 && std::isfinite(v)))
        bad(std::string(k) + ": expected a positive value");
    return v;
}

template <class Model>
nb::tuple project_model(const Model &model, const fbsdf::ProjectOptions &opt,
                        const std::string &name) {
    fbsdf::ProjectReport rep;
    fbsdf::Table t;
    {
        nb::gil_scoped_release release;
        fbsdf::TableData data = fbsdf::project(model, opt, &rep);
        try {
            t = fbsdf::Table::from_data(std::move(data), name);
        } catch (const fbsdf::Error &e) {
            throw fbsdf::Error(std::string("the model's parameters give no valid table (") +
                               e.what() + "): try less extreme alpha, eta, k");
        }
    }
    nb::dict r;
    r["model"] = model.describe();
    r["max_truncation_error"] = rep.max_truncation_error;
    r["max_alias_estimate"] = rep.max_alias_estimate;
    r["model_evaluations"] = rep.model_evaluations;
    return nb::make_tuple(PyTable{std::make_shared<const fbsdf::Table>(std::move(t))}, r);
}

an::Distribution distribution(const Params &p) {
    if (!p.has("distribution"))
        return an::Distribution::GGX;
    std::string s = nb::cast<std::string>(p.d["distribution"]);
    if (s == "ggx")
        return an::Distribution::GGX;
    if (s == "beckmann")
        return an::Distribution::Beckmann;
    bad("distribution: expected 'ggx' or 'beckmann', got '" + s + "'");
}

nb::tuple make_table(const std::string &model, nb::dict kwargs) {
    const Params p{kwargs};
    static const char *common[] = {"nodes",     "max_order_s", "max_order_d",
                                   "tolerance", "floor",       "channels"};
    static const char *lambert[] = {"albedo"};
    static const char *conductor[] = {"distribution", "alpha", "alpha_u", "alpha_v",
                                      "material",     "eta",   "k",       "two_sided"};
    static const char *dielectric[] = {"distribution", "alpha", "eta"};
    auto allowed = [&](const std::string &key) {
        for (const char *k : common)
            if (key == k)
                return true;
        auto in = [&](const char *const *b, const char *const *e) {
            return std::find_if(b, e, [&](const char *k) { return key == k; }) != e;
        };
        if (model == "lambert")
            return in(std::begin(lambert), std::end(lambert));
        if (model == "conductor")
            return in(std::begin(conductor), std::end(conductor));
        return in(std::begin(dielectric), std::end(dielectric));
    };
    if (model != "lambert" && model != "conductor" && model != "dielectric")
        bad("unknown model '" + model + "' (expected lambert, conductor, dielectric)");
    for (auto item : kwargs) {
        std::string key = nb::cast<std::string>(item.first);
        if (!allowed(key))
            bad("unexpected argument '" + key + "' for model " + model);
    }

    fbsdf::ProjectOptions opt;
    opt.channels = model == "dielectric" ? 1 : 3;
    if (p.has("nodes"))
        opt.nodes = p.integer("nodes");
    if (p.has("max_order_s"))
        opt.max_order_s = p.integer("max_order_s");
    if (p.has("max_order_d"))
        opt.max_order_d = p.integer("max_order_d");
    if (p.has("tolerance")) {
        opt.tolerance = p.number("tolerance");
        // (Not given: 0, the projector's automatic tolerance.)
        if (!(opt.tolerance > 0.0 && std::isfinite(opt.tolerance)))
            bad("tolerance: expected a positive value");
    }
    if (p.has("floor")) {
        opt.floor = p.number("floor");
        if (!(opt.floor >= 0.0 && opt.floor <= 1.0))
            bad("floor: expected a value in [0, 1]");
    }
    if (p.has("channels"))
        opt.channels = p.integer("channels");
    if (opt.max_order_s < 0 || opt.max_order_d < 0)
        bad("max orders: expected non-negative values");
    if (opt.channels != 1 && opt.channels != 3)
        bad("channels: expected 1 or 3");
    if (opt.nodes != 0 && (opt.nodes < 4 || opt.nodes % 2 != 0 || opt.nodes > 4096))
        bad("nodes: expected an even count >= 4 (or 0: automatic)");
    const std::string name = "<fourierbsdf.make " + model + ">";

    if (model == "lambert") {
        an::Lambert m;
        std::vector<double> a = p.has("albedo") ? p.list("albedo", 3) : std::vector<double>(3, 0.5);
        for (int c = 0; c < 3; ++c) {
            if (!(a[c] >= 0.0 && a[c] <= 1.0))
                bad("albedo: expected values in [0, 1]");
            m.albedo[c] = a[c];
        }
        return project_model(m, opt, name);
    }
    if (model == "conductor") {
        an::Conductor m;
        m.distribution = distribution(p);
        const bool have_alpha = p.has("alpha"), have_au = p.has("alpha_u"), have_av = p.has("alpha_v");
        if (have_alpha && (have_au || have_av))
            bad("alpha: give either alpha or alpha_u / alpha_v");
        if (have_au != have_av)
            bad("alpha_u / alpha_v: give both");
        const double alpha = have_alpha ? positive(p, "alpha") : 0.1;
        m.alpha_u = have_au ? positive(p, "alpha_u") : alpha;
        m.alpha_v = have_av ? positive(p, "alpha_v") : alpha;
        m.two_sided = p.has("two_sided") && nb::cast<bool>(p.d["two_sided"]);
        const bool have_eta = p.has("eta"), have_k = p.has("k");
        if (p.has("material")) {
            if (have_eta || have_k)
                bad("material: give either material or eta / k");
            std::string mat = nb::cast<std::string>(p.d["material"]);
            if (!an::find_metal(mat, m.eta, m.k))
                bad("material: unknown '" + mat + "' (expected Au, Ag, Al, Cu, Cr or mirror)");
        } else if (have_eta || have_k) {
            if (!(have_eta && have_k))
                bad("eta / k: give both (or material)");
            std::vector<double> eta = p.list("eta", 3), k = p.list("k", 3);
            for (int c = 0; c < 3; ++c) {
                if (!(eta[c] >= 0.0) || !(k[c] >= 0.0) || !std::isfinite(eta[c]) ||
                    !std::isfinite(k[c]))
                    bad("eta / k: expected non-negative values");
                m.eta[c] = eta[c];
                m.k[c] = k[c];
            }
        }
        return project_model(m, opt, name);
    }
    an::Dielectric m;
    m.distribution = distribution(p);
    m.alpha = p.has("alpha") ? positive(p, "alpha") : 0.1;
    if (p.has("eta")) {
        double eta = p.number("eta");
        if (!(eta > 0.0 && std::isfinite(eta)) || eta == 1.0)
            bad("eta: expected a positive index other than 1");
        m.eta = eta;
    }
    return project_model(m, opt, name);
}

// A stack by adding-doubling (fbsdf make layered, docs/layered.md). The options
// are the CLI's, checked as it checks them; a bad spec or stack raises
// ValueError with the library's message (it names the layer and the key).
nb::tuple make_layered_table(const std::vector<std::string> &specs, int nodes, int max_orders,
                             double tolerance, int channels, int threads,
                             const std::string &energy_compensation) {
    fbsdf::Stack stack;
    try {
        for (const std::string &spec : specs)
            stack.layers.push_back(fbsdf::parse_layer_spec(spec, stack.layers.size()));
        fbsdf::validate_stack(stack);
    } catch (const fbsdf::Error &e) {
        bad(e.what());
    }
    fbsdf::LayeredOptions opt;
    if (nodes != 0 && (nodes < 8 || nodes > 512 || nodes % 2 != 0))
        bad("nodes: expected an even count in 8 .. 512 (or 0: automatic)");
    if (max_orders < 0 || max_orders > fbsdf::kMaxOrderD)
        bad("max_orders: expected 0 (automatic) .. " + std::to_string(fbsdf::kMaxOrderD));
    if (!(tolerance > 0.0 && tolerance < 1.0))
        bad("tolerance: expected a value in (0, 1)");
    if (channels != 1 && channels != 3)
        bad("channels: expected 1 or 3");
    if (threads < 0 || threads > 256)
        bad("threads: expected 1 .. 256 (or None: all cores)");
    if (energy_compensation != "on" && energy_compensation != "off")
        bad("energy_compensation: expected 'on' or 'off', got '" + energy_compensation + "'");
    opt.energy_compensation = energy_compensation == "on";
    opt.nodes = nodes;
    opt.max_orders = max_orders;
    opt.tolerance = tolerance;
    opt.channels = channels;
    opt.threads = threads;
    const std::string description = fbsdf::describe_stack(stack);
    fbsdf::LayeredReport rep;
    fbsdf::Table t;
    {
        nb::gil_scoped_release release;
        fbsdf::TableData data = fbsdf::make_layered(stack, opt, &rep);
        t = fbsdf::Table::from_data(std::move(data), "<fourierbsdf.make_layered>");
    }
    nb::dict r;
    r["stack"] = description;
    r["quadrature_nodes"] = rep.quadrature_nodes;
    r["orders"] = rep.orders;
    r["order_cap"] = rep.order_cap;
    r["max_order_d"] = rep.max_order_d;
    r["channels_layered"] = rep.channels_layered;
    r["doublings"] = rep.doublings;
    r["threads"] = rep.threads;
    r["coefficients"] = rep.coefficients;
    r["max_truncation_error"] = rep.max_truncation_error;
    r["max_albedo"] = rep.max_albedo;
    r["max_interface_energy"] = rep.max_interface_energy;
    r["seconds_total"] = rep.seconds_total;
    r["working_bytes"] = rep.working_bytes;
    return nb::make_tuple(PyTable{std::make_shared<const fbsdf::Table>(std::move(t))}, r);
}

// ---------------------------------------------------------------------------
// BSDF

template <typename T>
struct Vec {
    T x, y, z;
};

// Runs f(begin, end) over [0, n) on up to `threads` threads (0: automatic).
template <typename F>
void parallel_for(size_t n, int threads, const F &f) {
    constexpr size_t kMinChunk = 8192;
    size_t hw = std::max(1u, std::thread::hardware_concurrency());
    size_t t = threads > 0 ? size_t(threads) : hw;
    t = std::max<size_t>(1, std::min(t, (n + kMinChunk - 1) / kMinChunk));
    if (t == 1) {
        f(size_t(0), n);
        return;
    }
    std::vector<std::thread> pool;
    pool.reserve(t - 1);
    const size_t chunk = (n + t - 1) / t;
    for (size_t k = 1; k < t; ++k) {
        size_t b = k * chunk, e = std::min(n, b + chunk);
        if (b < e)
            pool.emplace_back([&f, b, e] { f(b, e); });
    }
    f(size_t(0), std::min(n, chunk));
    for (auto &th : pool)
        th.join();
}

template <typename T>
using In2 = nb::ndarray<const T, nb::shape<-1, 3>, nb::c_contig, nb::device::cpu>;
template <typename T>
using InU = nb::ndarray<const T, nb::shape<-1, 2>, nb::c_contig, nb::device::cpu>;

template <typename T, size_t... S>
auto new_array(size_t n) {
    T *p = new T[n * (S * ... * 1)]();
    nb::capsule owner(p, [](void *q) noexcept { delete[] static_cast<T *>(q); });
    return std::make_pair(p, owner);
}

template <typename T>
nb::ndarray<nb::numpy, T, nb::shape<-1, 3>> out3(T *p, nb::capsule owner, size_t n) {
    return nb::ndarray<nb::numpy, T, nb::shape<-1, 3>>(p, {n, 3}, owner);
}
template <typename T>
nb::ndarray<nb::numpy, T, nb::shape<-1>> out1(T *p, nb::capsule owner, size_t n) {
    return nb::ndarray<nb::numpy, T, nb::shape<-1>>(p, {n}, owner);
}

// The first non-finite value of a (n, m) array, as "name[row]", or "".
template <typename T>
void require_finite(const T *p, size_t n, size_t m, const char *name) {
    size_t bad_at = n * m;
    {
        nb::gil_scoped_release release;
        for (size_t k = 0; k < n * m; ++k)
            if (!std::isfinite(p[k])) {
                bad_at = k;
                break;
            }
    }
    if (bad_at < n * m)
        throw nb::value_error((std::string(name) + "[" + std::to_string(bad_at / m) +
                               "]: not a finite number")
                                  .c_str());
}

template <typename T>
void same_rows(size_t a, size_t b) {
    if (a != b)
        throw nb::value_error(("expected arrays of the same number of rows, got " +
                               std::to_string(a) + " and " + std::to_string(b))
                                  .c_str());
}

// Two direction arrays of one row count, as the vectors the queries take;
// with `finite`, a NaN or infinite component raises (naming wi or wo).
template <typename T>
struct DirectionPairs {
    size_t n;
    const Vec<T> *wi, *wo;
};
template <typename T>
DirectionPairs<T> direction_pairs(const In2<T> &wi, const In2<T> &wo, bool finite) {
    const size_t n = wi.shape(0);
    same_rows<T>(n, wo.shape(0));
    if (finite) {
        require_finite(wi.data(), n, 3, "wi");
        require_finite(wo.data(), n, 3, "wo");
    }
    return {n, reinterpret_cast<const Vec<T> *>(wi.data()),
            reinterpret_cast<const Vec<T> *>(wo.data())};
}

struct PyBSDF {
    PyTable table;  // keeps the table (and its own sampling grid) alive
    fbsdf::BSDF<float> f32;
    fbsdf::BSDF<double> f64;

    // fourier: the two-step Fourier density, else the table's own grid
    // (the default path, BSDF(table)).
    PyBSDF(const PyTable &t, bool fourier)
        : table(t),
          f32(*t.t, fourier ? fbsdf::Density::fourier : fbsdf::Density::grid),
          f64(*t.t, fourier ? fbsdf::Density::fourier : fbsdf::Density::grid) {}

    template <typename T>
    const fbsdf::BSDF<T> &get() const {
        if constexpr (std::is_same_v<T, float>)
            return f32;
        else
            return f64;
    }

    template <typename T>
    nb::ndarray<nb::numpy, T, nb::shape<-1, 3>> eval(In2<T> wi, In2<T> wo, int threads) const {
        const DirectionPairs<T> dirs = direction_pairs<T>(wi, wo, true);
        const size_t n = dirs.n;
        const Vec<T> *a = dirs.wi, *b = dirs.wo;
        auto [out, owner] = new_array<T, 3>(n);
        const auto &bsdf = get<T>();
        {
            nb::gil_scoped_release release;
            parallel_for(n, threads, [&, o = out](size_t s, size_t e) {
                for (size_t k = s; k < e; ++k) {
                    fbsdf::Spectrum<T> v = bsdf.eval(a[k], b[k]);
                    o[3 * k] = v[0], o[3 * k + 1] = v[1], o[3 * k + 2] = v[2];
                }
            });
        }
        return out3(out, owner, n);
    }

    template <typename T>
    nb::ndarray<nb::numpy, T, nb::shape<-1>> pdf(In2<T> wi, In2<T> wo, int threads) const {
        const DirectionPairs<T> dirs = direction_pairs<T>(wi, wo, true);
        const size_t n = dirs.n;
        const Vec<T> *a = dirs.wi, *b = dirs.wo;
        auto [out, owner] = new_array<T, 1>(n);
        const auto &bsdf = get<T>();
        {
            nb::gil_scoped_release release;
            parallel_for(n, threads, [&, o = out](size_t s, size_t e) {
                for (size_t k = s; k < e; ++k)
                    o[k] = bsdf.pdf(a[k], b[k]);
            });
        }
        return out1(out, owner, n);
    }

    template <typename T>
    nb::tuple eval_pdf(In2<T> wi, In2<T> wo, int threads) const {
        const DirectionPairs<T> dirs = direction_pairs<T>(wi, wo, true);
        const size_t n = dirs.n;
        const Vec<T> *a = dirs.wi, *b = dirs.wo;
        auto [val, vown] = new_array<T, 3>(n);
        auto [pdf, pown] = new_array<T, 1>(n);
        const auto &bsdf = get<T>();
        {
            nb::gil_scoped_release release;
            parallel_for(n, threads, [&, v = val, q = pdf](size_t s, size_t e) {
                for (size_t k = s; k < e; ++k) {
                    fbsdf::EvalPdf<T> r = bsdf.eval_pdf(a[k], b[k]);
                    v[3 * k] = r.value[0], v[3 * k + 1] = r.value[1], v[3 * k + 2] = r.value[2];
                    q[k] = r.pdf;
                }
            });
        }
        return nb::make_tuple(out3(val, vown, n), out1(pdf, pown, n));
    }

    template <typename T>
    nb::ndarray<nb::numpy, T, nb::shape<-1>> radiance_scale(In2<T> wi, In2<T> wo) const {
        const DirectionPairs<T> dirs = direction_pairs<T>(wi, wo, false);
        const size_t n = dirs.n;
        const Vec<T> *a = dirs.wi, *b = dirs.wo;
        auto [out, owner] = new_array<T, 1>(n);
        for (size_t k = 0; k < n; ++k)
            out[k] = get<T>().radiance_scale(a[k], b[k]);
        return out1(out, owner, n);
    }

    template <typename T>
    nb::tuple sample(In2<T> wi, InU<T> u, int threads) const {
        const size_t n = wi.shape(0);
        same_rows<T>(n, u.shape(0));
        require_finite(wi.data(), n, 3, "wi");
        require_finite(u.data(), n, 2, "u");
        auto [wo, wown] = new_array<T, 3>(n);
        auto [pdf, pown] = new_array<T, 1>(n);
        auto [wt, wtown] = new_array<T, 3>(n);
        auto [valid, vown] = new_array<bool, 1>(n);
        auto [refl, rown] = new_array<bool, 1>(n);
        const auto *a = reinterpret_cast<const Vec<T> *>(wi.data());
        const T *uu = u.data();
        const auto &bsdf = get<T>();
        {
            nb::gil_scoped_release release;
            parallel_for(n, threads, [&, o = wo, q = pdf, w = wt, va = valid, re = refl](
                                         size_t s, size_t e) {
                for (size_t k = s; k < e; ++k) {
                    fbsdf::BSDFSample<T, Vec<T>> r = bsdf.sample(a[k], uu[2 * k], uu[2 * k + 1]);
                    if (!r.valid)
                        continue;  // zeros
                    o[3 * k] = r.wo.x, o[3 * k + 1] = r.wo.y, o[3 * k + 2] = r.wo.z;
                    q[k] = r.pdf;
                    w[3 * k] = r.weight[0], w[3 * k + 1] = r.weight[1], w[3 * k + 2] = r.weight[2];
                    va[k] = true;
                    re[k] = r.reflection;
                }
            });
        }
        return nb::make_tuple(out3(wo, wown, n), out1(pdf, pown, n), out3(wt, wtown, n),
                              nb::ndarray<nb::numpy, bool, nb::shape<-1>>(valid, {n}, vown),
                              nb::ndarray<nb::numpy, bool, nb::shape<-1>>(refl, {n}, rown));
    }

    // Single queries without arrays (the Mitsuba plugin's scalar variants):
    // float precision, the default path.
    nb::tuple eval1(float ix, float iy, float iz, float ox, float oy, float oz) const {
        fbsdf::Spectrum<float> v = f32.eval(Vec<float>{ix, iy, iz}, Vec<float>{ox, oy, oz});
        return nb::make_tuple(v[0], v[1], v[2]);
    }
    float pdf1(float ix, float iy, float iz, float ox, float oy, float oz) const {
        return f32.pdf(Vec<float>{ix, iy, iz}, Vec<float>{ox, oy, oz});
    }
    nb::tuple eval_pdf1(float ix, float iy, float iz, float ox, float oy, float oz) const {
        fbsdf::EvalPdf<float> r = f32.eval_pdf(Vec<float>{ix, iy, iz}, Vec<float>{ox, oy, oz});
        return nb::make_tuple(r.value[0], r.value[1], r.value[2], r.pdf);
    }
    // (valid, reflection, wox, woy, woz, pdf, w0, w1, w2)
    nb::tuple sample1(float ix, float iy, float iz, float u1, float u2) const {
        fbsdf::BSDFSample<float, Vec<float>> r = f32.sample(Vec<float>{ix, iy, iz}, u1, u2);
        return nb::make_tuple(r.valid, r.reflection, r.wo.x, r.wo.y, r.wo.z, r.pdf, r.weight[0],
                              r.weight[1], r.weight[2]);
    }

    // ns per eval of a plain single-threaded C++ loop over the pairs (the
    // reference the batch calls are measured against).
    template <typename T>
    double time_eval(In2<T> wi, In2<T> wo) const {
        const DirectionPairs<T> dirs = direction_pairs<T>(wi, wo, false);
        const size_t n = dirs.n;
        const Vec<T> *a = dirs.wi, *b = dirs.wo;
        nb::gil_scoped_release release;
        std::vector<T> sink(3 * n);
        auto t0 = std::chrono::steady_clock::now();
        for (size_t k = 0; k < n; ++k) {
            fbsdf::Spectrum<T> v = get<T>().eval(a[k], b[k]);
            sink[3 * k] = v[0], sink[3 * k + 1] = v[1], sink[3 * k + 2] = v[2];
        }
        double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        volatile T keep = sink[n ? 3 * (n - 1) : 0];
        (void)keep;
        return n ? 1e9 * s / double(n) : 0.0;
    }
};

}  // namespace

NB_MODULE(_core, m) {
    m.doc() = "fourierbsdf C++ bindings (use the fourierbsdf package, not this module)";
    nb::exception<fbsdf::Error>(m, "Error", PyExc_RuntimeError);
    m.attr("version") = FBSDF_VERSION_STRING;

    nb::class_<PyTable>(m, "Table")
        .def_prop_ro("channels", [](const PyTable &t) { return t.t->channels(); })
        .def_prop_ro("node_count", [](const PyTable &t) { return t.t->node_count(); })
        .def("nodes", &table_nodes)
        .def_prop_ro("eta", [](const PyTable &t) { return double(t.t->eta()); })
        .def_prop_ro("isotropic", [](const PyTable &t) { return !t.t->anisotropic(); })
        .def_prop_ro("max_order_s", [](const PyTable &t) { return t.t->max_order_s(); })
        .def_prop_ro("max_order_d", [](const PyTable &t) { return t.t->max_order_d(); })
        .def_prop_ro("name", [](const PyTable &t) { return t.t->name(); })
        .def_prop_ro("metadata", [](const PyTable &t) { return t.t->metadata(); })
        .def("info", &table_info)
        .def("save", &save_table, "path"_a, "format"_a, "precision"_a, "sampling_tables"_a);
    m.def("load", &load_table, "path"_a, "keep_f16"_a = true, "threads"_a = 0);
    m.def("make", &make_table, "model"_a, "params"_a);
    m.def("make_layered", &make_layered_table, "specs"_a, "nodes"_a, "max_orders"_a,
          "tolerance"_a, "channels"_a, "threads"_a, "energy_compensation"_a);

    nb::class_<PyBSDF>(m, "BSDF")
        .def(nb::init<const PyTable &, bool>(), "table"_a, "fourier"_a)
        .def("isa", [](const PyBSDF &b) { return std::string(b.f32.isa()); })
        .def("density", [](const PyBSDF &b) {
            return std::string(b.f32.density() == fbsdf::Density::fourier ? "fourier" : "grid");
        })
        .def("eval_f32", &PyBSDF::eval<float>)
        .def("eval_f64", &PyBSDF::eval<double>)
        .def("pdf_f32", &PyBSDF::pdf<float>)
        .def("pdf_f64", &PyBSDF::pdf<double>)
        .def("eval_pdf_f32", &PyBSDF::eval_pdf<float>)
        .def("eval_pdf_f64", &PyBSDF::eval_pdf<double>)
        .def("sample_f32", &PyBSDF::sample<float>)
        .def("sample_f64", &PyBSDF::sample<double>)
        .def("radiance_scale_f32", &PyBSDF::radiance_scale<float>)
        .def("radiance_scale_f64", &PyBSDF::radiance_scale<double>)
        .def("time_eval_f32", &PyBSDF::time_eval<float>)
        .def("time_eval_f64", &PyBSDF::time_eval<double>)
        .def("eval1", &PyBSDF::eval1)
        .def("pdf1", &PyBSDF::pdf1)
        .def("eval_pdf1", &PyBSDF::eval_pdf1)
        .def("sample1", &PyBSDF::sample1);
}
