// Every public header, compiled by the ctest test strict_header_warnings
// (tests/CMakeLists.txt) with -fsyntax-only and the extra warnings renderer
// builds often turn on, as errors:
//   -Wall -Wextra -Wpedantic -Wconversion -Wsign-conversion -Wold-style-cast
//   -Wdouble-promotion -Wshadow -Werror
// A warning in a template shows only where the template is instantiated, so
// this file instantiates what a renderer and the tools do: the queries for
// float and double with float and double vectors, the loaders and writers,
// the sampling grid, the analytic models, the projector, the model check and
// the re-truncation, the direction conversions and the spline helpers.
// Nothing here runs.

#include <fourierbsdf/build/analytic.hpp>
#include <fourierbsdf/detail/io/bytes.hpp>
#include <fourierbsdf/bsdf.hpp>
#include <fourierbsdf/detail/io/crc32.hpp>
#include <fourierbsdf/directions.hpp>
#include <fourierbsdf/error.hpp>
#include <fourierbsdf/io/fbsdf.hpp>
#include <fourierbsdf/detail/math/fft.hpp>
#include <fourierbsdf/detail/io/file_magic.hpp>
#include <fourierbsdf/detail/math/fourier.hpp>
#include <fourierbsdf/detail/fp_contract.hpp>
#include <fourierbsdf/detail/math/half.hpp>
#include <fourierbsdf/detail/io/json.hpp>
#include <fourierbsdf/io/load.hpp>
#include <fourierbsdf/build/layer.hpp>
#include <fourierbsdf/build/layer_sources.hpp>
#include <fourierbsdf/build/layer_spec.hpp>
#include <fourierbsdf/build/layered.hpp>
#include <fourierbsdf/build/model_check.hpp>
#include <fourierbsdf/build/project.hpp>
#include <fourierbsdf/build/quadrature.hpp>
#include <fourierbsdf/detail/ringing/build.hpp>
#include <fourierbsdf/sampling_grid.hpp>
#include <fourierbsdf/io/scatfun.hpp>
#include <fourierbsdf/detail/simd/simd.hpp>
#include <fourierbsdf/detail/math/spline.hpp>
#include <fourierbsdf/table.hpp>
#include <fourierbsdf/build/truncate.hpp>
#include <fourierbsdf/version.hpp>

#include <fourierbsdf/fourierbsdf.hpp>

#include <string>
#include <vector>

// Every non-template member of the query classes, called or not.
template class fbsdf::BSDF<float>;
template class fbsdf::BSDF<double>;
template class fbsdf::detail::Kernels<float>;
template class fbsdf::detail::Kernels<double>;
#if FBSDF_DISPATCH_AVX2
template class fbsdf::avx2::detail::Kernels<float>;
template class fbsdf::avx2::detail::Kernels<double>;
#endif

