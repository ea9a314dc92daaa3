#pragma once

// Projection of an isotropic model (analytic.hpp's interface, as project.hpp
// takes it) straight onto a stack's quadrature (docs/layered.md section 3):
// only the pairs of quadrature nodes the layering reads, only the blocks the
// model has, each pair by its own cosine transform on nested azimuth grids,
// and the rows of pairs in parallel. The result is a TableData on
// stack_nodes(q) (Y, R, B per pair as project stores them), so the layer
// sources read it as they read project's tables.
//
// For a pair (mu_i, mu_o) the azimuthal profile F(phi) is even, so its cosine
// coefficients follow from the N + 1 samples phi_j = pi j / N (the type-I
// discrete cosine transform, exact for series of order <= N):
//   A_m = (c_m / N) (F_0 / 2 + (-1)^m F_N / 2 + sum_{0<j<N} F_j cos(pi j m / N)),
//   c_0 = c_N = 1, c_m = 2 otherwise,
// which is the real spectrum of the even extension of the samples to 2 N
// points, computed by one complex FFT of N points (the even and odd samples
// as real and imaginary parts). Grids nest (N -> 2 N adds the odd samples),
// so refining a pair reuses every evaluation.

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <exception>
#include <initializer_list>
#include <string>
#include <thread>
#include <vector>

#include "../detail/math/fft.hpp"
#include "../detail/math/fourier.hpp"
#include "../error.hpp"
#include "../table_data.hpp"
#include "analytic.hpp"
#include "project.hpp"
#include "quadrature.hpp"
#include "truncate.hpp"

namespace fbsdf {

// The table nodes of a stack on the hemisphere's directions x_0 < .. < x_{h-1}
// (hemisphere_directions: the extra directions, then the quadrature's nodes):
//   -x_{h-1} .. -x_0, 0, 0, x_0 .. x_{h-1}
// (docs/representation.md section 5), so +x_a has index h + 2 + a and -x_a
// index h - 1 - a. The x_a are expected to be floats already.
inline std::vector<float> stack_nodes(const Quadrature &hemi) {
    const std::vector<double> x = hemisphere_directions(hemi);
    const size_t h = x.size();
    std::vector<float> v;
    v.reserve(2 * h + 2);
    for (size_t a = h; a-- > 0;)
        v.push_back(-float(x[a]));
    v.push_back(0.0f);
    v.push_back(0.0f);
    for (size_t a = 0; a < h; ++a)
        v.push_back(float(x[a]));
    return v;
}

inline size_t node_down(size_t h, size_t a) { return h + 2 + a; }  // mu = +x_a
inline size_t node_up(size_t h, size_t a) { return h - 1 - a; }    // mu = -x_a

// The four blocks of a layer (docs/layered.md section 2) as table node
// indices: block 0 Rt (down -> up), 1 Tt (down -> down), 2 Rb (up -> down),
// 3 Tb (up -> up).
inline size_t block_row(size_t h, int block, size_t a) {
    return block < 2 ? node_down(h, a) : node_up(h, a);
}
inline size_t block_col(size_t h, int block, size_t b) {
    return block == 0 || block == 3 ? node_up(h, b) : node_down(h, b);
}

namespace detail {

// Runs job(k, worker) for k = 0 .. count-1 on `threads` threads (worker: 0 ..
// threads-1, the calling thread is 0); the first error is thrown again on the
// calling thread.
template <class Job>
inline void parallel_for(int count, int threads, const Job &job) {
    std::atomic<int> next(0);
    std::string error;
    std::atomic<bool> failed(false);
    auto worker = [&](int id) {
#if defined(__cpp_exceptions) || defined(__EXCEPTIONS) || defined(_CPPUNWIND)
        try {
            for (int k = next++; k < count && !failed; k = next++)
                job(k, id);
        } catch (const std::exception &e) {
            if (!failed.exchange(true))
                error = e.what();
        }
#else
        for (int k = next++; k < count; k = next++)
            job(k, id);
#endif
    };
    const int t = std::max(1, std::min(threads, count));
    std::vector<std::thread> pool;
    for (int k = 1; k < t; ++k)
        pool.emplace_back(worker, k);
    worker(0);
    for (std::thread &th : pool)
        th.join();
    if (failed)
        FBSDF_THROW Error(error);
}

// What every row of a projection shares: the finest grid's angles and the
// twiddles of a radix-2 FFT up to its size, per stage (stage `len` holds
// e^{-2 pi i k / len}, k < len / 2, at [len / 2, len)), contiguous so that
// the butterflies of a stage read them in order; the transform works on
// split real and imaginary arrays.
struct AzimuthGrid {
    size_t n_max = 0;              // intervals of the finest grid (a power of two)
    std::vector<double> cos, sin;  // of pi j / n_max, j = 0 .. n_max
    std::vector<double> tw_re, tw_im;

