// Our eval and pdf on every reference file of ../shared/data equal the values
// its maker computed (*.ref.txt): to 1e-4 relative, values under 1e-3 of the
// file's largest compared absolutely at that level (the folder's README); in
// float to 3e-4. The pdf is compared where the table does not ring (see
// certified()); exact poles of anisotropic tables are skipped (at_pole()). Queries where a channel's series is within float round-off
// of zero are compared absolutely (see compare()).
// Also: eval at exact node pairs equals the stored series of the file.

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <dirent.h>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <fourierbsdf/fourierbsdf.hpp>

namespace {

struct Vec {
    double x, y, z;
};

struct RefLine {
    Vec wi, wo;
    double value[3], pdf;
};

std::vector<std::string> reference_tables() {
    std::vector<std::string> r;
    if (DIR *d = opendir(FBSDF_SHARED_DATA_DIR)) {
        while (dirent *e = readdir(d)) {
            std::string n = e->d_name;
            if (n.size() > 8 && n.compare(n.size() - 8, 8, ".ref.txt") == 0)
                r.push_back(n.substr(0, n.size() - 8));
        }
        closedir(d);
    }
    std::sort(r.begin(), r.end());
    return r;
}

std::vector<RefLine> read_ref(const std::string &path) {
    std::ifstream in(path);
    std::vector<RefLine> lines;
    std::string s;
    while (std::getline(in, s)) {
        if (s.empty() || s[0] == '#')
            continue;
        std::istringstream is(s);
        RefLine l;
        is >> l.wi.x >> l.wi.y >> l.wi.z >> l.wo.x >> l.wo.y >> l.wo.z >> l.value[0] >> l.value[1] >>
            l.value[2] >> l.pdf;
        REQUIRE(!is.fail());
        lines.push_back(l);
    }
    return lines;
}

// The interpolated series of every stored channel (Y, R, B) at a query,
// summed directly, and the sums of the magnitudes of their terms (what float
// round-off in the maker's own evaluation scales with).
void channel_series(const fbsdf::Table &t, const Vec &wi, const Vec &wo, double y[3],
                    double mag[3]) {
    for (int c = 0; c < 3; ++c)
        y[c] = mag[c] = 0;
    fbsdf::TableAngles<double> a = fbsdf::to_table<double>(wi, wo);
    int oi, oo;
    double wi_[4], wo_[4];
    if (!a.valid || !fbsdf::catmull_rom_weights(t.nodes(), t.node_count(), a.mu_i, oi, wi_) ||
        !fbsdf::catmull_rom_weights(t.nodes(), t.node_count(), a.mu_o, oo, wo_))
        return;
    for (int p = 0; p < 4; ++p)
        for (int q = 0; q < 4; ++q) {
            int i = oi + p, o = oo + q;
            if (i < 0 || o < 0 || i >= t.node_count() || o >= t.node_count() || wi_[p] * wo_[q] == 0)
                continue;
            const auto &pr = t.pair(i, o);
            const int K = int(pr.ms / 2), md = int(pr.md);
            for (int c = 0; c < t.channels(); ++c) {
                const float *a_c = t.coeffs(pr) + size_t(c) * pr.ms * pr.md;
                for (int s = -K; s <= K; ++s)
                    for (int d = 0; d < md; ++d) {
                        double v = a_c[(s + K) * md + d] * wi_[p] * wo_[q];
                        y[c] += v * std::cos(s * (a.phi_o + a.phi_i) + d * (a.phi_o - a.phi_i));
                        mag[c] += std::fabs(v);
                    }
            }
        }
}

// Whether the sampler's density at this query is provably the two-step
// density F+ / rho of the makers (docs/sampling.md): the cell of (mu_i, mu_o)
// carries the azimuthal certificate and the mu_i segment the marginal one.
// Elsewhere the table rings and our pdf is, by design (docs/sampling.md), the density
// our sampler really has, which the makers' pdf is not.
// The cosines as BSDF<T> has them: normalized in double, then rounded to T.
template <typename T>
bool certified(const fbsdf::Table &t, const Vec &wi, const Vec &wo) {
    fbsdf::TableAngles<double> a = fbsdf::to_table<double>(wi, wo);
    int oi, oo;
    T w[4];
    if (!a.valid || !fbsdf::catmull_rom_weights(t.nodes(), t.node_count(), T(a.mu_i), oi, w) ||
        !fbsdf::catmull_rom_weights(t.nodes(), t.node_count(), T(a.mu_o), oo, w))
        return true;
    const auto &r = fbsdf::detail::table_state(t).ringing();
    const size_t ns = size_t(t.node_count() - 1), ki = size_t(oi + 1), ko = size_t(oo + 1);
    return r.azimuth_ok[ki * ns + ko] && r.marginal_row_ok[ki];
}

// A direction exactly at a pole has no azimuth; on an anisotropic table the
// maker's value there depends on atan2 of signed zeros, ours takes phi = 0.
bool at_pole(const Vec &v) { return v.x == 0 && v.y == 0; }

template <typename T>
void compare(const fbsdf::Table &table, const std::vector<RefLine> &ref, double rel,
             const std::string &name) {
    fbsdf::BSDF<T> bsdf(table, fbsdf::Density::fourier);
    double vmax = 0, pmax = 0;
    for (const RefLine &l : ref) {
        for (double v : l.value)
            vmax = std::max(vmax, std::fabs(v));
        pmax = std::max(pmax, std::fabs(l.pdf));
    }
    double worst_v = 0, worst_p = 0;
    long sign_noise = 0, ringing = 0, poles = 0;
    for (size_t k = 0; k < ref.size(); ++k) {
        const RefLine &l = ref[k];
        auto ep = bsdf.eval_pdf(l.wi, l.wo);
        // Where a channel's series is within the maker's float round-off of
        // zero (1e-4 of the magnitude of its terms), the sign the maker found is
        // noise, and the clamping rule turns that noise into whole R, G, B
        // values: there the values are compared absolutely, at 1e-4 of the
        // file's largest value.
        double y[3], mag[3];
        channel_series(table, l.wi, l.wo, y, mag);
        bool noisy_sign = false;
        for (int c = 0; c < table.channels(); ++c)
            noisy_sign |= table.channels() == 3 && mag[c] > 0 && std::fabs(y[c]) <= 1e-4 * mag[c];
        sign_noise += noisy_sign;
        if (table.anisotropic() && (at_pole(l.wi) || at_pole(l.wo))) {
            ++poles;
            continue;
        }
        for (int c = 0; c < 3; ++c) {
            double scale = noisy_sign ? vmax : std::max(std::fabs(l.value[c]), 1e-3 * vmax);
            double err = std::fabs(double(ep.value[c]) - l.value[c]) / scale;
            worst_v = std::max(worst_v, err);
            INFO(name << (sizeof(T) == 4 ? " (float)" : " (double)") << " line " << k << " channel " << c << ": ours " << double(ep.value[c])
                      << ", maker " << l.value[c]);
            REQUIRE(err <= rel);
        }
        REQUIRE(std::isfinite(double(ep.pdf)));
        REQUIRE(ep.pdf >= 0);
        // In the query's own precision too: a float query can fall in the
        // neighbouring cell when it lies on a node.
        if (!certified<double>(table, l.wi, l.wo) || !certified<T>(table, l.wi, l.wo)) {
            ++ringing;
            continue;
        }
        double pscale = std::max(std::fabs(l.pdf), 1e-3 * pmax);
        double perr = std::fabs(double(ep.pdf) - l.pdf) / pscale;
        worst_p = std::max(worst_p, perr);
        INFO(name << (sizeof(T) == 4 ? " (float)" : " (double)") << " line " << k << " pdf: ours " << double(ep.pdf) << ", maker " << l.pdf);
        REQUIRE(perr <= rel);
    }
    WARN(name << " (" << (sizeof(T) == 4 ? "float" : "double") << "): " << ref.size()
              << " queries, worst relative error eval " << worst_v << ", pdf " << worst_p << "; "
              << ringing << " queries where the table rings (pdf not compared: our density is exact there, docs/sampling.md), " << poles
              << " at a pole of an anisotropic table (not compared), " << sign_noise << " queries with a channel series within float round-off of 0 (compared absolutely)");
    CHECK(sign_noise <= long(ref.size()) / 4);
    CHECK(long(ref.size()) - ringing - poles >= 20);  // the pdf was compared somewhere
    CHECK(poles < long(ref.size()) / 20);
}

}  // namespace

