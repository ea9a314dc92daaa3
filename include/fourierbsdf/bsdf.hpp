#pragma once

// The BSDF queries a renderer calls: eval, pdf, eval_pdf, sample
// (DESIGN.md sections 2-4, conventions in docs/api.md).
//
// BSDF<T> is a light view of a Table (which must outlive it); T is the
// floating-point type of the queries (float or double). Every query is const,
// thread-safe, allocates nothing, calls no virtual function and no trig
// function per coefficient. Stack use per call stays below ~16 KiB for eval /
// pdf and ~2 * (kMaxOrderD + kMaxOrderS) * sizeof(T) more for sample.
//
// Radiance across an interface: eval() returns the table's own value
// f * |wo.z|. For transmission, radiance flowing from the side of wo to the
// side of wi (a path traced from the camera, wi pointing back along the path)
// changes by (eta_wi_side / eta_wo_side)^2; multiply by radiance_scale(wi, wo)
// when the table stores the plain BSDF (importance transport needs no factor).

#include <algorithm>
#include <cmath>
#include <limits>

#include "directions.hpp"
#include "fourier.hpp"
#include "spline.hpp"
#include "table.hpp"

namespace fbsdf {

// Per channel value: R, G, B (a one-channel table repeats its value).
template <typename T>
struct Spectrum {
    T v[3] = {T(0), T(0), T(0)};
    T &operator[](int c) noexcept { return v[c]; }
    const T &operator[](int c) const noexcept { return v[c]; }
    bool is_black() const noexcept { return v[0] == T(0) && v[1] == T(0) && v[2] == T(0); }
};

template <typename T>
struct EvalPdf {
    Spectrum<T> value;  // f * |wo.z|
    T pdf = T(0);       // per unit solid angle
};

template <typename T, typename V>
struct BSDFSample {
    V wo{};                  // unit vector, pointing away from the surface
    T pdf = T(0);            // per unit solid angle, equal to pdf(wi, wo)
    Spectrum<T> weight;      // eval(wi, wo) / pdf
    bool valid = false;      // false: no direction (zero table, bad input)
    bool reflection = false; // wo on the side of wi
};

namespace detail {
// One of the (up to) 16 neighbouring coefficient arrays blended by the
// Catmull-Rom weights.
template <typename T>
struct PairRef {
    const float *p;  // channel 0, row s = -K, column 0
    int K, md, stride;
    T w;
};
constexpr int kChunk = 256;  // orders in phi_d processed per block
}  // namespace detail

template <typename T>
class BSDF {
public:
    explicit BSDF(const Table &table) noexcept : t_(&table) {}
    const Table &table() const noexcept { return *t_; }
    int channels() const noexcept { return t_->channels(); }

    template <typename V>
    Spectrum<T> eval(const V &wi, const V &wo) const noexcept {
        TableAngles<T> a = to_table<T>(wi, wo);
        return a.valid ? eval_table(a.mu_i, a.phi_i, a.mu_o, a.phi_o) : Spectrum<T>();
    }
    template <typename V>
    T pdf(const V &wi, const V &wo) const noexcept {
        TableAngles<T> a = to_table<T>(wi, wo);
        return a.valid ? pdf_table(a.mu_i, a.phi_i, a.mu_o, a.phi_o) : T(0);
    }
    template <typename V>
    EvalPdf<T> eval_pdf(const V &wi, const V &wo) const noexcept {
        TableAngles<T> a = to_table<T>(wi, wo);
        return a.valid ? eval_pdf_table(a.mu_i, a.phi_i, a.mu_o, a.phi_o) : EvalPdf<T>();
    }

    // Two-step sampling of f * |wo.z| (DESIGN.md section 3): u1 picks the
    // zenith cosine, u2 the azimuth; both in [0, 1).
    template <typename V>
    BSDFSample<T, V> sample(const V &wi, T u1, T u2) const noexcept;