    explicit AzimuthGrid(size_t n)
        : n_max(n), cos(n + 1), sin(n + 1), tw_re(std::max<size_t>(n, 2)),
          tw_im(std::max<size_t>(n, 2)) {
        for (size_t j = 0; j <= n; ++j) {
            cos[j] = std::cos(kPi * double(j) / double(n));
            sin[j] = std::sin(kPi * double(j) / double(n));
        }
        for (size_t len = 2; len <= n; len <<= 1)
            for (size_t k = 0; k < len / 2; ++k) {
                tw_re[len / 2 + k] = std::cos(kTwoPi * double(k) / double(len));
                tw_im[len / 2 + k] = -std::sin(kTwoPi * double(k) / double(len));
            }
    }

    // In place, X_k = sum_j x_j e^{-2 pi i j k / N} (N a power of two <= n_max).
    void fft(double *re, double *im, size_t N) const {
        for (size_t i = 1, j = 0; i < N; ++i) {
            size_t bit = N >> 1;
            for (; j & bit; bit >>= 1)
                j ^= bit;
            j ^= bit;
            if (i < j) {
                std::swap(re[i], re[j]);
                std::swap(im[i], im[j]);
            }
        }
        for (size_t len = 2; len <= N; len <<= 1) {
            const size_t half = len / 2;
            const double *wr = tw_re.data() + half, *wi = tw_im.data() + half;
            for (size_t i = 0; i < N; i += len) {
                double *ar = re + i, *ai = im + i, *br = ar + half, *bi = ai + half;
                for (size_t k = 0; k < half; ++k) {
                    const double tr = br[k] * wr[k] - bi[k] * wi[k];
                    const double ti = br[k] * wi[k] + bi[k] * wr[k];
                    br[k] = ar[k] - tr;
                    bi[k] = ai[k] - ti;
                    ar[k] += tr;
                    ai[k] += ti;
                }
            }
        }
    }

    // The cosine coefficients A_0 .. A_N of samples f[j * (n_max / N)],
    // j = 0 .. N (the header's transform); re, im: N doubles of scratch each.
    void cosine_coefficients(const double *f, size_t N, double *re, double *im,
                             double *A) const {
        const size_t st = n_max / N;
        if (N == 1) {
            A[0] = 0.5 * (f[0] + f[st]);
            A[1] = 0.5 * (f[0] - f[st]);
            return;
        }
        // The even extension g_j (j < 2 N) packed as z_k = g_2k + i g_2k+1.
        for (size_t k = 0; k < N; ++k) {
            const size_t j0 = 2 * k, j1 = 2 * k + 1;
            re[k] = f[(j0 <= N ? j0 : 2 * N - j0) * st];
            im[k] = f[(j1 <= N ? j1 : 2 * N - j1) * st];
        }
        fft(re, im, N);
        // G_m = E_m + e^{-i pi m / N} O_m, E and O the spectra of the even and
        // odd samples; G is real (g is even), and A_m = c_m G_m / (2 N).
        const double inv = 1.0 / double(N);
        for (size_t m = 0; m <= N; ++m) {
            const size_t p = m % N, r = (N - m) % N;
            const double c = cos[m * st], s = sin[m * st];
            const double G = 0.5 * (re[p] + re[r]) + 0.5 * c * (im[p] + im[r]) -
                             0.5 * s * (re[p] - re[r]);
            A[m] = (m == 0 || m == N ? 0.5 : 1.0) * G * inv;
        }
    }
};

// Evaluators of one pair's azimuthal profile F(phi) (the model's
// eval(wi, wo) = f |wo.z| at wi = (s_i, 0, mu_i), wo = -(s_o cos phi,
// s_o sin phi, mu_o), docs/api.md): begin(mu_i, mu_o) once per pair, then
// eval(cos phi, sin phi, rgb). ModelPair calls any model; the microfacet
// pairs below take what depends on the pair alone (Smith's G1 of either
// direction, a conductor's Fresnel table) out of the azimuthal loop and give
// the model's values to round-off (tests/test_layered.cpp checks them).
template <class Model>
struct ModelPair {
    const Model *model = nullptr;
    double mu_i = 0.0, s_i = 0.0, mu_o = 0.0, s_o = 0.0;

