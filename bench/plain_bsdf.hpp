#pragma once

// A deliberately plain reference implementation of eval / pdf / eval_pdf /
// sample, for the benchmark only: it shows what the library's design buys.
// It follows docs/representation.md sections 2-4 the straightforward way: a linear search
// over the nodes, all 4 x 4 neighbouring arrays blended whatever their weight,
// a scratch buffer sized for the longest series cleared on every call, every
// series evaluated to the table's maximal order with one cos (or sin) call per
// term. It reads the same TableData as the library and builds its own
// marginal / CDF tables, so comparing the two also cross-checks the library.

#include <cmath>
#include <vector>

#include <fourierbsdf/table.hpp>

namespace bench {

constexpr double kPlainPi = 3.14159265358979323846;

template <typename T>
struct PlainSpectrum {
    T v[3] = {T(0), T(0), T(0)};
};

template <typename T, typename V>
struct PlainSample {
    V wo{};
    T pdf = T(0);
    PlainSpectrum<T> weight;
    bool valid = false;
};

template <typename T>
class PlainBSDF {
public:
    PlainBSDF(const PlainBSDF &) = delete;  // d_ refers to own_
    PlainBSDF &operator=(const PlainBSDF &) = delete;
    // (A copy of the table's arrays, with the pair entries dense and an f16
    // table's coefficients widened.)
    explicit PlainBSDF(const fbsdf::Table &table)
        : own_(table.float_data()), d_(own_), n_(table.node_count()) {
        for (const auto &p : d_.pairs) {
            kmax_ = std::max(kmax_, int(p.ms / 2));
            mdmax_ = std::max(mdmax_, int(p.md));
        }
        nm_ = kmax_ + 1;
        // Marginal coefficient j (integral over phi_d / 2 pi keeps s + d = 0,
        // i.e. A[-j, j], a cosine series in 2 phi_i) and its cumulative
        // integral along mu_o (integral of each Hermite segment:
        // ((f0 + f1) / 2 + (d0 - d1) / 12) * width).
        marg_.assign(size_t(n_) * n_ * nm_, 0.0);
        cdf_.assign(size_t(n_) * n_ * nm_, 0.0);
        for (int i = 0; i < n_; ++i)
            for (int o = 0; o < n_; ++o) {
                const auto &p = d_.pairs[size_t(i) * n_ + o];
                int K = int(p.ms / 2);
                for (int j = 0; j <= K && j < int(p.md); ++j)
                    marg_[idx(i, o, j)] = d_.coeffs[p.offset + size_t(K - j) * p.md + j];
            }
        const float *x = d_.nodes.data();
        for (int i = 0; i < n_; ++i)
            for (int j = 0; j < nm_; ++j) {
                auto f = [&](int o) { return marg_[idx(i, o, j)]; };
                for (int o = 0; o + 1 < n_; ++o) {
                    double w = double(x[o + 1]) - double(x[o]), add = 0.0;
                    if (w > 0.0) {
                        double d0, d1;
                        derivatives(o, f, d0, d1);
                        add = ((f(o) + f(o + 1)) * 0.5 + (d0 - d1) / 12.0) * w;
                    }
                    cdf_[idx(i, o + 1, j)] = cdf_[idx(i, o, j)] + add;
                }
            }
    }

    template <typename V>
    PlainSpectrum<T> eval(const V &wi, const V &wo) const {
        return query(wi, wo, d_.channels, nullptr);
    }
    template <typename V>
    T pdf(const V &wi, const V &wo) const {
        T p = T(0);
        query(wi, wo, 1, &p);
        return p;
    }
    template <typename V>
    PlainSpectrum<T> eval_pdf(const V &wi, const V &wo, T &pdf_out) const {
        pdf_out = T(0);
        return query(wi, wo, d_.channels, &pdf_out);
    }

