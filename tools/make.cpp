// `fbsdf make MODEL [options] -o OUT`: project an analytic BSDF onto the
// Fourier basis (docs/make.md).

#include <chrono>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include <fourierbsdf/build/analytic.hpp>
#include <fourierbsdf/io/load.hpp>
#include <fourierbsdf/build/model_check.hpp>
#include <fourierbsdf/build/project.hpp>

#include "commands.hpp"
#include "table_output.hpp"

namespace {

using fbsdf_tool::UsageError;
namespace an = fbsdf::analytic;

const char *kMakeUsage =
    "usage: fbsdf make MODEL [options] -o OUT\n"
    "\n"
    "models (conventions of Mitsuba 3's diffuse / roughconductor / roughdielectric):\n"
    "  lambert     --albedo r,g,b (or one value; default 0.5)\n"
    "  conductor   --alpha a | --alpha-u au --alpha-v av   (default 0.1)\n"
    "              --material Au|Ag|Al|Cu|Cr|mirror | --eta n[,n,n] --k k[,k,k]\n"
    "              [--two-sided]  (reflect below the surface too; default: black below)\n"
    "  dielectric  --alpha a --eta n   (interior over exterior index; default 0.1, 1.5)\n"
    "  layered     --layer SPEC ...   adding-doubling of a stack (fbsdf make layered --help)\n"
    "  --distribution ggx|beckmann   microfacet distribution (default ggx)\n"
    "\n"
    "table options:\n"
    "  --nodes N            node count incl. the doubled mu = 0 (even; default: from alpha)\n"
    "  --max-orders K,L     keep |s| <= K and d < L (defaults: automatic)\n"
    "  --max-order-s K, --max-order-d L\n"
    "  --tolerance t        per-pair truncation error, relative to the pair's own peak,\n"
    "                       at least X of its lobe's (docs/format.md section 7;\n"
    "                       default 1e-3, dielectric 1e-5)\n"
    "  --floor X            that floor, a share in [0, 1] of the lobe's reference\n"
    "                       (default 1e-2, dielectric 1e-4)\n"
    "  --channels 1|3       Y only, or Y, R, B (default 3; dielectric 1)\n"
    "  --no-continuation    a dielectric's transmission next to the horizon of its\n"
    "                       microfacets from the model alone (default: continued\n"
    "                       beyond it, docs/make.md \"What a table cannot follow\")\n"
    "  --precision f32|f16  coefficient precision of .fbsdf output (default f32)\n"
    "  --format fbsdf|scatfun   (default from OUT: .bsdf is SCATFUN, else .fbsdf)\n"
    "  --sampling-tables    store the sampling tables in the .fbsdf file\n"
    "  --no-grid            do not store the sampling grid in the .fbsdf file (loading\n"
    "                       then builds it: docs/format.md section 5.7)\n"
    "  -o OUT               output file\n"
    "  --check              compare the written table with the model (docs/make.md,\n"
    "                       \"Accuracy\"): max |table - model| / P(wi), and per lobe\n"
    "                       the median and p90 relative error and the L1 error\n"
    "                       (check lobe), and the median and p90 of the plain\n"
    "                       |table - model| / model (check plain)\n"
    "  --quiet              print nothing on success\n";

struct Args {
    std::vector<std::string> v;
    size_t k = 0;
    std::string value(const std::string &option) {
        if (k + 1 >= v.size())
            throw UsageError{option + ": expected a value"};
        return v[++k];
    }
};

an::Distribution parse_distribution(const std::string &text) {
    if (text == "ggx")
        return an::Distribution::GGX;
    if (text == "beckmann")
        return an::Distribution::Beckmann;
    throw UsageError{"--distribution: expected ggx or beckmann, got '" + text + "'"};
}

double positive(const std::string &option, double v) {
    if (!(v > 0.0))
        throw UsageError{option + ": expected a positive value"};
    return v;
}

template <class Model>
int make_table(const Model &model, fbsdf::ProjectOptions opt, const std::string &out,
               fbsdf_tool::Format format, fbsdf::Precision precision, bool sampling, bool grid,
               bool quiet, bool check) {
    auto t0 = std::chrono::steady_clock::now();
    fbsdf::ProjectReport rep;
    fbsdf::TableData data = fbsdf::project(model, opt, &rep);
    fbsdf::Table t;
    try {
        t = fbsdf::Table::from_data(std::move(data), out);
    } catch (const fbsdf::Error &e) {
        // The options passed their checks but the model's values did not
        // (an overflow at extreme parameters): say so, not only the field.
        throw fbsdf::Error(std::string("the model's parameters give no valid table (") + e.what() +
                           "); nothing written: try less extreme --alpha, --eta, --k");
    }
    double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    fbsdf_tool::write_table(t, out, format, precision, sampling, grid);
    if (!quiet) {
        std::printf("fbsdf make: %s (%s)\n", out.c_str(),
                    fbsdf_tool::format_label(format, t, precision).c_str());
        std::printf("  model         %s\n", model.describe().c_str());
        std::printf("  nodes         %d\n", t.node_count());
        std::printf("  max orders    K = %d (phi_s), md = %d (phi_d)\n", t.max_order_s(),
                    t.max_order_d());
        std::printf("  channels      %d\n", t.channels());
        std::printf("  coefficients  %zu\n", t.coeff_count());
        std::printf("  bytes         %llu (as SCATFUN: %llu)\n", fbsdf_tool::file_bytes(out),
                    static_cast<unsigned long long>(fbsdf::scatfun_bytes(t)));
        std::printf("  truncation    max %.3g of the pair reference (tolerance %.3g)\n",
                    rep.max_truncation_error, rep.tolerance);
        std::printf("  unresolved    max %.3g of the pair reference (azimuthal grid tail)\n",
                    rep.max_alias_estimate);
        std::printf("  time          %.2f s, %llu model evaluations\n", seconds,
                    static_cast<unsigned long long>(rep.model_evaluations));
    }
    if (check) {
        // What was written (f16 rounding included), read back.
        const fbsdf::Table written = fbsdf::Table::load(out);
        fbsdf::ModelCheck c = fbsdf::check_against_model(model, written);
        std::printf("  check         max |table - model| / P(wi) = %.3g over %ld queries\n",
                    c.max_error, c.queries);
        // Per lobe (model_check.hpp, check_lobes): random pairs with both
        // |cos| >= 0.3, relative error |table - model| / max(model, 1e-3 P_lobe)
        // (check lobe) and |table - model| / model (check plain).
        const fbsdf::LobeCheck lobes = fbsdf::check_lobes(model, written);
        for (int k = 0; k < 4; ++k) {
            const fbsdf::LobeError &e = lobes.lobe[k];
            if (e.model_sum == 0.0)
                std::printf("  check lobe    %-24s black (table sum %.3g over %ld pairs)\n",
                            fbsdf::lobe_name(k), e.table_sum, e.pairs + e.zero_pairs);
            else
                std::printf("  check lobe    %-24s median %.3g, p90 %.3g over %ld pairs "
                            "(%ld where the model is 0), L1 %.3g\n",
                            fbsdf::lobe_name(k), e.median, e.p90, e.pairs, e.zero_pairs, e.l1);
        }
        // The same pairs under the plain measure |table - model| / model.
        for (int k = 0; k < 4; ++k) {
            const fbsdf::LobeError &e = lobes.lobe[k];
            if (e.model_sum != 0.0)
                std::printf("  check plain   %-24s median %.3g, p90 %.3g over %ld pairs "
                            "(|table - model| / model)\n",
                            fbsdf::lobe_name(k), e.plain_median, e.plain_p90, e.pairs);
        }
    }
    return 0;
}

int run(int argc, char **argv) {
    Args a;
    for (int k = 1; k < argc; ++k)
        a.v.push_back(argv[k]);
    if (a.v.empty() || a.v[0] == "--help" || a.v[0] == "-h") {
        std::fputs(kMakeUsage, a.v.empty() ? stderr : stdout);
        return a.v.empty() ? 2 : 0;
    }
    const std::string model = a.v[0];
    if (model == "layered")
        return fbsdf_make_layered_main(argc - 1, argv + 1);
    if (model != "lambert" && model != "conductor" && model != "dielectric")
        throw UsageError{"unknown model '" + model +
                         "' (expected lambert, conductor, dielectric, layered)"};

    fbsdf::ProjectOptions opt;
    opt.channels = model == "dielectric" ? 1 : 3;
    std::string out, material;
    bool quiet = false, sampling = false, check = false, two_sided = false, have_format = false;
    bool grid = true;
    bool have_alpha = false, have_au = false, have_av = false, have_eta = false, have_k = false;
    fbsdf::Precision precision = fbsdf::Precision::f32;
    fbsdf_tool::Format format = fbsdf_tool::Format::fbsdf;
    an::Distribution dist = an::Distribution::GGX;
    double alpha = 0.1, au = 0.1, av = 0.1;
    std::vector<double> albedo(3, 0.5), eta, k;
    for (a.k = 1; a.k < a.v.size(); ++a.k) {
        const std::string arg = a.v[a.k];
        if (arg == "-o" || arg == "--output")
            out = a.value(arg);
        else if (arg == "--albedo" && model == "lambert")
            albedo = fbsdf_tool::parse_list(arg, a.value(arg), 3);
        else if (arg == "--distribution" && model != "lambert")
            dist = parse_distribution(a.value(arg));
        else if (arg == "--alpha" && model != "lambert")
            alpha = positive(arg, fbsdf_tool::parse_number(arg, a.value(arg))), have_alpha = true;
        else if (arg == "--alpha-u" && model == "conductor")
            au = positive(arg, fbsdf_tool::parse_number(arg, a.value(arg))), have_au = true;
        else if (arg == "--alpha-v" && model == "conductor")
            av = positive(arg, fbsdf_tool::parse_number(arg, a.value(arg))), have_av = true;
        else if (arg == "--material" && model == "conductor")
            material = a.value(arg);
        else if (arg == "--eta" && model != "lambert")
            eta = fbsdf_tool::parse_list(arg, a.value(arg), model == "conductor" ? 3 : 1),
            have_eta = true;
        else if (arg == "--k" && model == "conductor")
            k = fbsdf_tool::parse_list(arg, a.value(arg), 3), have_k = true;
        else if (arg == "--two-sided" && model == "conductor")
            two_sided = true;
        else if (arg == "--nodes")
            opt.nodes = fbsdf_tool::parse_int(arg, a.value(arg));
        else if (arg == "--max-orders") {
            fbsdf_tool::parse_max_orders(fbsdf_tool::parse_list(arg, a.value(arg), 2),
                                         opt.max_order_s, opt.max_order_d);
        } else if (arg == "--max-order-s")
            opt.max_order_s = fbsdf_tool::parse_int(arg, a.value(arg));
        else if (arg == "--max-order-d")
            opt.max_order_d = fbsdf_tool::parse_int(arg, a.value(arg));
        else if (arg == "--tolerance")
            opt.tolerance = fbsdf_tool::parse_number(arg, a.value(arg));
        else if (arg == "--floor")
            opt.floor = fbsdf_tool::parse_floor(a.value(arg));
        else if (arg == "--channels")
            opt.channels = fbsdf_tool::parse_int(arg, a.value(arg));
        else if (arg == "--precision")
            precision = fbsdf_tool::parse_precision(a.value(arg));
        else if (arg == "--format")
            format = fbsdf_tool::parse_format(a.value(arg)), have_format = true;
        else if (arg == "--sampling-tables")
            sampling = true;
        else if (arg == "--no-continuation" && model == "dielectric")
            opt.continuation = false;
        else if (arg == "--no-grid")
            grid = false;
        else if (arg == "--quiet")
            quiet = true;
        else if (arg == "--check")
            check = true;
        else
            throw UsageError{"unexpected argument '" + arg + "' for model " + model};
    }
    if (out.empty())
        throw UsageError{"expected -o OUT"};
    if (!have_format)
        format = fbsdf_tool::format_for_path(out);
    if (opt.max_order_s < 0 || opt.max_order_d < 0)
        throw UsageError{"max orders: expected non-negative values"};

    if (model == "lambert") {
        an::Lambert m;
        for (int c = 0; c < 3; ++c) {
            if (!(albedo[c] >= 0.0 && albedo[c] <= 1.0))
                throw UsageError{"--albedo: expected values in [0, 1]"};
            m.albedo[c] = albedo[c];
        }
        return make_table(m, opt, out, format, precision, sampling, grid, quiet, check);
    }
    if (model == "conductor") {
        an::Conductor m;
        m.distribution = dist;
        if (have_alpha && (have_au || have_av))
            throw UsageError{"--alpha: give either --alpha or --alpha-u / --alpha-v"};
        if (have_au != have_av)
            throw UsageError{"--alpha-u / --alpha-v: give both"};
        m.alpha_u = have_au ? au : alpha;
        m.alpha_v = have_av ? av : alpha;
        m.two_sided = two_sided;
        if (!material.empty()) {
            if (have_eta || have_k)
                throw UsageError{"--material: give either --material or --eta / --k"};
            if (!an::find_metal(material, m.eta, m.k))
                throw UsageError{"--material: unknown '" + material +
                                 "' (expected Au, Ag, Al, Cu, Cr or mirror)"};
        } else if (have_eta || have_k) {
            if (!(have_eta && have_k))
                throw UsageError{"--eta / --k: give both (or --material)"};
            for (int c = 0; c < 3; ++c) {
                if (!(eta[c] >= 0.0) || !(k[c] >= 0.0))
                    throw UsageError{"--eta / --k: expected non-negative values"};
                m.eta[c] = eta[c];
                m.k[c] = k[c];
            }
        }  // else: the default, a perfect mirror Fresnel term (k = infinity)
        return make_table(m, opt, out, format, precision, sampling, grid, quiet, check);
    }
    an::Dielectric m;
    m.distribution = dist;
    m.alpha = alpha;
    if (have_eta) {
        if (!(eta[0] > 0.0) || eta[0] == 1.0)
            throw UsageError{"--eta: expected a positive index other than 1"};
        m.eta = eta[0];
    }
    return make_table(m, opt, out, format, precision, sampling, grid, quiet, check);
}

}  // namespace

int fbsdf_make_main(int argc, char **argv) {
    return fbsdf_tool::run_command("fbsdf make", run, argc, argv);
}