    // Angle-level API in the API convention: mu = z and phi = atan2(y, x) of
    // each direction (wo pointing away from the surface).
    Spectrum<T> eval_angles(T mu_i, T phi_i, T mu_o, T phi_o) const noexcept {
        return eval_table(mu_i, phi_i, -mu_o, phi_o + T(kPi));
    }
    T pdf_angles(T mu_i, T phi_i, T mu_o, T phi_o) const noexcept {
        return pdf_table(mu_i, phi_i, -mu_o, phi_o + T(kPi));
    }

    // See the header comment: 1 for reflection, 1/eta^2 when wi is outside
    // (z > 0) and wo inside, eta^2 the other way round.
    template <typename V>
    T radiance_scale(const V &wi, const V &wo) const noexcept {
        T zi = T(wi.z), zo = T(wo.z);
        if (!(zi * zo < T(0)))
            return T(1);
        T eta = T(t_->eta());
        return zi > T(0) ? T(1) / (eta * eta) : eta * eta;
    }

    // Table-convention queries (docs/api.md): mu_o, phi_o of -wo.
    Spectrum<T> eval_table(T mu_i, T phi_i, T mu_o, T phi_o) const noexcept {
        detail::PairRef<T> pr[16];
        int K, md, np = collect(mu_i, mu_o, pr, K, md);
        T raw[3] = {T(0), T(0), T(0)};
        if (np)
            series(pr, np, K, md, phi_o + phi_i, phi_o - phi_i, raw);
        return to_rgb(raw);
    }
    T pdf_table(T mu_i, T phi_i, T mu_o, T phi_o) const noexcept {
        detail::PairRef<T> pr[16];
        int K, md, np = collect(mu_i, mu_o, pr, K, md);
        if (!np)
            return T(0);
        T y = T(0);
        series_values<1>(pr, np, K, md, phi_o + phi_i, phi_o - phi_i, &y);
        return density(y, rho(mu_i, phi_i));
    }
    EvalPdf<T> eval_pdf_table(T mu_i, T phi_i, T mu_o, T phi_o) const noexcept {
        EvalPdf<T> r;
        detail::PairRef<T> pr[16];
        int K, md, np = collect(mu_i, mu_o, pr, K, md);
        if (!np)
            return r;
        T raw[3] = {T(0), T(0), T(0)};
        series(pr, np, K, md, phi_o + phi_i, phi_o - phi_i, raw);
        r.value = to_rgb(raw);
        r.pdf = density(raw[0], rho(mu_i, phi_i));
        return r;
    }

    // Normalisation rho(mu_i, phi_i) = integral of F over the outgoing
    // sphere = 2 pi sum_j cos(2 j phi_i) CDF_j(mu_i, last node) (section 4).
    T rho(T mu_i, T phi_i) const noexcept {
        int off;
        T w[4];
        if (!catmull_rom_weights(t_->nodes(), t_->node_count(), mu_i, off, w))
            return T(0);
        T c2[kMaxOrderS + 1];
        const int nm = marginal_cosines(phi_i, c2);
        return T(kTwoPi) * blend_cdf(off, w, t_->node_count() - 1, c2, nm);
    }

private:
    static T density(T y, T rho) noexcept {
        T p = rho > T(0) && y > T(0) ? y / rho : T(0);
        return std::isfinite(p) ? p : T(0);
    }

    // Luminance rule of ../shared/data/README.md: Y <= 0 gives black,
    // otherwise G = 1.39829 Y - 0.100913 B - 0.297375 R and negative channels
    // are clamped to zero.
    Spectrum<T> to_rgb(const T raw[3]) const noexcept {
        Spectrum<T> s;
        const T y = raw[0];
        if (!(y > T(0)) || !std::isfinite(y))
            return s;
        if (t_->channels() == 1) {
            s.v[0] = s.v[1] = s.v[2] = y;
            return s;
        }
        const T r = raw[1], b = raw[2];
        const T g = T(1.39829) * y - T(0.100913) * b - T(0.297375) * r;
        s.v[0] = r > T(0) && std::isfinite(r) ? r : T(0);
        s.v[1] = g > T(0) && std::isfinite(g) ? g : T(0);
        s.v[2] = b > T(0) && std::isfinite(b) ? b : T(0);
        return s;
    }