    explicit ModelPair(const Model &m) : model(&m) {}
    void begin(double mi, double mo) {
        mu_i = mi;
        mu_o = mo;
        s_i = std::sqrt(std::max(0.0, 1.0 - mi * mi));
        s_o = std::sqrt(std::max(0.0, 1.0 - mo * mo));
    }
    void eval(double c, double s, double *v) const {
        const std::array<double, 3> rgb =
            model->eval(Dir{s_i, 0.0, mu_i}, Dir{-s_o * c, -s_o * s, -mu_o});
        v[0] = rgb[0];
        v[1] = rgb[1];
        v[2] = rgb[2];
    }
};

// Smith's G1 of a direction without the side check (chi+, applied per
// sample): G1 depends on the microfacet normal only through that check.
inline double smith_g1(const analytic::Microfacet &mf, const analytic::Vec3 &v) {
    return mf.G1(v, analytic::Vec3{0.0, 0.0, 1.0});
}

// What a microfacet pair keeps: wi, the outgoing cosine and sine, and
// Smith's G1 of both directions.
struct MicrofacetPair {
    analytic::Microfacet mf;
    analytic::Vec3 wi{0.0, 0.0, 1.0};
    double mu_o = 0.0, s_o = 0.0, g1i = 0.0, g1o = 0.0;

    void begin(double mi, double mo) {
        wi = {std::sqrt(std::max(0.0, 1.0 - mi * mi)), 0.0, mi};
        mu_o = mo;
        s_o = std::sqrt(std::max(0.0, 1.0 - mo * mo));
        g1i = smith_g1(mf, wi);
        g1o = smith_g1(mf, analytic::Vec3{s_o, 0.0, -mo});
    }
};

// analytic::Dielectric (Walter et al. 2007 eqs. 20, 21) with G1 per pair.
struct DielectricPair : MicrofacetPair {
    analytic::Dielectric model;

    explicit DielectricPair(const analytic::Dielectric &m)
        : MicrofacetPair{{m.distribution, m.alpha, m.alpha}}, model(m) {}
    void eval(double c, double s, double *v) const {
        v[0] = v[1] = v[2] = 0.0;
        const analytic::Vec3 wo{-s_o * c, -s_o * s, -mu_o};
        if (wi.z == 0.0 || wo.z == 0.0)
            return;
        const bool reflect = wi.z * wo.z > 0.0;
        const double e = reflect ? 1.0 : (wi.z > 0.0 ? model.eta : 1.0 / model.eta);
        analytic::Vec3 m{wi.x + e * wo.x, wi.y + e * wo.y, wi.z + e * wo.z};
        const double len = std::sqrt(analytic::dot(m, m));
        if (!(len > 0.0))
            return;
        const double k = (m.z < 0.0 ? -1.0 : 1.0) / len;
        m = {k * m.x, k * m.y, k * m.z};
        const double ci = analytic::dot(wi, m), co = analytic::dot(wo, m);
        if (!(ci * wi.z > 0.0 && co * wo.z > 0.0))
            return;  // the chi+ of G1 (analytic.hpp)
        const double G = g1i * g1o, D = mf.D(m), F = analytic::fresnel_dielectric(ci, model.eta);
        double r;
        if (reflect) {
            r = F * D * G / (4.0 * std::fabs(wi.z));
        } else {
            const double den = ci + e * co;
            r = (1.0 - F) * D * G * e * e * std::fabs(ci * co) / (std::fabs(wi.z) * den * den);
        }
        v[0] = v[1] = v[2] = r;
    }
};

// analytic::Conductor (isotropic, one-sided; Walter et al. 2007 eq. 20) with
// G1 per pair and the Fresnel reflectance of each channel interpolated in a
// table of the cosine (kFresnelIntervals linear segments on [0, 1]; the
// reflectance is smooth there, the error is below 1e-7).
struct ConductorPair : MicrofacetPair {
    static constexpr int kFresnelIntervals = 4096;
    std::vector<double> fresnel[3];