    template <typename V>
    PlainSample<T, V> sample(const V &wi, T u1, T u2) const {
        PlainSample<T, V> r;
        T len = std::sqrt(T(wi.x) * T(wi.x) + T(wi.y) * T(wi.y) + T(wi.z) * T(wi.z));
        if (!(len > T(0)))
            return r;
        const T mi = std::fmin(T(1), std::fmax(T(-1), T(wi.z) / len));
        T pi = std::atan2(T(wi.y), T(wi.x));
        if (pi < T(0))
            pi += T(2 * kPlainPi);
        int off;
        T w[4];
        if (!weights(mi, off, w))
            return r;
        // Zenith: marginal g and its CDF at every mu_o node, then a linear
        // scan for the segment holding u1 * total.
        std::vector<T> &g = scratch(0, size_t(n_)), &G = scratch(1, size_t(n_));
        for (int o = 0; o < n_; ++o) {
            g[o] = G[o] = T(0);
            for (int a = 0; a < 4; ++a) {
                int i = off + a;
                if (i < 0 || i >= n_)
                    continue;
                for (int j = 0; j < nm_; ++j) {
                    T c = std::cos(T(2 * j) * pi);
                    g[o] += w[a] * T(marg_[idx(i, o, j)]) * c;
                    G[o] += w[a] * T(cdf_[idx(i, o, j)]) * c;
                }
            }
        }
        const T total = G[n_ - 1];
        if (!(total > T(0)))
            return r;
        const T target = u1 * total;
        int seg = n_ - 2;
        for (int o = 0; o + 1 < n_; ++o)
            if (G[o + 1] > target) {
                seg = o;
                break;
            }
        const float *x = d_.nodes.data();
        const T x0 = T(x[seg]), width = T(x[seg + 1]) - x0;
        T t = T(0);
        if (width > T(0)) {
            auto gf = [&](int o) { return double(g[o]); };
            double d0, d1;
            derivatives(seg, gf, d0, d1);
            const T f0 = g[seg], f1 = g[seg + 1], D0 = T(d0), D1 = T(d1);
            const T y = (target - G[seg]) / width;
            // Bisection on the integral of the Hermite cubic over [0, t].
            T a = 0, b = 1;
            for (int it = 0; it < (sizeof(T) == 4 ? 24 : 50); ++it) {
                t = T(0.5) * (a + b);
                T I = t * f0 + t * t * (D0 / T(2)) +
                      t * t * t * ((T(-2) * D0 - D1 + T(3) * (f1 - f0)) / T(3)) +
                      t * t * t * t * ((D0 + D1 + T(2) * (f0 - f1)) / T(4));
                if (I < y)
                    a = t;
                else
                    b = t;
            }
        }
        const T mo = std::fmin(T(1), std::fmax(T(-1), x0 + t * width));

        // Azimuth: F(phi_d) = sum A[s,d] cos(2 s phi_i + (s + d) phi_d), its
        // integral from 0 inverted by Newton with bisection fallback.
        const T *buf = blend(mi, mo, 1);
        if (!buf)
            return r;
        auto series = [&](T ph, T &h, T &H) {
            h = H = T(0);
            for (int s = -kmax_; s <= kmax_; ++s)
                for (int dd = 0; dd < mdmax_; ++dd) {
                    T A = buf[size_t(s + kmax_) * mdmax_ + dd];
                    T ph0 = T(2 * s) * pi;
                    int q = s + dd;
                    h += A * std::cos(ph0 + T(q) * ph);
                    if (q == 0)
                        H += A * std::cos(ph0) * ph;
                    else
                        H += A * (std::sin(ph0 + T(q) * ph) - std::sin(ph0)) / T(q);
                }
        };
        T h, H, hh, Htot;
        series(T(2 * kPlainPi), hh, Htot);
        if (!(Htot > T(0)))
            return r;
        const T y = u2 * Htot, tol = (sizeof(T) == 4 ? T(1e-6) : T(1e-11)) * Htot;
        T a = 0, b = T(2 * kPlainPi), ph = u2 * T(2 * kPlainPi);
        for (int it = 0; it < 64; ++it) {
            if (!(ph > a && ph < b))
                ph = T(0.5) * (a + b);
            series(ph, h, H);
            T res = H - y;
            if (std::abs(res) <= tol)
                break;
            if (res < T(0))
                a = ph;
            else
                b = ph;
            ph = h != T(0) ? ph - res / h : T(0.5) * (a + b);
        }
        T po = pi + ph;
        if (po >= T(2 * kPlainPi))
            po -= T(2 * kPlainPi);
        T raw[3];
        if (!blend_and_sum(mi, mo, pi + po, ph, d_.channels, raw))
            return r;
        const T p = density(raw[0], T(2 * kPlainPi) * total);
        if (!(p > T(0)))
            return r;
        PlainSpectrum<T> v = rgb(raw);
        T so = std::sqrt(std::fmax(T(0), T(1) - mo * mo));
        r.wo.x = -so * std::cos(po);
        r.wo.y = -so * std::sin(po);
        r.wo.z = -mo;
        r.pdf = p;
        for (int c = 0; c < 3; ++c)
            r.weight.v[c] = v.v[c] / p;
        r.valid = true;
        return r;
    }

private:
    size_t idx(int i, int o, int j) const { return (size_t(i) * n_ + o) * nm_ + j; }