    // The non-zero weights and non-empty pairs around (mu_i, mu_o).
    int collect(T mu_i, T mu_o, detail::PairRef<T> *out, int &K, int &md) const noexcept {
        K = md = 0;
        const int n = t_->node_count();
        int oi, oo;
        T wi[4], wo[4];
        if (!catmull_rom_weights(t_->nodes(), n, mu_i, oi, wi) ||
            !catmull_rom_weights(t_->nodes(), n, mu_o, oo, wo))
            return 0;
        int np = 0;
        for (int a = 0; a < 4; ++a) {
            const int i = oi + a;
            if (wi[a] == T(0) || i < 0 || i >= n)
                continue;
            for (int b = 0; b < 4; ++b) {
                const int o = oo + b;
                const T w = wi[a] * wo[b];
                if (w == T(0) || o < 0 || o >= n)
                    continue;
                const TableData::Pair &p = t_->pair(i, o);
                if (p.ms == 0)
                    continue;
                out[np++] = {t_->coeffs(p), int(p.ms / 2), int(p.md), int(p.ms * p.md), w};
                K = std::max(K, int(p.ms / 2));
                md = std::max(md, int(p.md));
            }
        }
        return np;
    }

    void series(const detail::PairRef<T> *pr, int np, int K, int md, T phi_s, T phi_d,
                T *raw) const noexcept {
        if (t_->channels() == 3)
            series_values<3>(pr, np, K, md, phi_s, phi_d, raw);
        else
            series_values<1>(pr, np, K, md, phi_s, phi_d, raw);
    }

    // cos(s x), sin(s x) for s = 0..K by rotation.
    static void multiples(T x, int K, T *c, T *s) noexcept {
        double cx = std::cos(double(x)), sx = std::sin(double(x)), ck = 1.0, sk = 0.0;
        for (int k = 0; k <= K; ++k) {
            c[k] = T(ck);
            s[k] = T(sk);
            double cn = ck * cx - sk * sx;
            sk = sk * cx + ck * sx;
            ck = cn;
        }
    }

    // Blend the neighbouring arrays and evaluate the first C channels of
    // F = sum_s sum_d A[s,d] cos(s phi_s + d phi_d)
    //   = sum_s [cos(s phi_s) sum_d A cos(d phi_d) - sin(s phi_s) sum_d A sin(d phi_d)].
    // Blocks of kChunk orders keep the buffers on the stack; within a block
    // the 16-array blend is an axpy and the series a dot product, both of
    // which vectorize.
    template <int C>
    void series_values(const detail::PairRef<T> *pr, int np, int K, int md, T phi_s, T phi_d,
                       T *out) const noexcept {
        using detail::kChunk;
        alignas(64) T acc[C][kChunk];
        alignas(64) T cd[kChunk], sd[kChunk];
        T cs[kMaxOrderS + 1], ss[kMaxOrderS + 1];
        for (int c = 0; c < C; ++c)
            out[c] = T(0);
        if (K > 0)
            multiples(phi_s, K, cs, ss);
        for (int d0 = 0; d0 < md; d0 += kChunk) {
            const int len = std::min(kChunk, md - d0), len8 = (len + 7) & ~7;
            trig_table(double(phi_d), d0, len8, cd, sd);
            for (int s = -K; s <= K; ++s) {
                for (int c = 0; c < C; ++c)
                    std::fill(acc[c], acc[c] + len8, T(0));
                bool any = false;
                for (int k = 0; k < np; ++k) {
                    const detail::PairRef<T> &p = pr[k];
                    if (p.K < (s < 0 ? -s : s) || p.md <= d0)
                        continue;
                    const int m = std::min(p.md - d0, len);
                    const float *row = p.p + (s + p.K) * p.md + d0;
                    for (int c = 0; c < C; ++c)
                        axpy(acc[c], row + c * p.stride, p.w, m);
                    any = true;
                }
                if (!any)
                    continue;
                if (K == 0) {
                    for (int c = 0; c < C; ++c)
                        out[c] += dot(acc[c], cd, len8);
                } else {
                    const T cos_s = cs[s < 0 ? -s : s], sin_s = s < 0 ? -ss[-s] : ss[s];
                    for (int c = 0; c < C; ++c)
                        out[c] += cos_s * dot(acc[c], cd, len8) - sin_s * dot(acc[c], sd, len8);
                }
            }
        }
    }

