// Writes the seed corpus of the fuzz targets: small valid tables of every
// kind the readers accept (SCATFUN v1 / v2 and .fbsdf f32 / f16 / with SAMP
// / with GRID; 1 / 3 channels, ringing, empty pairs, transmission only). Run
// once; its output is committed in fuzz/corpus/{scatfun,fbsdf}/.
//   make_seeds OUT_DIR      (writes OUT_DIR/scatfun/*.bsdf, OUT_DIR/fbsdf/*.fbsdf)

#include <fourierbsdf/fourierbsdf.hpp>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

namespace {

enum class Kind { Smooth, Ringing, Empty, Transmission };

fbsdf::TableData seed_table(int channels, int K, int md, Kind kind) {
    fbsdf::TableData d;
    d.nodes = {-1.0f, -0.5f, 0.0f, 0.0f, 0.5f, 1.0f};
    d.channels = channels;
    d.eta = kind == Kind::Transmission ? 1.5f : 1.0f;
    const int n = int(d.nodes.size());
    d.pairs.resize(size_t(n) * n);
    for (int i = 0; i < n; ++i)
        for (int o = 0; o < n; ++o) {
            const bool reflection = d.nodes[i] * d.nodes[o] < 0.0f;
            if (kind == Kind::Empty && (i + o) % 2 == 0)
                continue;
            if (kind == Kind::Transmission && reflection)
                continue;
            auto &p = d.pairs[size_t(i) * n + o];
            p.offset = uint32_t(d.coeffs.size());
            p.ms = uint32_t(2 * K + 1);
            p.md = uint32_t(md);
            const float c0 = 0.3f + 0.1f * float((i * 7 + o * 3) % 5);
            for (int c = 0; c < channels; ++c)
                for (int s = -K; s <= K; ++s)
                    for (int j = 0; j < md; ++j) {
                        // Ringing: coefficients of a truncated narrow lobe,
                        // whose series dips below zero.
                        float v = kind == Kind::Ringing ? c0 * (j == 0 ? 0.5f : 1.0f)
                                                        : c0 * std::pow(0.4f, float(j));
                        if (s != 0)
                            v *= 0.1f;
                        d.coeffs.push_back(v * (1.0f + 0.2f * float(c)));
                    }
        }
    d.metadata = "{}";
    return d;
}

}  // namespace

int main(int argc, char **argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: make_seeds OUT_DIR\n");
        return 2;
    }
    const std::string dir = argv[1];
    struct Seed {
        const char *name;
        int channels, K, md;
        Kind kind;
    };
    const Seed seeds[] = {
        {"v1_y_smooth.bsdf", 1, 0, 4, Kind::Smooth},
        {"v1_rgb_smooth.bsdf", 3, 0, 3, Kind::Smooth},
        {"v1_y_ringing.bsdf", 1, 0, 6, Kind::Ringing},
        {"v1_y_empty_pairs.bsdf", 1, 0, 2, Kind::Empty},
        {"v1_y_transmission.bsdf", 1, 0, 3, Kind::Transmission},
        {"v2_y_smooth.bsdf", 1, 1, 3, Kind::Smooth},
        {"v2_rgb_smooth.bsdf", 3, 1, 2, Kind::Smooth},
        {"v2_y_ringing.bsdf", 1, 2, 4, Kind::Ringing},
        {"v2_y_transmission.bsdf", 1, 1, 2, Kind::Transmission},
    };
    int k = 0;
    for (const Seed &s : seeds) {
        const fbsdf::Table t = fbsdf::Table::from_data(seed_table(s.channels, s.K, s.md, s.kind));
        const std::string path = dir + "/scatfun/" + s.name;
        fbsdf::save_scatfun(t, path);
        std::printf("%s\n", path.c_str());
        fbsdf::FbsdfOptions opt;
        opt.precision = k % 2 ? fbsdf::Precision::f16 : fbsdf::Precision::f32;
        opt.sampling_tables = k % 3 == 0;
        opt.sampling_grid = k % 2 == 0;
        const std::string fpath =
            dir + "/fbsdf/" + std::string(s.name, std::strlen(s.name) - 5) + ".fbsdf";
        fbsdf::save_fbsdf(t, fpath, opt);
        std::printf("%s\n", fpath.c_str());
        ++k;
    }
    return 0;
}