    template <typename F>
    void derivatives(int k, const F &f, double &d0, double &d1) const {
        const float *x = d_.nodes.data();
        double w = double(x[k + 1]) - double(x[k]);
        d0 = k > 0 ? w * (f(k + 1) - f(k - 1)) / (double(x[k + 1]) - double(x[k - 1]))
                   : f(k + 1) - f(k);
        d1 = k + 2 < n_ ? w * (f(k + 2) - f(k)) / (double(x[k + 2]) - double(x[k]))
                        : f(k + 1) - f(k);
    }

    // Catmull-Rom weights of nodes off .. off+3, found by a linear scan.
    bool weights(T v, int &off, T w[4]) const {
        const float *x = d_.nodes.data();
        if (!(v >= T(x[0]) && v <= T(x[n_ - 1])))
            return false;
        int k = 0;
        for (int j = 0; j < n_; ++j)
            if (T(x[j]) <= v)
                k = j;
        k = std::min(k, n_ - 2);
        T x0 = T(x[k]), x1 = T(x[k + 1]), width = x1 - x0;
        T t = width > T(0) ? (v - x0) / width : T(0);
        T h00 = 2 * t * t * t - 3 * t * t + 1, h01 = -2 * t * t * t + 3 * t * t;
        T h10 = t * t * t - 2 * t * t + t, h11 = t * t * t - t * t;
        off = k - 1;
        w[0] = 0;
        w[1] = h00;
        w[2] = h01;
        w[3] = 0;
        if (k > 0) {
            T s = width / (x1 - T(x[k - 1]));
            w[0] -= h10 * s;
            w[2] += h10 * s;
        } else {
            w[1] -= h10;
            w[2] += h10;
        }
        if (k + 2 < n_) {
            T s = width / (T(x[k + 2]) - x0);
            w[1] -= h11 * s;
            w[3] += h11 * s;
        } else {
            w[1] -= h11;
            w[2] += h11;
        }
        return true;
    }

    // The first `channels` channels at (wi, wo); the pdf too when asked.
    template <typename V>
    PlainSpectrum<T> query(const V &wi, const V &wo, int channels, T *pdf_out) const {
        T mi, pi, mo, po, raw[3];
        if (!angles(wi, wo, mi, pi, mo, po) ||
            !blend_and_sum(mi, mo, pi + po, po - pi, channels, raw))
            return {};
        if (pdf_out)
            *pdf_out = density(raw[0], rho(mi, pi));
        return rgb(raw);
    }

    template <typename V>
    static bool angles(const V &wi, const V &wo, T &mi, T &pi, T &mo, T &po) {
        T li = std::sqrt(T(wi.x) * T(wi.x) + T(wi.y) * T(wi.y) + T(wi.z) * T(wi.z));
        T lo = std::sqrt(T(wo.x) * T(wo.x) + T(wo.y) * T(wo.y) + T(wo.z) * T(wo.z));
        if (!(li > T(0) && lo > T(0)))
            return false;
        mi = std::fmin(T(1), std::fmax(T(-1), T(wi.z) / li));
        mo = std::fmin(T(1), std::fmax(T(-1), -T(wo.z) / lo));
        pi = std::atan2(T(wi.y), T(wi.x));
        po = std::atan2(-T(wo.y), -T(wo.x));
        if (pi < T(0))
            pi += T(2 * kPlainPi);
        if (po < T(0))
            po += T(2 * kPlainPi);
        return true;
    }