    // The luminance series along phi_d at fixed phi_i (DESIGN.md section 3,
    // step 2): cos(s phi_s + d phi_d) = cos(2 s phi_i + q phi_d), q = s + d,
    // so h(phi_d) = sum_{q>=0} Re(c_q e^{i q phi_d}) with
    // c_q += A e^{i 2 s phi_i} (q >= 0) or c_{-q} += A e^{-i 2 s phi_i} (q < 0).
    // Returns the number of coefficients (zero padded to a multiple of 8).
    int azimuth_series(const detail::PairRef<T> *pr, int np, int K, int md, T phi_i, T *re,
                       T *im) const noexcept {
        const int nq = K + md, nq8 = (nq + 7) & ~7;
        std::fill(re, re + nq8, T(0));
        std::fill(im, im + nq8, T(0));
        if (K == 0) {
            for (int k = 0; k < np; ++k)
                axpy(re, pr[k].p, pr[k].w, pr[k].md);
            return nq8;
        }
        T c2[kMaxOrderS + 1], s2[kMaxOrderS + 1];
        multiples(T(2) * phi_i, K, c2, s2);
        alignas(64) T acc[detail::kChunk];
        for (int d0 = 0; d0 < md; d0 += detail::kChunk) {
            const int len = std::min(detail::kChunk, md - d0);
            for (int s = -K; s <= K; ++s) {
                std::fill(acc, acc + len, T(0));
                bool any = false;
                for (int k = 0; k < np; ++k) {
                    const detail::PairRef<T> &p = pr[k];
                    if (p.K < (s < 0 ? -s : s) || p.md <= d0)
                        continue;
                    axpy(acc, p.p + (s + p.K) * p.md + d0, p.w, std::min(p.md - d0, len));
                    any = true;
                }
                if (!any)
                    continue;
                const T ca = c2[s < 0 ? -s : s], sa = s < 0 ? -s2[-s] : s2[s];
                int j = 0;
                // q = s + d0 + j < 0 only for the first -(s + d0) columns.
                for (; j < len && s + d0 + j < 0; ++j) {
                    re[-(s + d0 + j)] += acc[j] * ca;
                    im[-(s + d0 + j)] -= acc[j] * sa;
                }
                T *rq = re + (s + d0), *iq = im + (s + d0);
                for (; j < len; ++j) {
                    rq[j] += acc[j] * ca;
                    iq[j] += acc[j] * sa;
                }
            }
        }
        return nq8;
    }

    // cos(2 j phi_i), j = 0..K: the marginal is a cosine series in 2 phi_i.
    int marginal_cosines(T phi_i, T *c2) const noexcept {
        const int nm = t_->marginal_orders();
        if (nm == 1) {
            c2[0] = T(1);
            return 1;
        }
        T s2[kMaxOrderS + 1];
        multiples(T(2) * phi_i, nm - 1, c2, s2);
        return nm;
    }
    T blend_cdf(int off, const T *w, int o, const T *c2, int nm) const noexcept {
        T sum = T(0);
        for (int k = 0; k < 4; ++k) {
            const int i = off + k;
            if (w[k] == T(0) || i < 0 || i >= t_->node_count())
                continue;
            const double *c = t_->cdf(i, o);
            T v = T(0);
            for (int j = 0; j < nm; ++j)
                v += T(c[j]) * c2[j];
            sum += w[k] * v;
        }
        return sum;
    }
    T blend_marginal(int off, const T *w, int o, const T *c2, int nm) const noexcept {
        T sum = T(0);
        for (int k = 0; k < 4; ++k) {
            const int i = off + k;
            if (w[k] == T(0) || i < 0 || i >= t_->node_count())
                continue;
            const float *m = t_->marginal(i, o);
            T v = T(0);
            for (int j = 0; j < nm; ++j)
                v += T(m[j]) * c2[j];
            sum += w[k] * v;
        }
        return sum;
    }

