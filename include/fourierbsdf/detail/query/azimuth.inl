// Members of detail::Kernels<T> (kernels.inl), included inside its class
// body: the luminance series along phi_d at fixed mu_i, phi_i, mu_o, which
// the azimuth step of sample() inverts (docs/representation.md section 3.2).

    // The luminance series along phi_d at fixed phi_i (docs/representation.md
    // section 3.2): cos(s phi_s + d phi_d) = cos(2 s phi_i + q phi_d), q = s + d,
    // so h(phi_d) = sum_{q>=0} Re(c_q e^{i q phi_d}) with
    // c_q += A e^{i 2 s phi_i} (q >= 0) or c_{-q} += A e^{-i 2 s phi_i} (q < 0).
    // Returns the number of coefficients (zero padded to a multiple of 8).
    FBSDF_INLINE int azimuth_series(const detail::PairRef<T> *pr, int np, int K, int md,
                                    const detail::Incident<T> &z, T *re, T *im) const noexcept {
        return t_->f16() ? azimuth_series<uint16_t>(pr, np, K, md, z, re, im)
                         : azimuth_series<float>(pr, np, K, md, z, re, im);
    }
    // Isotropic tables: binary16 pairs are widened a luminance block at a
    // time (widened<1>) where F16C converts them, as series_values does.
    // Anisotropic ones: row s of every pair is first blended at one
    // alignment, b_s = sum_p w_p A_p[s, .], and only b_s is added into c_q
    // at the offset q = s + d, with the trig factor of s: 2K + 1 shifted
    // read-modify-write passes instead of one per row of every pair (whose
    // pack loads straddle the previous row's stores, which store forwarding
    // cannot serve).
    template <typename S>
    FBSDF_INLINE int azimuth_series(const detail::PairRef<T> *pr, int np, int K, int md,
                                    const detail::Incident<T> &z, T *re, T *im) const noexcept {
        const int nq = K + md, nq8 = (nq + 7) & ~7;
        std::fill(re, re + nq8, T(0));
        if (K == 0) {
            azimuth_cosines<S>(pr, np, re);
            return nq8;
        }
        std::fill(im, im + nq8, T(0));
        azimuth_rows<S>(pr, np, K, md, z, re, im);
        return nq8;
    }
    // The isotropic blend: re += w_p A_p for every pair. Rows whose reads
    // rounded up to eight stay inside the coefficients (all but the table's
    // last) take axpy_padded.
    template <typename S>
    FBSDF_INLINE void azimuth_cosines(const detail::PairRef<T> *pr, int np, T *re) const noexcept {
        alignas(64) float block[kWideBlock];
        const S *const end = coefficient_end<S>();
        for (int k = 0; k < np; ++k) {
            const detail::PairRef<T> &p = pr[k];
            const S *c = p.template coeffs<S>();
            if (const float *wide = widened<1, S>(p, block))
                axpy(re, wide, p.w, p.md);
            else if (end - c >= p.md + 8)
                axpy_padded(re, c, p.w, p.md);
            else
                axpy(re, c, p.w, p.md);
        }
    }
    // The anisotropic blend: b_s = sum_p w_p A_p[s, .] for all 2K + 1 rows s
    // in one buffer, pair by pair (a pair's rows are contiguous, its checks
    // and masked last pack are set up once for all its rows; each b_s gets
    // its pairs in the same order as one row at a time would), then each b_s
    // into c_q. In blocks of `chunk` orders so that the buffer stays on the
    // stack (one block for md <= 256 at K = 4).
    template <typename S>
    void azimuth_rows(const detail::PairRef<T> *pr, int np, int K, int md,
                      const detail::Incident<T> &z, T *re, T *im) const noexcept {
        alignas(64) T b[detail::kTrigTable];
        const int nrows = 2 * K + 1;
        const int chunk = detail::row_block(nrows);
        const S *const end = coefficient_end<S>();
        for (int d0 = 0; d0 < md; d0 += chunk) {
            const int len = std::min(chunk, md - d0), len8 = (len + 7) & ~7;
            std::fill(b, b + nrows * len8, T(0));
            for (int k = 0; k < np; ++k) {
                const detail::PairRef<T> &p = pr[k];
                if (d0 >= p.md)
                    continue;
                const int m = std::min(len, p.md - d0), rows = 2 * p.K + 1;
                const S *c = p.template coeffs<S>() + d0;
                T *y = b + (K - p.K) * len8;
                if (end - (c + (rows - 1) * p.md) >= m + 8) {
                    for (int r = 0; r < rows; ++r)
                        axpy_padded(y + r * len8, c + r * p.md, p.w, m);
                } else {
                    for (int r = 0; r < rows; ++r)
                        axpy(y + r * len8, c + r * p.md, p.w, m);
                }
            }
            for (int s = -K; s <= K; ++s) {
                const int as = s < 0 ? -s : s;
                add_shifted(b + (s + K) * len8, len, s + d0, z.c2[as],
                            s < 0 ? -z.s2[as] : z.s2[as], re, im);
            }
        }
    }
    // c_q += b_j e^{i s phi} for q = q0 + j, j < len (ca, sa: cos and sin of
    // s phi); a negative q adds the conjugate at -q.
    static void add_shifted(const T *b, int len, int q0, T ca, T sa, T *re, T *im) noexcept {
        using P = simd::pack8<T>;
        int j = 0;
        for (; j < len && q0 + j < 0; ++j) {
            re[-(q0 + j)] += b[j] * ca;
            im[-(q0 + j)] -= b[j] * sa;
        }
        T *rq = re + q0, *iq = im + q0;
        const P c8 = simd::splat8<T>(ca), s8 = simd::splat8<T>(sa);
        for (; j + 8 <= len; j += 8) {
            const P x = simd::load8t<T>(b + j);
            simd::store8<T>(rq + j, simd::load8t<T>(rq + j) + x * c8);
            simd::store8<T>(iq + j, simd::load8t<T>(iq + j) + x * s8);
        }
        for (; j < len; ++j) {
            rq[j] += b[j] * ca;
            iq[j] += b[j] * sa;
        }
    }
