#pragma once

// Radix-2 complex FFT, used by the projection of analytic models onto the
// Fourier basis (build/project.hpp) and by the estimate of a pair's peak
// value (build/truncate.hpp). Twiddle factors are computed once per size by a rotation
// recurrence refreshed with exact values every 64 steps (no trig per term in
// the transform).

#include <complex>
#include <cstddef>
#include <vector>

#include "fourier.hpp"

FBSDF_NO_CONTRACT_BEGIN
namespace fbsdf {

// out[d] = e^{-2 pi i d r / m} for d < count: exact values every 64 steps,
// a rotation recurrence between (no trig call per term). FFT's twiddles
// (r = 1) and SeriesMinimum's twists (detail/ringing/series_minimum.hpp).
inline void unit_root_powers(size_t r, size_t m, size_t count, std::complex<double> *out) {
    const double step = -kTwoPi * double(r % m) / double(m);
    const double sc = std::cos(step), ss = std::sin(step);
    for (size_t d0 = 0; d0 < count; d0 += 64) {
        const double a = -kTwoPi * double(d0 * r % m) / double(m);
        double wc = std::cos(a), ws = std::sin(a);
        for (size_t d = d0; d < d0 + 64 && d < count; ++d) {
            out[d] = std::complex<double>(wc, ws);
            // In real arithmetic: std::complex multiplication goes through
            // the NaN-checking __muldc3 unless -ffast-math.
            const double c = wc * sc - ws * ss;
            ws = wc * ss + ws * sc;
            wc = c;
        }
    }
}

class FFT {
public:
    FFT() = default;
    // n: a power of two >= 1.
    explicit FFT(size_t n) : n_(n), tw_(n / 2 > 0 ? n / 2 : 1) {
        unit_root_powers(1, n, n / 2, tw_.data());
    }
    size_t size() const noexcept { return n_; }

    // In place, forward: X_k = sum_j x_j exp(-2 pi i j k / n); `stride`
    // lets the 2D transform run over columns.
    void forward(std::complex<double> *x, size_t stride = 1) const noexcept {
        transform(x, n_, stride);
    }
    // The same transform of size m (a power of two <= size()): its twiddles
    // are every (size() / m)-th of this plan's, so one plan of the largest
    // size serves every smaller one (detail/ringing/series_minimum.hpp:
    // load-time scratch).
    void forward_sized(std::complex<double> *x, size_t m) const noexcept { transform(x, m, 1); }

private:
    void transform(std::complex<double> *x, size_t n, size_t stride) const noexcept {
        const size_t scale = n_ / n;
        for (size_t i = 1, j = 0; i < n; ++i) {
            size_t bit = n >> 1;
            for (; j & bit; bit >>= 1)
                j ^= bit;
            j ^= bit;
            if (i < j)
                std::swap(x[i * stride], x[j * stride]);
        }
        // Butterflies in explicit real arithmetic: std::complex multiplication
        // goes through the NaN-checking __muldc3 unless -ffast-math.
        for (size_t len = 2; len <= n; len <<= 1) {
            const size_t half = len / 2, step = n / len * scale;
            for (size_t i = 0; i < n; i += len)
                for (size_t k = 0; k < half; ++k) {
                    double *a = reinterpret_cast<double *>(&x[(i + k) * stride]);
                    double *b = reinterpret_cast<double *>(&x[(i + k + half) * stride]);
#if defined(__GNUC__) && !defined(__clang__) && defined(__FMA__)
                    // With FMA, GCC 12's vectorizer at -O3 recognizes the
                    // twiddle read in place as a complex multiply and fuses it
                    // (a vfmaddsub, whatever fp-contract says): the copy keeps
                    // the default build's bits (tests/bits/query_bits.cpp).
                    const std::complex<double> wc = tw_[k * step];
                    const double w[2] = {wc.real(), wc.imag()};
#else
                    // Without FMA the twiddle is read in place: a std::complex
                    // copy made GCC 12's SLP vectorizer store its halves to the
                    // stack and reload them as one vector, a store-forwarding
                    // stall per butterfly (6x slower).
                    const double *w = reinterpret_cast<const double *>(&tw_[k * step]);
#endif
                    double tr = b[0] * w[0] - b[1] * w[1];
                    double ti = b[0] * w[1] + b[1] * w[0];
                    b[0] = a[0] - tr;
                    b[1] = a[1] - ti;
                    a[0] += tr;
                    a[1] += ti;
                }
        }
    }

    size_t n_ = 0;
    std::vector<std::complex<double>> tw_;
};

// 2D forward transform of a row-major rows x cols array; only the columns
// c < cols_needed are transformed along the rows (the others keep the row
// transform only). Columns are copied to a contiguous buffer first: a strided
// transform thrashes the cache for long rows.
inline void fft2d(const FFT &row_fft, const FFT &col_fft, std::complex<double> *x,
                  size_t cols_needed = size_t(-1)) {
    const size_t rows = col_fft.size(), cols = row_fft.size();
    for (size_t r = 0; r < rows; ++r)
        row_fft.forward(x + r * cols);
    if (rows == 1)
        return;
    std::vector<std::complex<double>> col(rows);
    for (size_t c = 0; c < cols && c < cols_needed; ++c) {
        for (size_t r = 0; r < rows; ++r)
            col[r] = x[r * cols + c];
        col_fft.forward(col.data());
        for (size_t r = 0; r < rows; ++r)
            x[r * cols + c] = col[r];
    }
}

inline size_t next_pow2(size_t n) {
    size_t p = 1;
    while (p < n)
        p <<= 1;
    return p;
}

}  // namespace fbsdf
FBSDF_NO_CONTRACT_END