    // One scratch vector per thread and slot, sized on first use.
    static std::vector<T> &scratch(int slot, size_t size) {
        thread_local std::vector<T> v[3];
        if (v[slot].size() < size)
            v[slot].resize(size);
        return v[slot];
    }

    // The 4 x 4 neighbouring arrays blended into a [c][s + kmax][d] buffer
    // of the table's maximal size (first `channels` channels).
    const T *blend(T mi, T mo, int channels) const {
        const size_t size = size_t(channels) * (2 * kmax_ + 1) * mdmax_;
        std::vector<T> &buf = scratch(2, size);
        int oi, oo;
        T wi[4], wo[4];
        if (!weights(mi, oi, wi) || !weights(mo, oo, wo))
            return nullptr;
        std::fill(buf.begin(), buf.begin() + size, T(0));
        const size_t plane = size_t(2 * kmax_ + 1) * mdmax_;
        for (int a = 0; a < 4; ++a)
            for (int b = 0; b < 4; ++b) {
                int i = oi + a, o = oo + b;
                if (i < 0 || i >= n_ || o < 0 || o >= n_)
                    continue;
                const auto &p = d_.pairs[size_t(i) * n_ + o];
                const T w = wi[a] * wo[b];
                const int K = int(p.ms / 2);
                for (int c = 0; c < channels; ++c)
                    for (int s = -K; s <= K; ++s)
                        for (int d = 0; d < int(p.md); ++d)
                            buf[c * plane + size_t(s + kmax_) * mdmax_ + d] +=
                                w * T(d_.coeffs[p.offset + (size_t(c) * p.ms + (s + K)) * p.md + d]);
            }
        return buf.data();
    }

    bool blend_and_sum(T mi, T mo, T phs, T phd, int channels, T raw[3]) const {
        raw[0] = raw[1] = raw[2] = T(0);
        const T *buf = blend(mi, mo, channels);
        if (!buf)
            return false;
        const size_t plane = size_t(2 * kmax_ + 1) * mdmax_;
        for (int s = -kmax_; s <= kmax_; ++s)
            for (int d = 0; d < mdmax_; ++d) {
                T c = std::cos(T(s) * phs + T(d) * phd);
                for (int ch = 0; ch < channels; ++ch)
                    raw[ch] += buf[ch * plane + size_t(s + kmax_) * mdmax_ + d] * c;
            }
        return true;
    }

    T rho(T mi, T pi) const {
        int off;
        T w[4];
        if (!weights(mi, off, w))
            return T(0);
        T sum = 0;
        for (int a = 0; a < 4; ++a) {
            int i = off + a;
            if (i < 0 || i >= n_)
                continue;
            for (int j = 0; j < nm_; ++j)
                sum += w[a] * T(cdf_[idx(i, n_ - 1, j)]) * std::cos(T(2 * j) * pi);
        }
        return T(2 * kPlainPi) * sum;
    }

    static T density(T y, T rho) {
        T p = rho > T(0) && y > T(0) ? y / rho : T(0);
        return std::isfinite(p) ? p : T(0);
    }

    PlainSpectrum<T> rgb(const T raw[3]) const {
        PlainSpectrum<T> s;
        if (!(raw[0] > T(0)))
            return s;
        if (d_.channels == 1) {
            s.v[0] = s.v[1] = s.v[2] = raw[0];
            return s;
        }
        T g = T(1.39829) * raw[0] - T(0.100913) * raw[2] - T(0.297375) * raw[1];
        s.v[0] = std::fmax(raw[1], T(0));
        s.v[1] = std::fmax(g, T(0));
        s.v[2] = std::fmax(raw[2], T(0));
        return s;
    }

    fbsdf::TableData own_;
    const fbsdf::TableData &d_;
    int n_, kmax_ = 0, mdmax_ = 0, nm_ = 1;
    std::vector<double> marg_, cdf_;
};

}  // namespace bench
