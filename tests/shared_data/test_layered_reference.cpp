// make_layered against layerlab's coated gold (coated_gold.bsdf of the shared
// folder; recipe in coated_gold.info.json): a Beckmann 0.1 coating of index
// 1.5 over Beckmann 0.1 gold, 120 quadrature nodes, 267 orders, no energy
// compensation. Both tables are evaluated by this library's eval on a dense
// (theta_o, phi_o) grid at several incident cosines; per channel the lobe's
// relative L1 distance (weighted by solid angle) and the directional albedo
// are compared (docs/layered.md section 8 has the figures).

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <fourierbsdf/build/layered.hpp>
#include <fourierbsdf/fourierbsdf.hpp>

namespace test_layered_reference {

struct Vec {
    double x, y, z;
};

TEST_CASE("a layered coated gold matches layerlab's coated_gold.bsdf", "[layered][shared]") {
    const fbsdf::Table ref =
        fbsdf::Table::load(std::string(FBSDF_SHARED_DATA_DIR) + "/coated_gold.bsdf");
    fbsdf::Stack stack;
    stack.layers.push_back(
        fbsdf::parse_layer_spec("dielectric eta=1.5 alpha=0.1 distribution=beckmann", 0));
    // layerlab's gold index, absolute (it divides by the coating's 1.5 as we do).
    stack.layers.push_back(fbsdf::parse_layer_spec(
        "conductor eta=0.214763,0.559644,2.165741 k=5.974001,3.581166,2.403684 alpha=0.1 "
        "distribution=beckmann",
        1));
    fbsdf::LayeredOptions opt;
    opt.nodes = 120;
    opt.max_orders = 267;
    opt.threads = 2;
    const fbsdf::Table ours = fbsdf::Table::from_data(fbsdf::make_layered(stack, opt));
    // The same quadrature, and five grazing nodes a side (docs/layered.md section 7).
    REQUIRE(ours.node_count() == ref.node_count() + 10);
    const fbsdf::BSDF<double> a(ours), b(ref);

    const double pi = 3.14159265358979323846;
    const int nt = 180, np = 360;
    const double dt = 0.5 * pi / nt, dp = 2.0 * pi / np;
    std::vector<double> l1s;
    double worst_albedo = 0.0;
    for (double mu_i : {0.2, 0.4, 0.6, 0.8, 0.95}) {
        const Vec wi{std::sqrt(1.0 - mu_i * mu_i), 0.0, mu_i};
        double diff[3] = {0, 0, 0}, norm[3] = {0, 0, 0}, alb_a[3] = {0, 0, 0},
               alb_b[3] = {0, 0, 0};
        for (int t = 0; t < nt; ++t) {
            const double th = (t + 0.5) * dt, dw = std::sin(th) * dt * dp;
            for (int p = 0; p < np; ++p) {
                const double ph = (p + 0.5) * dp;
                const Vec wo{std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph),
                             std::cos(th)};
                const fbsdf::Spectrum<double> va = a.eval(wi, wo), vb = b.eval(wi, wo);
                for (int c = 0; c < 3; ++c) {
                    diff[c] += std::fabs(va[c] - vb[c]) * dw;
                    norm[c] += std::fabs(vb[c]) * dw;
                    alb_a[c] += va[c] * dw;
                    alb_b[c] += vb[c] * dw;
                }
            }
        }
        for (int c = 0; c < 3; ++c) {
            l1s.push_back(diff[c] / norm[c]);
            worst_albedo = std::max(worst_albedo, std::fabs(alb_a[c] - alb_b[c]));
        }
        std::printf("coated gold, mu_i %.2f: lobe L1 R %.4f G %.4f B %.4f; albedo ours %.4f "
                    "%.4f %.4f, layerlab %.4f %.4f %.4f\n",
                    mu_i, diff[0] / norm[0], diff[1] / norm[1], diff[2] / norm[2], alb_a[0],
                    alb_a[1], alb_a[2], alb_b[0], alb_b[1], alb_b[2]);
    }
    std::sort(l1s.begin(), l1s.end());
    const double median = l1s[l1s.size() / 2], worst = l1s.back();
    std::printf("coated gold: lobe L1 median %.4f, max %.4f; largest albedo difference %.4f\n",
                median, worst, worst_albedo);
    CHECK(median < 0.02);
    CHECK(worst < 0.05);
    CHECK(worst_albedo < 0.006);
}

}  // namespace test_layered_reference