    const Table *t_;
};

template <typename T>
template <typename V>
BSDFSample<T, V> BSDF<T>::sample(const V &wi, T u1, T u2) const noexcept {
    BSDFSample<T, V> r;
    const T x = T(wi.x), y = T(wi.y), z = T(wi.z);
    const T len = std::sqrt(x * x + y * y + z * z);
    if (!(len > T(0) && len <= std::numeric_limits<T>::max()) || !(u1 == u1) || !(u2 == u2))
        return r;
    const T mu_i = std::fmin(T(1), std::fmax(T(-1), z / len));
    const T phi_i = azimuth(y, x);
    const int n = t_->node_count();
    const float *nodes = t_->nodes();
    const T one_minus = T(1) - std::numeric_limits<T>::epsilon();
    u1 = std::fmin(std::fmax(u1, T(0)), one_minus);
    u2 = std::fmin(std::fmax(u2, T(0)), one_minus);

    // Zenith: invert the CDF of the spline through the marginal g at the
    // mu_o nodes (blended over mu_i, evaluated at phi_i).
    int off;
    T w[4];
    if (!catmull_rom_weights(nodes, n, mu_i, off, w))
        return r;
    T c2[kMaxOrderS + 1];
    const int nm = marginal_cosines(phi_i, c2);
    const T total = blend_cdf(off, w, n - 1, c2, nm);
    if (!(total > T(0)) || !std::isfinite(total))
        return r;
    const T target = u1 * total;
    // Invariant cdf(lo) <= target < cdf(hi): holds without monotonicity,
    // so the segment found always carries the target.
    int lo = 0, hi = n - 1;
    while (hi - lo > 1) {
        const int mid = (lo + hi) >> 1;
        if (blend_cdf(off, w, mid, c2, nm) > target)
            hi = mid;
        else
            lo = mid;
    }
    const T x0 = T(nodes[lo]), width = T(nodes[lo + 1]) - x0;
    auto g = [&](int o) { return blend_marginal(off, w, o, c2, nm); };
    const T f0 = g(lo), f1 = g(lo + 1);
    T d0, d1;
    catmull_rom_derivatives<T>(nodes, n, lo, g, f0, f1, d0, d1);
    T dens;
    const T tt = width > T(0)
                     ? invert_hermite_integral(f0, f1, d0, d1,
                                               (target - blend_cdf(off, w, lo, c2, nm)) / width, dens)
                     : T(0);
    const T mu_o = std::fmin(T(1), std::fmax(T(-1), x0 + tt * width));

    // Azimuth: the luminance series in phi_d at (mu_i, mu_o, phi_i).
    detail::PairRef<T> pr[16];
    int K, md;
    const int np = collect(mu_i, mu_o, pr, K, md);
    if (!np)
        return r;
    alignas(64) T re[kMaxOrderD + kMaxOrderS + 8], im[kMaxOrderD + kMaxOrderS + 8];
    const int nq8 = azimuth_series(pr, np, K, md, phi_i, re, im);
    if (!(re[0] > T(0)))
        return r;
    T h;
    const T phi_d = sample_complex_series(re, im, t_->reciprocals<T>(), nq8, u2, h);
    T phi_o = phi_i + phi_d;
    if (phi_o >= T(kTwoPi))
        phi_o -= T(kTwoPi);

    T raw[3] = {h, T(0), T(0)};
    if (t_->channels() == 3)
        series_values<3>(pr, np, K, md, phi_o + phi_i, phi_d, raw);
    const T p = density(raw[0], T(kTwoPi) * total);
    if (!(p > T(0)))
        return r;
    const Spectrum<T> value = to_rgb(raw);
    r.wo = from_table_outgoing<V>(mu_o, phi_o);
    r.pdf = p;
    for (int c = 0; c < 3; ++c) {
        r.weight.v[c] = value.v[c] / p;
        if (!std::isfinite(r.weight.v[c]))
            return BSDFSample<T, V>();  // value / pdf overflows T: no usable sample
    }
    r.valid = true;
    r.reflection = mu_i * mu_o < T(0);
    return r;
}

}  // namespace fbsdf
