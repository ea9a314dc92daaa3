// Re-truncation and conversion (build/truncate.hpp, `fbsdf convert`): the stated
// bound of docs/format.md section 7 holds at node pairs and between them, the
// error is monotone in the tolerance, channels and orders are cut as asked.

#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <vector>

#include <fourierbsdf/build/analytic.hpp>
#include <fourierbsdf/bsdf.hpp>
#include <fourierbsdf/io/fbsdf.hpp>
#include <fourierbsdf/build/project.hpp>
#include <fourierbsdf/build/truncate.hpp>

namespace test_convert {

namespace {

namespace an = fbsdf::analytic;

// A finely truncated source table (tolerance 1e-6), one channel so that eval
// is the Y series itself, or three.
fbsdf::Table source(int channels, bool anisotropic) {
    an::Conductor m;
    an::find_metal("Au", m.eta, m.k);
    m.alpha_u = 0.15;
    m.alpha_v = anisotropic ? 0.4 : 0.15;
    fbsdf::ProjectOptions o;
    o.nodes = anisotropic ? 12 : 24;
    o.channels = channels;
    o.tolerance = 1e-6;
    o.max_order_d = anisotropic ? 64 : 0;
    return fbsdf::Table::from_data(fbsdf::project(m, o), "source");
}

fbsdf::Table cut(const fbsdf::Table &t, double tol, const std::vector<double> &peaks,
                 int channels = 0, int ks = -1, int kd = -1) {
    fbsdf::RetruncateOptions o;
    o.tolerance = tol;
    o.channels = channels;
    o.max_order_s = ks;
    o.max_order_d = kd;
    return fbsdf::Table::from_data(fbsdf::retruncate(t, o, peaks), "cut");
}

}  // namespace

TEST_CASE("the truncation bound holds at node pairs and between them", "[convert]") {
    for (bool aniso : {false, true}) {
        INFO((aniso ? "anisotropic" : "isotropic"));
        const fbsdf::Table in = source(1, aniso);
        const std::vector<double> peaks = fbsdf::table_peaks(in);
        const int n = in.node_count();
        for (double tol : {1e-3, 1e-2, 1e-1}) {
            const fbsdf::Table out = cut(in, tol, peaks);
            REQUIRE(fbsdf::conversion_error(in, out, peaks).max_relative <= tol);
            fbsdf::BSDF<double> bi(in), bo(out);
            std::mt19937 rng(31);
            std::uniform_real_distribution<double> u(0.0, 1.0);
            // R(i): the largest pair peak of row i (the reference of the tolerance).
            std::vector<double> R(n);
            for (int i = 0; i < n; ++i)
                R[i] = fbsdf::row_references(peaks, n, 1, i)[0];
            // At node pairs: |F_in - F_out| <= tol R(i) at every azimuth.
            int checked = 0;
            for (int i = 0; i < n; ++i)
                for (int o = 0; o < n; ++o) {
                    if (!in.pair(i, o).md || in.nodes()[i] == 0.0f || in.nodes()[o] == 0.0f)
                        continue;
                    const double P = R[i];
                    for (int k = 0; k < 3; ++k) {
                        double pi_ = 2 * fbsdf::kPi * u(rng), po = 2 * fbsdf::kPi * u(rng);
                        double a = bi.eval_table(in.nodes()[i], pi_, in.nodes()[o], po)[0];
                        double b = bo.eval_table(in.nodes()[i], pi_, in.nodes()[o], po)[0];
                        // eval clamps negative values to 0, which only shrinks the gap.
                        REQUIRE(std::abs(a - b) <= tol * P * (1 + 1e-6) + 1e-9);
                        ++checked;
                    }
                }
            REQUIRE(checked > 50);
            // Between nodes: at most sum |w_i w_o| tol R over the blended pairs.
            for (int k = 0; k < 3000; ++k) {
                double mu_i = 2 * u(rng) - 1, mu_o = 2 * u(rng) - 1;
                double pi_ = 2 * fbsdf::kPi * u(rng), po = 2 * fbsdf::kPi * u(rng);
                int oi = 0, oo = 0;
                double wi[4] = {0, 0, 0, 0}, wo[4] = {0, 0, 0, 0};
                REQUIRE(fbsdf::catmull_rom_weights(in.nodes(), n, mu_i, oi, wi));
                REQUIRE(fbsdf::catmull_rom_weights(in.nodes(), n, mu_o, oo, wo));
                double bound = 0;
                for (int a = 0; a < 4; ++a)
                    for (int b = 0; b < 4; ++b) {
                        int ii = oi + a, jj = oo + b;
                        if (ii < 0 || ii >= n || jj < 0 || jj >= n)
                            continue;
                        bound += std::abs(wi[a] * wo[b]) * tol * R[ii];
                    }
                double x = bi.eval_table(mu_i, pi_, mu_o, po)[0];
                double y = bo.eval_table(mu_i, pi_, mu_o, po)[0];
                REQUIRE(std::abs(x - y) <= bound * (1 + 1e-6) + 1e-9);
            }
        }
    }
}

TEST_CASE("truncation error and size are monotone in the tolerance", "[convert]") {
    const fbsdf::Table in = source(3, false);
    const std::vector<double> peaks = fbsdf::table_peaks(in);
    double last_error = 0;
    size_t last_coeffs = in.coeff_count() + 1;
    for (double tol : {1e-5, 1e-4, 1e-3, 1e-2, 1e-1}) {
        const fbsdf::Table out = cut(in, tol, peaks);
        double e = fbsdf::conversion_error(in, out, peaks).max_relative;
        INFO("tolerance " << tol);
        REQUIRE(e <= tol);
        REQUIRE(e >= last_error);
        REQUIRE(out.coeff_count() <= last_coeffs);
        last_error = e;
        last_coeffs = out.coeff_count();
    }
    REQUIRE(last_coeffs < in.coeff_count() / 2);
    REQUIRE(last_error > 1e-2);  // the loosest tolerance was used, not ignored
}

TEST_CASE("convert keeps Y, caps orders, and zero tolerance is lossless", "[convert]") {
    const fbsdf::Table in = source(3, true);
    const std::vector<double> peaks = fbsdf::table_peaks(in);
    // Tolerance 0 keeps every non-zero term: the values are unchanged.
    const fbsdf::Table same = cut(in, 0.0, peaks);
    REQUIRE(fbsdf::conversion_error(in, same, peaks).max_absolute == 0.0);
    // One channel: exactly the Y blocks of the input.
    const fbsdf::Table y = cut(in, 0.0, peaks, 1);
    REQUIRE(y.channels() == 1);
    const int n = in.node_count();
    for (int i = 0; i < n; ++i)
        for (int o = 0; o < n; ++o) {
            const auto &p = in.pair(i, o), &q = y.pair(i, o);
            if (!p.md)
                continue;
            REQUIRE(q.ms <= p.ms);
            const int K = int(p.ms / 2), Kq = int(q.ms / 2);
            for (int s = -Kq; s <= Kq; ++s)
                for (uint32_t d = 0; d < q.md; ++d)
                    REQUIRE(y.coeffs(q)[(s + Kq) * q.md + d] == in.coeffs(p)[(s + K) * p.md + d]);
        }
    // Caps on the orders.
    const fbsdf::Table capped = cut(in, 0.0, peaks, 0, 1, 8);
    REQUIRE(capped.max_order_s() <= 1);
    REQUIRE(capped.max_order_d() <= 8);
    REQUIRE(fbsdf::conversion_error(in, capped, peaks).max_relative > 0.0);
    REQUIRE_THROWS_AS(cut(in, 0.0, peaks, 2), fbsdf::Error);
}

TEST_CASE("f16 conversion error stays within the float16 bound", "[convert]") {
    const fbsdf::Table in = source(3, false);
    const std::vector<double> peaks = fbsdf::table_peaks(in);
    fbsdf::FbsdfOptions o;
    o.precision = fbsdf::Precision::f16;
    const std::vector<unsigned char> bytes = fbsdf::encode_fbsdf(in, o);
    const fbsdf::Table h = fbsdf::decode_fbsdf(bytes.data(), bytes.size(), "f16");
    // Per pair: sum |a - h(a)| <= 2^-11 sum |a| + 2^-25 N (docs/format.md 5.4);
    // conversion_error's absolute figure is the largest such sum.
    double bound = 0;
    const int n = in.node_count();
    for (int i = 0; i < n; ++i)
        for (int oo = 0; oo < n; ++oo) {
            const auto &p = in.pair(i, oo);
            for (int c = 0; c < 3; ++c) {
                double s = 0;
                for (uint32_t k = 0; k < p.ms * p.md; ++k)
                    s += std::abs(in.coeffs(p)[c * p.ms * p.md + k]);
                bound = std::max(bound, std::ldexp(s, -11) + std::ldexp(double(p.ms * p.md), -25));
            }
        }
    const fbsdf::ConversionError e = fbsdf::conversion_error(in, h, peaks);
    REQUIRE(e.max_absolute > 0.0);
    REQUIRE(e.max_absolute <= bound);
}

}  // namespace test_convert
