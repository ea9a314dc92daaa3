// `fbsdf make layered --layer SPEC [--layer SPEC ...] -o OUT [options]`: a
// layered material by adding-doubling (docs/layered.md). A bad stack or
// option exits with status 2 and writes nothing.

#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#if defined(__unix__) || defined(__APPLE__)
#include <sys/resource.h>
#endif

#include <fourierbsdf/build/layered.hpp>
#include <fourierbsdf/io/load.hpp>

#include "commands.hpp"
#include "table_output.hpp"

// Its own namespace: the tool's sources compile as unity units (CMakeLists.txt).
namespace layered_cmd {

using fbsdf_tool::UsageError;

const char *kLayeredUsage =
    "usage: fbsdf make layered --layer SPEC [--layer SPEC ...] -o OUT [options]\n"
    "\n"
    "layers, top (where light comes from) to bottom; each SPEC is one argument:\n"
    "  dielectric eta=1.5 alpha=0.1 [distribution=ggx|beckmann]\n"
    "             (eta: index below the interface; above it is the previous one's, 1 at the top)\n"
    "  conductor  eta=R,G,B k=R,G,B alpha=0.1 [distribution=..] | material=Au|Ag|Al|Cu|Cr alpha=..\n"
    "             (absolute index, divided by the index of the dielectric above it)\n"
    "  lambert    albedo=R,G,B | albedo=A\n"
    "  medium     tau=0.5 albedo=R,G,B [g=0.5]   (Henyey-Greenstein, inside the dielectric above)\n"
    "A conductor or lambert layer is opaque and must be last; a medium cannot be last.\n"
    "\n"
    "options:\n"
    "  --nodes N             zenith quadrature nodes over both hemispheres (even; the table\n"
    "                        has N + 12 nodes, 5 grazing ones a side; default: from the\n"
    "                        narrowest alpha, 12 / alpha)\n"
    "  --max-orders S,D      S must be 0 (isotropic); cap the Fourier orders at D\n"
    "                        (default: 27 / alpha)\n"
    "  --tolerance t         per-pair truncation error, as fbsdf make (default 1e-3)\n"
    "  --channels 1|3        Y only, or Y, R, B (default 3)\n"
    "  --precision f32|f16   coefficient precision of .fbsdf output (default f32)\n"
    "  --format fbsdf|scatfun   (default from OUT: .bsdf is SCATFUN, else .fbsdf)\n"
    "  --no-grid             do not store the sampling grid in the .fbsdf file (loading\n"
    "                        then builds it: docs/format.md section 5.7)\n"
    "  --energy-compensation on|off   put back what single-scattering interfaces lose\n"
    "                                 (default off: docs/layered.md section 5)\n"
    "  --threads N           threads for the orders (default: all cores)\n"
    "  -o OUT                output file\n"
    "  --quiet               print nothing on success\n";

long peak_rss_kib() {
#if defined(__unix__) || defined(__APPLE__)
    struct rusage u {};
    if (getrusage(RUSAGE_SELF, &u) == 0)
#if defined(__APPLE__)
        return long(u.ru_maxrss / 1024);
#else
        return long(u.ru_maxrss);
#endif
#endif
    return -1;
}

int run(int argc, char **argv) {
    std::vector<std::string> v(argv + 1, argv + argc);
    if (!v.empty() && (v[0] == "--help" || v[0] == "-h")) {
        std::fputs(kLayeredUsage, stdout);
        return 0;
    }
    fbsdf::Stack stack;
    fbsdf::LayeredOptions opt;
    std::string out;
    bool quiet = false, have_format = false, grid = true;
    fbsdf::Precision precision = fbsdf::Precision::f32;
    fbsdf_tool::Format format = fbsdf_tool::Format::fbsdf;
    for (size_t k = 0; k < v.size(); ++k) {
        const std::string arg = v[k];
        auto value = [&]() -> std::string {
            if (k + 1 >= v.size())
                throw UsageError{arg + ": expected a value"};
            return v[++k];
        };
        if (arg == "--layer") {
            const std::string spec = value();
            try {
                stack.layers.push_back(fbsdf::parse_layer_spec(spec, stack.layers.size()));
            } catch (const fbsdf::Error &e) {
                throw UsageError{e.what()};
            }
        } else if (arg == "-o" || arg == "--output")
            out = value();
        else if (arg == "--nodes") {
            opt.nodes = fbsdf_tool::parse_int(arg, value());
            if (opt.nodes < 8 || opt.nodes > 512 || opt.nodes % 2 != 0)
                throw UsageError{"--nodes: expected an even count in 8 .. 512"};
        } else if (arg == "--max-orders") {
            int S = 0, D = 0;
            fbsdf_tool::parse_max_orders(fbsdf_tool::parse_list(arg, value(), 2), S, D);
            if (S != 0)
                throw UsageError{"--max-orders: S must be 0 (layered tables are isotropic)"};
            if (D > fbsdf::kMaxOrderD)
                throw UsageError{"--max-orders: D: at most " + std::to_string(fbsdf::kMaxOrderD)};
            opt.max_orders = D;
        } else if (arg == "--tolerance") {
            opt.tolerance = fbsdf_tool::parse_number(arg, value());
            if (!(opt.tolerance > 0.0 && opt.tolerance < 1.0))
                throw UsageError{"--tolerance: expected a value in (0, 1)"};
        } else if (arg == "--channels") {
            opt.channels = fbsdf_tool::parse_int(arg, value());
            if (opt.channels != 1 && opt.channels != 3)
                throw UsageError{"--channels: expected 1 or 3"};
        } else if (arg == "--precision")
            precision = fbsdf_tool::parse_precision(value());
        else if (arg == "--format")
            format = fbsdf_tool::parse_format(value()), have_format = true;
        else if (arg == "--energy-compensation") {
            const std::string e = value();
            if (e != "on" && e != "off")
                throw UsageError{"--energy-compensation: expected on or off, got '" + e + "'"};
            opt.energy_compensation = e == "on";
        } else if (arg == "--threads") {
            opt.threads = fbsdf_tool::parse_int(arg, value());
            if (opt.threads < 1 || opt.threads > 256)
                throw UsageError{"--threads: expected 1 .. 256"};
        } else if (arg == "--quiet")
            quiet = true;
        else if (arg == "--no-grid")
            grid = false;
        else
            throw UsageError{"unexpected argument '" + arg + "'"};
    }
    if (stack.layers.empty())
        throw UsageError{"expected at least one --layer SPEC"};
    if (out.empty())
        throw UsageError{"expected -o OUT"};
    if (!have_format)
        format = fbsdf_tool::format_for_path(out);
    if (format == fbsdf_tool::Format::scatfun && precision == fbsdf::Precision::f16)
        throw UsageError{"--precision f16: SCATFUN files store float32 coefficients"};
    try {
        fbsdf::validate_stack(stack);
    } catch (const fbsdf::Error &e) {
        throw UsageError{e.what()};
    }

    fbsdf::LayeredReport rep;
    fbsdf::TableData data = fbsdf::make_layered(stack, opt, &rep);
    const fbsdf::Table t = fbsdf::Table::from_data(std::move(data), out);
    fbsdf_tool::write_table(t, out, format, precision, false, grid);
    if (!quiet) {
        std::printf("fbsdf make layered: %s (%s)\n", out.c_str(),
                    fbsdf_tool::format_label(format, t, precision).c_str());
        std::printf("  layers        %s\n", fbsdf::describe_stack(stack).c_str());
        std::printf("  nodes         %d (quadrature %d, grazing %d a side)\n", t.node_count(),
                    rep.quadrature_nodes, rep.grazing_nodes);
        std::printf("  orders        %d added (cap %d), md <= %d kept\n", rep.orders,
                    rep.order_cap, t.max_order_d());
        std::printf("  channels      %d (layered as %d)\n", t.channels(), rep.channels_layered);
        std::printf("  coefficients  %zu\n", t.coeff_count());
        std::printf("  bytes         %llu\n", fbsdf_tool::file_bytes(out));
        std::printf("  truncation    max %.3g of the row peak (tolerance %.3g)\n",
                    rep.max_truncation_error, opt.tolerance);
        std::printf("  albedo        max %.6f (energy, all incident nodes; %.6f on the "
                    "quadrature's)\n",
                    rep.max_albedo, rep.max_albedo_nodes);
        std::printf("  interfaces    largest discrete row energy %.4f (rows above 1 scaled to 1)\n",
                    rep.max_interface_energy);
        if (rep.doublings)
            std::printf("  doublings     %d\n", rep.doublings);
        std::printf("  time          %.3f s: projection %.3f, adding %.3f, output %.3f (%d threads)\n",
                    rep.seconds_total, rep.seconds_projection, rep.seconds_adding,
                    rep.seconds_output, rep.threads);
        std::printf("  per order     layers %.3f, doubling %.3f, adding %.3f thread-seconds\n",
                    rep.thread_seconds_layers, rep.thread_seconds_doubling,
                    rep.thread_seconds_adding);
        std::printf("  memory        %.1f MB working set, %.1f MB peak resident\n",
                    double(rep.working_bytes) / 1e6, double(peak_rss_kib()) / 1024.0);
    }
    return 0;
}

}  // namespace layered_cmd

int fbsdf_make_layered_main(int argc, char **argv) {
    return fbsdf_tool::run_command("fbsdf make layered", layered_cmd::run, argc, argv);
}