    explicit ConductorPair(const analytic::Conductor &m)
        : MicrofacetPair{{m.distribution, m.alpha_u, m.alpha_v}} {
        for (int c = 0; c < 3; ++c) {
            fresnel[c].resize(kFresnelIntervals + 2);
            for (int k = 0; k <= kFresnelIntervals; ++k)
                fresnel[c][size_t(k)] = analytic::fresnel_conductor(
                    double(k) / kFresnelIntervals, m.eta[size_t(c)], m.k[size_t(c)]);
            fresnel[c][kFresnelIntervals + 1] = fresnel[c][kFresnelIntervals];
        }
    }
    double fresnel_at(int c, double x) const {
        const double t = std::min(1.0, std::max(0.0, x)) * kFresnelIntervals;
        const int k = std::min(kFresnelIntervals - 1, int(t));
        const double *f = fresnel[c].data() + k, u = t - double(k);
        return f[0] + u * (f[1] - f[0]);
    }
    void eval(double c, double s, double *v) const {
        v[0] = v[1] = v[2] = 0.0;
        const analytic::Vec3 wo{-s_o * c, -s_o * s, -mu_o};
        if (!(wi.z > 0.0 && wo.z > 0.0))
            return;
        analytic::Vec3 h{wi.x + wo.x, wi.y + wo.y, wi.z + wo.z};
        const double k = 1.0 / std::sqrt(analytic::dot(h, h));
        h = {k * h.x, k * h.y, k * h.z};
        const double ci = analytic::dot(wi, h);
        if (!(ci > 0.0 && analytic::dot(wo, h) > 0.0))
            return;
        const double common = mf.D(h) * g1i * g1o / (4.0 * wi.z);
        for (int ch = 0; ch < 3; ++ch)
            v[ch] = common * fresnel_at(ch, ci);
    }
};

struct ProjectedRow {
    std::vector<uint16_t> md;  // per column b
    std::vector<float> coeffs;  // per column with md > 0: [channel][m]
};

// One row of one block: pairs (block_row(a), block_col(b)) for columns
// b = first .. h-1 (the others: empty).
template <class PairEval>
inline void project_row(PairEval ev, const std::vector<float> &nodes, size_t h, int block,
                        size_t a, size_t first, int channels, int cap, double tolerance,
                        double floor, const AzimuthGrid &grid, ProjectedRow &out,
                        size_t lobe_first = 0) {
    const size_t nmax = grid.n_max;
    const int C = channels;
    const double mu_i = double(nodes[block_row(h, block, a)]);
    // The lobe's reference (of f = F / |mu_o|) from below: the model at
    // phi_d = 0 and pi of every pair, where lobes peak.
    double lobe[3] = {0.0, 0.0, 0.0};
    for (size_t b = lobe_first; b < h; ++b) {
        const double mu_o = double(nodes[block_col(h, block, b)]);
        ev.begin(mu_i, mu_o);
        for (size_t j : {size_t(0), nmax}) {
            double v[3];
            ev.eval(grid.cos[j], grid.sin[j], v);
            for (int c = 0; c < 3; ++c)
                lobe[c] = std::max(lobe[c], std::fabs(v[c]) / std::fabs(mu_o));
        }
    }
    const int rgb_channels = C == 1 ? 1 : 3;
    std::vector<double> f(3 * (nmax + 1));
    std::vector<double> zr(nmax), zi(nmax);
    std::vector<double> A(3 * (nmax + 1));
    out.md.assign(h, 0);
    out.coeffs.clear();
    const double resolve = 0.1 * tolerance;
    size_t start = 16;
    for (size_t b = first; b < h; ++b) {
        const double mu_o = double(nodes[block_col(h, block, b)]);
        ev.begin(mu_i, mu_o);
        double peak[3] = {0.0, 0.0, 0.0}, ref[3];
        auto sample = [&](size_t j) {
            double v[3];
            ev.eval(grid.cos[j], grid.sin[j], v);
            for (int c = 0; c < 3; ++c) {
                f[size_t(c) * (nmax + 1) + j] = v[c];
                peak[c] = std::max(peak[c], std::fabs(v[c]));
            }
        };
        // From a quarter of the previous pair's grid (neighbours are alike).
        size_t N = start;
        for (size_t j = 0; j <= nmax; j += nmax / N)
            sample(j);
        for (;;) {
            bool resolved = true;
            for (int c = 0; c < rgb_channels; ++c) {
                double *Ac = A.data() + size_t(c) * (nmax + 1);
                grid.cosine_coefficients(f.data() + size_t(c) * (nmax + 1), N, zr.data(), zi.data(),
                                         Ac);
                ref[c] = std::max(peak[c], floor * std::fabs(mu_o) * lobe[c]);
                double tail = 0.0;
                for (size_t m = N / 2; m <= N; ++m)
                    tail += std::fabs(Ac[m]);
                resolved = resolved && tail <= resolve * ref[c];
            }
            if (resolved || N >= nmax)
                break;
            const size_t st = nmax / (2 * N);
            for (size_t j = st; j <= nmax; j += 2 * st)
                sample(j);
            N *= 2;
        }
        start = std::max<size_t>(16, N / 4);
        // The shortest series whose dropped terms stay within the tolerance
        // of the reference, in every channel (truncate.hpp's bound).
        int keep = 0;
        const int avail = int(std::min<size_t>(size_t(cap), N + 1));
        for (int c = 0; c < rgb_channels; ++c) {
            const double *Ac = A.data() + size_t(c) * (nmax + 1);
            double dropped = 0.0;
            int k = avail;
            while (k > 0 && dropped + std::fabs(Ac[k - 1]) <= tolerance * ref[c])
                dropped += std::fabs(Ac[--k]);
            keep = std::max(keep, k);
        }
        out.md[b] = uint16_t(keep);
        if (C == 1) {
            for (int m = 0; m < keep; ++m)
                out.coeffs.push_back(float(A[size_t(m)]));
        } else {
            const double *R = A.data(), *G = R + nmax + 1, *B = G + nmax + 1;
            for (int m = 0; m < keep; ++m)
                out.coeffs.push_back(float(luminance(R[m], G[m], B[m])));
            for (int m = 0; m < keep; ++m)
                out.coeffs.push_back(float(R[m]));
            for (int m = 0; m < keep; ++m)
                out.coeffs.push_back(float(B[m]));
        }
    }
}

template <class Model>
inline ModelPair<Model> pair_evaluator(const Model &m) {
    return ModelPair<Model>(m);
}
inline DielectricPair pair_evaluator(const analytic::Dielectric &m) { return DielectricPair(m); }
inline ConductorPair pair_evaluator(const analytic::Conductor &m) {
    if (!m.isotropic() || m.two_sided)
        FBSDF_THROW Error("project_on_quadrature: expected an isotropic one-sided conductor");
    return ConductorPair(m);
}

}  // namespace detail

// What project_on_quadrature computes: the blocks (bit k: block k of
// block_row / block_col), channels 1 (Y) or 3 (Y, R, B), the order cap, the
// truncation tolerance relative to each pair's reference (its peak, at least
// `floor` of its lobe's, as pair_references).
struct QuadratureProjection {
    unsigned blocks = 15;
    int channels = 1;
    int max_orders = 256;
    double tolerance = 1e-4;
    double floor = kReferenceFloor;
    // Reflection pairs from their reciprocal twins, A(b, a) = A(a, b) x_a / x_b
    // (f(wi, wo) = f(wo, wi)), and light from below transmitted (block 3)
    // from block 1: A_Tb(b, a) = A_Tt(a, b) x_a / (x_b eta^2) (Walter's
    // f(wi, wo) / n_o^2 = f(wo, wi) / n_i^2, eta = model.table_eta()). For
    // models whose eval is f |wo.z| and obeys both.
    bool reciprocal = false;
    // With the quadrature's extra directions: the pairs that have one on
    // the side above (light arriving or leaving there: blocks Rt, Tt's rows,
    // Tb's columns) and below (Rb, Tt's columns, Tb's rows).
    bool extra_above = true, extra_below = true;
};

// Every pair of the blocks asked for, on stack_nodes(q); the other pairs are
// empty. Rows run on `threads` threads.
template <class Model>
inline TableData project_on_quadrature(const Model &model, const Quadrature &q,
                                       const QuadratureProjection &opt, int threads) {
    if (opt.channels != 1 && opt.channels != 3)
        FBSDF_THROW Error("project_on_quadrature: channels: expected 1 or 3");
    if (opt.max_orders < 1 || opt.max_orders > kMaxOrderD)
        FBSDF_THROW Error("project_on_quadrature: max orders: expected 1 .. " +
                          std::to_string(kMaxOrderD));
    const std::vector<double> x = hemisphere_directions(q);
    const size_t h = x.size(), ne = q.extra.size();
    TableData data;
    data.nodes = stack_nodes(q);
    data.channels = opt.channels;
    data.eta = float(model.table_eta());
    data.alpha[0] = float(model.roughness()[0]);
    data.alpha[1] = float(model.roughness()[1]);
    const size_t nt = data.nodes.size();
    data.pairs.resize(nt * nt);
    const bool recip = opt.reciprocal;
    // The first direction of a block's rows and columns: 0 where that side
    // has its extra directions, else the first node.
    auto row_first = [&](int bl) { return (bl < 2 ? opt.extra_above : opt.extra_below) ? 0 : ne; };
    auto col_first = [&](int bl) {
        return (bl == 0 || bl == 3 ? opt.extra_above : opt.extra_below) ? 0 : ne;
    };
    std::vector<int> jobs;  // block * h + a
    for (int bl = 0; bl < 4; ++bl)
        if ((opt.blocks & (1u << bl)) && !(recip && bl == 3 && (opt.blocks & 2u)))
            for (size_t a = row_first(bl); a < h; ++a)
                jobs.push_back(bl * int(h) + int(a));
    // The finest grid as project's largest: next_pow2(2 cap + 2) / 2 > cap
    // intervals on [0, pi], so that the orders kept are not aliased by those
    // just above the cap.
    const detail::AzimuthGrid grid(
        std::max<size_t>(16, next_pow2(size_t(2 * opt.max_orders + 2)) / 2));
    std::vector<detail::ProjectedRow> rows(jobs.size());
    const auto ev = detail::pair_evaluator(model);
    detail::parallel_for(int(jobs.size()), threads, [&](int k, int) {
        const int bl = jobs[size_t(k)] / int(h);
        const size_t a = size_t(jobs[size_t(k)] % int(h));
        const size_t cf = col_first(bl);
        const size_t first = std::max(cf, recip && (bl == 0 || bl == 2) ? a : size_t(0));
        detail::project_row(ev, data.nodes, h, bl, a, first, opt.channels, opt.max_orders,
                            opt.tolerance, opt.floor, grid, rows[size_t(k)], cf);
    });
    size_t total = 0;
    for (const detail::ProjectedRow &r : rows)
        total += r.coeffs.size();
    if (2 * total > UINT32_MAX)
        FBSDF_THROW Error("project_on_quadrature: the table exceeds 2^32 coefficients");
    data.coeffs.reserve(recip ? 2 * total : total);
    const size_t C = size_t(opt.channels);
    const double eta2 = double(model.table_eta()) * double(model.table_eta());
    auto put = [&](size_t i, size_t o, const float *c, size_t md, double scale) {
        TableData::Pair &p = data.pairs[i * nt + o];
        p.offset = uint32_t(data.coeffs.size());
        p.ms = 1;
        p.md = uint16_t(md);
        for (size_t k = 0; k < md * C; ++k)
            data.coeffs.push_back(float(double(c[k]) * scale));
    };
    for (size_t k = 0; k < jobs.size(); ++k) {
        const int bl = jobs[k] / int(h);
        const size_t a = size_t(jobs[k] % int(h));
        const detail::ProjectedRow &r = rows[k];
        size_t at = 0;
        for (size_t b = 0; b < h; ++b) {
            const size_t md = r.md[b];
            if (md == 0)
                continue;
            const float *c = r.coeffs.data() + at;
            at += md * C;
            put(block_row(h, bl, a), block_col(h, bl, b), c, md, 1.0);
            const double xr = x[a] / x[b];
            if (recip && (bl == 0 || bl == 2) && b != a)
                put(block_row(h, bl, b), block_col(h, bl, a), c, md, xr);
            if (recip && bl == 1 && (opt.blocks & 8u))
                put(block_row(h, 3, b), block_col(h, 3, a), c, md, xr / eta2);
        }
    }
    return data;
}

}  // namespace fbsdf