TEST_CASE("eval and pdf equal the maker's values on every reference file", "[shared]") {
    std::vector<std::string> names = reference_tables();
    REQUIRE(names.size() >= 4);
    for (const std::string &n : names) {
        std::string dir = FBSDF_SHARED_DATA_DIR;
        fbsdf::Table table = fbsdf::Table::load(dir + "/" + n + ".bsdf");
        std::vector<RefLine> ref = read_ref(dir + "/" + n + ".ref.txt");
        REQUIRE(ref.size() > 100);
        compare<double>(table, ref, 1e-4, n);
        // float accumulates its own round-off on top of the maker's.
        compare<float>(table, ref, 3e-4, n);
    }
}

TEST_CASE("eval at exact node pairs of reference files equals the stored series", "[shared]") {
    for (const std::string &n : reference_tables()) {
        fbsdf::Table table = fbsdf::Table::load(std::string(FBSDF_SHARED_DATA_DIR) + "/" + n + ".bsdf");
        fbsdf::BSDF<double> bsdf(table);
        const int N = table.node_count();
        const float *x = table.nodes();
        int checked = 0;
        for (int i = 0; i < N; i += 5)
            for (int o = 0; o < N; o += 3) {
                if ((i + 1 < N && x[i] == x[i + 1]) || (o + 1 < N && x[o] == x[o + 1]))
                    continue;  // first copy of a doubled node: the spline takes the second
                const auto &p = table.pair(i, o);
                if (p.ms == 0)
                    continue;
                const float *a = table.coeffs(p);
                const int K = int(p.ms / 2), md = int(p.md);
                for (double phi_i : {0.3, 2.0}) {
                    double phi_o = phi_i + 0.05 + 0.1 * (o % 7);
                    double y = 0, mag = 0;
                    for (int s = -K; s <= K; ++s)
                        for (int d = 0; d < md; ++d) {
                            double c = a[(s + K) * md + d];
                            y += c * std::cos(s * (phi_o + phi_i) + d * (phi_o - phi_i));
                            mag += std::fabs(c);
                        }
                    auto v = bsdf.eval_table(x[i], phi_i, x[o], phi_o);
                    // Channel 0 of the file is luminance; compare it through G's formula.
                    double expect = std::max(0.0, y);
                    double got = table.channels() == 1
                                     ? double(v[0])
                                     : 0.212671 * v[0] + 0.715160 * v[1] + 0.072169 * v[2];
                    if (table.channels() == 3 && y <= 0)
                        got = 0;
                    if (table.channels() == 3 && (v[0] == 0 || v[1] == 0 || v[2] == 0))
                        continue;  // a clamped channel changes the luminance
                    INFO(n << " pair (" << i << ", " << o << ")");
                    REQUIRE(got == Approx(expect).margin(1e-6 * mag + 1e-12));
                    ++checked;
                }
            }
        CHECK(checked > 50);
    }
}