namespace strict_headers {

struct Vf {
    float x, y, z;
};
struct Vd {
    double x, y, z;
};

// The queries of BSDF<T> with direction type V.
template <typename T, typename V>
T queries(const fbsdf::BSDF<T> &b, const V &wi, const V &wo, T u1, T u2) {
    const fbsdf::Spectrum<T> e = b.eval(wi, wo);
    const fbsdf::EvalPdf<T> ep = b.eval_pdf(wi, wo);
    const fbsdf::BSDFSample<T, V> s = b.sample(wi, u1, u2);
    const fbsdf::Spectrum<T> ea = b.eval_angles(T(0.5), T(0), T(0.5), T(1));
    return e[0] + e.v[2] + b.pdf(wi, wo) + ep.value[1] + ep.pdf + s.pdf + s.weight[0] +
           b.radiance_scale(wi, s.wo) + ea[0] + b.pdf_angles(T(0.5), T(0), T(0.5), T(1)) +
           T(e.is_black());
}

template <typename T>
T all_queries(const fbsdf::Table &table, const fbsdf::SamplingGrid &grid) {
    const fbsdf::BSDF<T> plain(table), gridded(table, grid), none;
    const Vf af{0.3f, 0.1f, 0.9f}, bf{-0.2f, 0.0f, 0.9f};
    const Vd ad{0.3, 0.1, 0.9}, bd{-0.2, 0.0, 0.9};
    T sum = T(0);
    for (const fbsdf::BSDF<T> *b : {&plain, &gridded, &none})
        sum += queries(*b, af, bf, T(0.5), T(0.25)) + queries(*b, ad, bd, T(0.5), T(0.25)) +
               T(b->channels());
    return sum;
}

// The conversions between directions and table angles.
template <typename T, typename V>
T angles(const V &wi, const V &wo) {
    const fbsdf::TableAngles<T> a = fbsdf::to_table<T>(wi, wo);
    const V o = fbsdf::from_table_outgoing<V>(a.mu_o, a.phi_o);
    const V i = fbsdf::from_table_incident<V>(a.mu_i, a.phi_i);
    return fbsdf::azimuth(a.mu_i, a.phi_i) + T(o.x + i.y);
}

// The spline helpers, in T.
template <typename T>
T splines(const float *nodes, int n) {
    int offset = 0;
    T w[4];
    fbsdf::catmull_rom_weights(nodes, n, T(0.25), offset, w);
    fbsdf::catmull_rom_segment_weights(nodes, n, 1, T(0.25), offset, w);
    const fbsdf::SegmentScales<T> sc = fbsdf::catmull_rom_scales<T>(nodes, n, 1);
    fbsdf::catmull_rom_segment_weights(nodes, n, 1, T(0.25), sc, offset, w);
    const float values[4] = {1.0f, 2.0f, 3.0f, 4.0f};
    T cdf[4], f0 = T(0), f1 = T(1), d0 = T(0), d1 = T(0), value, integral, density;
    fbsdf::integrate_catmull_rom(nodes, 4, values, cdf);
    fbsdf::catmull_rom_derivatives<T>(nodes, n, 1, [](int k) { return T(k); }, f0, f1, d0, d1);
    fbsdf::hermite_eval_integral(f0, f1, d0, d1, T(0.5), value, integral);
    const T y = fbsdf::invert_hermite_integral(f0, f1, d0, d1, T(0.5), density);
    return w[0] + cdf[3] + value + integral + y + T(fbsdf::last_not_above(nodes, n, T(0))) +
           fbsdf::hermite_segment_integral(f0, f1, d0, d1, T(1));
}

// The Fourier series kernels, in T.
template <typename T>
T series() {
    T c[16], s[16], re[16] = {T(1)}, im[16] = {T(0)}, recip[16] = {T(1)}, h, H;
    fbsdf::trig_table(0.5, 0, 16, c, s);
    fbsdf::trig_table_cs(0.5, 0.25, 16, c, s);
    const float af[4] = {1.0f, 0.5f, 0.25f, 0.0f};
    const double ad[4] = {1.0, 0.5, 0.25, 0.0};
    fbsdf::complex_series_eval(re, im, recip, 8, T(0.5), h, H);
    const T u = fbsdf::sample_complex_series(re, im, recip, 8, T(0.5), h);
    return fbsdf::cosine_series(af, 4, T(0.5)) + fbsdf::cosine_series(ad, 4, T(0.5)) + u + h +
           H + c[3] + s[3];
}

// An analytic model: evaluated, projected, checked against its table.
template <typename Model>
double model(const Model &m, const fbsdf::ProjectOptions &opt) {
    const Vf af{0.3f, 0.1f, 0.9f}, bf{-0.2f, 0.0f, 0.9f};
    const Vd ad{0.3, 0.1, 0.9}, bd{-0.2, 0.0, 0.9};
    const fbsdf::analytic::RGB f = m.eval(af, bf), d = m.eval(ad, bd);
    fbsdf::ProjectReport report;
    const fbsdf::Table t = fbsdf::Table::from_data(fbsdf::project(m, opt, &report));
    const fbsdf::ModelCheck check = fbsdf::check_against_model(m, t);
    return f[0] + d[1] + check.max_error + report.max_truncation_error;
}

// The loaders, writers and tools-side helpers.
double files(const std::string &path) {
    fbsdf::LoadOptions lo;
    const fbsdf::Table t = fbsdf::Table::load(path, lo);
    const fbsdf::Table s = fbsdf::read_scatfun(path), f = fbsdf::read_fbsdf(path, lo);
    const fbsdf::FbsdfHeader header = fbsdf::read_fbsdf_header(path);
    fbsdf::FbsdfOptions fo;
    const std::vector<unsigned char> bytes = fbsdf::encode_fbsdf(t, fo);
    const fbsdf::Table d = fbsdf::decode_fbsdf(bytes.data(), bytes.size(), path, lo);
    fbsdf::save_fbsdf(t, path, fo);
    fbsdf::save_scatfun(t, path);
    const fbsdf::SamplingGrid grid(t);
    const fbsdf::RingingData ringing = fbsdf::detail::ringing_envelopes(fbsdf::detail::table_state(t), t.max_order_s());
    const std::vector<double> peaks = fbsdf::table_peaks(t);
    const fbsdf::TableData cut = fbsdf::retruncate(t, fbsdf::RetruncateOptions(), peaks);
    const fbsdf::ConversionError e =
        fbsdf::conversion_error(t, fbsdf::Table::from_data(cut), peaks);
    size_t bad = 0;
    return double(all_queries<float>(t, grid)) + all_queries<double>(s, grid) +
           double(header.nodes) + double(d.node_count() + f.node_count()) + e.max_relative +
           double(ringing.bins) +
           double(fbsdf::fbsdf_bytes(t) + fbsdf::scatfun_bytes(t) +
                  fbsdf::crc32(bytes.data(), bytes.size())) +
           double(fbsdf::json::valid_utf8(t.metadata(), bad)) +
           double(fbsdf::half_to_float(fbsdf::float_to_half(0.5f)));
}

double models() {
    fbsdf::ProjectOptions opt;
    fbsdf::analytic::Conductor c;
    fbsdf::analytic::Dielectric d;
    return model(fbsdf::analytic::Lambert(), opt) + model(c, opt) + model(d, opt);
}

// The layering code: specs, the calculus on one order, the sources, a stack.
double layered() {
    fbsdf::Stack stack;
    stack.layers.push_back(fbsdf::parse_layer_spec("dielectric eta=1.5 alpha=0.3", 0));
    stack.layers.push_back(fbsdf::parse_layer_spec("medium tau=0.5 albedo=0.9 g=0.3", 1));
    stack.layers.push_back(fbsdf::parse_layer_spec("lambert albedo=0.5", 2));
    fbsdf::validate_stack(stack);
    fbsdf::LayeredOptions opt;
    fbsdf::LayeredReport report;
    const fbsdf::TableData data = fbsdf::make_layered(stack, opt, &report);
    const fbsdf::Quadrature q = fbsdf::hemisphere_quadrature(16);
    fbsdf::ScatteringMatrices a = fbsdf::clear_layer(8), b, c;
    fbsdf::AddScratch scratch;
    fbsdf::lambert_matrices(0.5, q, 0, b);
    fbsdf::add_layers(a, b, c, scratch);
    fbsdf::medium_thin_matrices(nullptr, q, 1, 0.5, 0.01, a);
    const int k = fbsdf::medium_matrices(&data, q, 0, 0.5, 1.0, 0.1, a, scratch);
    fbsdf::double_layer(a, 2, scratch);
    fbsdf::interface_matrices(data, q, 0, 0, true, b);
    const std::vector<double> g = fbsdf::row_guard(data, q, 0, false, 0);
    fbsdf::scale_rows(a, g, g);
    const std::vector<double> e = fbsdf::layer_albedo(fbsdf::add_layers(a, c), q.weights);
    const fbsdf::HenyeyGreensteinPhase hg;
    const Vd ad{0.3, 0.1, 0.9}, bd{-0.2, 0.0, 0.9};
    return report.max_albedo + e[0] + g[0] + double(k) + hg.eval(ad, bd)[0] +
           double(fbsdf::table_orders(data)) + fbsdf::stack_width(stack) +
           double(fbsdf::automatic_layered_nodes(stack) + fbsdf::automatic_layered_orders(stack)) +
           double(fbsdf::describe_stack(stack).size()) + fbsdf::order_weight(1);
}

double directions() {
    const Vf af{0.3f, 0.1f, 0.9f}, bf{-0.2f, 0.0f, 0.9f};
    const Vd ad{0.3, 0.1, 0.9}, bd{-0.2, 0.0, 0.9};
    const float nodes[4] = {-1.0f, -0.5f, 0.5f, 1.0f};
    return double(angles<float>(af, bf)) + angles<double>(ad, bd) +
           double(angles<float>(ad, bd)) + angles<double>(af, bf) +
           double(splines<float>(nodes, 4)) + splines<double>(nodes, 4) +
           double(series<float>()) + series<double>();
}

}  // namespace strict_headers
