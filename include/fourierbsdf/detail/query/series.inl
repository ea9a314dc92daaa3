// Members of detail::Kernels<T> (kernels.inl), included inside its class
// body: the blended Fourier series F = sum_s sum_d A[s,d] cos(s phi_s +
// d phi_d) of the first C channels (docs/representation.md sections 1, 2),
// from float or binary16 storage, without a trig call per coefficient.

    void series(const detail::PairRef<T> *pr, int np, int K, int md, const detail::Frame<T> &f,
                T *raw) const noexcept {
        if (t_->channels() == 3)
            series_channels<3>(pr, np, K, md, f, raw);
        else
            series_channels<1>(pr, np, K, md, f, raw);
    }
    // The first C channels, for the table's coefficient storage.
    template <int C>
    void series_channels(const detail::PairRef<T> *pr, int np, int K, int md,
                         const detail::Frame<T> &f, T *raw) const noexcept {
        if (t_->f16())
            series_values<C, uint16_t>(pr, np, K, md, f, raw);
        else
            series_values<C, float>(pr, np, K, md, f, raw);
    }

    // cos(k x), sin(k x) for k = 0..K by rotation from cos x, sin x.
    static void multiples_cs(double cx, double sx, int K, T *c, T *s) noexcept {
        double ck = 1.0, sk = 0.0;
        for (int k = 0; k <= K; ++k) {
            c[k] = T(ck);
            s[k] = T(sk);
            double cn = ck * cx - sk * sx;
            sk = sk * cx + ck * sx;
            ck = cn;
        }
    }

    // The first C channels of
    // F = sum_s sum_d A[s,d] cos(s phi_s + d phi_d)
    //   = sum_s [cos(s phi_s) sum_d A cos(d phi_d) - sin(s phi_s) sum_d A sin(d phi_d)].
    // Each stored row is dotted with cos / sin(d phi_d) into eight register
    // lanes per channel and only the lanes are scaled by the pair's weight:
    // no buffer of blended coefficients is written and re-read, and a row is
    // read once for all channels. cos / sin(d phi_d) come from the query's
    // cos phi_d, sin phi_d by rotation (no trig call), in blocks of kChunk
    // orders so that the tables stay on the stack.
    template <int C, typename S>
    void series_values(const detail::PairRef<T> *pr, int np, int K, int md,
                       const detail::Frame<T> &f, T *out) const noexcept {
        if (K == 0 && md <= detail::kChunk)
            return cosine_values<C, S>(pr, np, md, f, out);
        using detail::kChunk;
        using P = simd::pack8<T>;
        alignas(64) T cd[kChunk], sd[kChunk];
        T cs[kMaxOrderS + 1], ss[kMaxOrderS + 1];
        P acc[size_t(C)];  // size_t(C): GCC's -Wsign-conversion flags a dependent int bound
        for (int c = 0; c < C; ++c)
            acc[c] = simd::zero8<T>();
        if (K > 0) {
            // phi_s = phi_d + 2 phi_i
            const double c2 = double(f.ci) * double(f.ci) - double(f.si) * double(f.si),
                         s2 = 2.0 * double(f.si) * double(f.ci);
            multiples_cs(double(f.cd) * c2 - double(f.sd) * s2,
                         double(f.sd) * c2 + double(f.cd) * s2, K, cs, ss);
        }
        // cos / sin(d phi_d) in eight double lanes rotated by 8 phi_d. For an
        // anisotropic table, the block of cos(s phi_s + d phi_d) for every s
        // (shared by the 16 pairs: each stored row is then one dot product);
        // its length shrinks with K so that it stays on the stack.
        using PD = simd::pack8<double>;
        const TrigLanesCS<> lanes(double(f.cd), double(f.sd));
        PD lc = simd::load8t<double>(lanes.c), ls = simd::load8t<double>(lanes.s);
        const PD c8 = simd::splat8<double>(lanes.c8), s8 = simd::splat8<double>(lanes.s8);
        alignas(64) T tab[detail::kTrigTable];
        alignas(64) float block[kWideBlock];
        const int chunk = K == 0 ? kChunk : detail::row_block(2 * K + 1);
        for (int d0 = 0; d0 < md; d0 += chunk) {
            const int len = std::min(chunk, md - d0), len8 = (len + 7) & ~7;
            for (int k = 0; k < len8; k += 8) {
                simd::store8_from<T>(cd + k, lc);
                if (K > 0)
                    simd::store8_from<T>(sd + k, ls);
                const PD cn = lc * c8 - ls * s8;
                ls = ls * c8 + lc * s8;
                lc = cn;
            }
            if (K > 0)
                for (int s = -K; s <= K; ++s) {
                    // cos(s phi_s + d phi_d) = cos(s phi_s) cos(d phi_d) - sin(s phi_s) sin(d phi_d)
                    const P cv = simd::splat8<T>(cs[s < 0 ? -s : s]),
                            sv = simd::splat8<T>(s < 0 ? -ss[-s] : ss[s]);
                    T *row = tab + (s + K) * len8;
                    for (int k = 0; k < len8; k += 8)
                        simd::store8<T>(row + k, cv * simd::load8t<T>(cd + k) -
                                                     sv * simd::load8t<T>(sd + k));
                }
            for (int k = 0; k < np; ++k) {
                const detail::PairRef<T> &p = pr[k];
                if (p.md <= d0)
                    continue;
                const int m = std::min(p.md - d0, len);
                const P w = simd::splat8<T>(p.w);
                // Every row s of the pair, from its coefficients c (S, or
                // the block widened to float).
                auto rows = [&](const auto *c) {
                    if (p.K == 0) {
                        P v[size_t(C)];
                        row_dot<C>(c + d0, p.stride(), m, K > 0 ? tab + K * len8 : cd, v);
                        for (int ch = 0; ch < C; ++ch)
                            acc[ch] += w * v[ch];
                        return;
                    }
                    if (m >= 8) {
                        P v[size_t(C)];
                        rows_dot<C>(c + d0, p.md, 2 * p.K + 1, p.stride(), m,
                                    tab + (K - p.K) * len8, len8, v);
                        for (int ch = 0; ch < C; ++ch)
                            acc[ch] += w * v[ch];
                        return;
                    }
                    for (int s = -p.K; s <= p.K; ++s) {
                        P v[size_t(C)];
                        row_dot<C>(c + (s + p.K) * p.md + d0, p.stride(), m, tab + (s + K) * len8,
                                   v);
                        for (int ch = 0; ch < C; ++ch)
                            acc[ch] += w * v[ch];
                    }
                };
                if (const float *wide = d0 == 0 ? widened<C, S>(p, block) : nullptr)
                    rows(wide);
                else
                    rows(p.template coeffs<S>());
            }
        }
        for (int c = 0; c < C; ++c)
            out[c] = simd::hsum8<T>(acc[c]);
    }

    // series_values where every pair is a cosine series (K = 0: isotropic
    // tables) of at most kChunk orders: one table of cos(d phi_d), then one
    // dot product per stored row. The table comes from the three-term
    // recurrence cos((d + 8) x) = 2 cos(8 x) cos(d x) - cos((d - 8) x) in
    // eight double lanes, two operations per lane where the rotation takes
    // six (it also needs the sines); its error grows like (d / 8)^2 ulp of
    // double, below 1e-12 for d < kChunk.
    template <int C, typename S>
    void cosine_values(const detail::PairRef<T> *pr, int np, int md, const detail::Frame<T> &f,
                       T *out) const noexcept {
        using P = simd::pack8<T>;
        using PD = simd::pack8<double>;
        // Eight zeros below cd[0] and below the widened block: see short_row.
        alignas(64) T cd_mem[8 + detail::kChunk];
        T *const cd = cd_mem + 8;
        std::fill(cd_mem, cd, T(0));
        const TrigLanesCS<> lanes(double(f.cd), double(f.sd));
        alignas(64) const double back[8] = {lanes.c8,   lanes.c[7], lanes.c[6], lanes.c[5],
                                            lanes.c[4], lanes.c[3], lanes.c[2], lanes.c[1]};
        PD cur = simd::load8t<double>(lanes.c), prev = simd::load8t<double>(back);
        const PD two_c8 = simd::splat8<double>(2.0 * lanes.c8);
        for (int k = 0; k < md; k += 8) {
            simd::store8_from<T>(cd + k, cur);
            const PD next = two_c8 * cur - prev;
            prev = cur;
            cur = next;
        }
        P acc[size_t(C)];
        for (int c = 0; c < C; ++c)
            acc[c] = simd::zero8<T>();
        alignas(64) float block_mem[8 + kWideBlock];
        float *const block = block_mem + 8;
        std::fill(block_mem, block, 0.0f);
        const S *base = coefficient_base<S>();
        for (int k = 0; k < np; ++k) {
            const detail::PairRef<T> &p = pr[k];
            P v[size_t(C)];
            if (const float *wide = widened<C, S>(p, block)) {
                if (p.md < 8)
                    short_row<C>(wide, p.md, p.md, cd, v);
                else
                    row_dot<C>(wide, p.md, p.md, cd, v);
            } else {
                const S *c = p.template coeffs<S>();
                if (p.md < 8 && c - base >= 8)
                    short_row<C>(c, p.md, p.md, cd, v);
                else
                    row_dot<C>(c, p.md, p.md, cd, v);
            }
            const P w = simd::splat8<T>(p.w);
            for (int c = 0; c < C; ++c)
                acc[c] += w * v[c];
        }
        for (int c = 0; c < C; ++c)
            out[c] = simd::hsum8<T>(acc[c]);
    }

    // row_dot of a row shorter than eight: one pack, the window [m - 8, m),
    // whose first 8 - m lanes meet the zeros below t[0] (the caller puts
    // them there, and at least 8 - m finite values below the row) instead of
    // lanes filled one store at a time and read back as a pack, which
    // store forwarding cannot serve. Many pairs of real tables have fewer
    // than eight orders.
    template <int C, typename S>
    FBSDF_INLINE static void short_row(const S *row, int stride, int m, const T *t,
                                       simd::pack8<T> v[size_t(C)]) noexcept {
        const simd::pack8<T> tm = simd::load8t<T>(t + m - 8);
        for (int c = 0; c < C; ++c)
            v[c] = simd::load8<T>(row + c * stride + m - 8) * tm;
    }
    // The start of the table's coefficients in storage type S.
    template <typename S>
    const S *coefficient_base() const noexcept {
        if constexpr (std::is_same<S, uint16_t>::value)
            return t_->data().coeffs_f16.data();
        else
            return t_->data().coeffs.data();
    }

    // One past the table's last coefficient in storage type S.
    template <typename S>
    const S *coefficient_end() const noexcept {
        if constexpr (std::is_same<S, uint16_t>::value)
            return t_->data().coeffs_f16.data() + t_->data().coeffs_f16.size();
        else
            return t_->data().coeffs.data() + t_->data().coeffs.size();
    }

    // A binary16 pair's whole block (C channels x 2K + 1 rows x md) as floats
    // in `block`, converted at once by F16C where the CPU has it and the
    // block fits (kWideBlock floats); else nullptr, and the rows are decoded
    // as they are read. One conversion of the contiguous block beats one per
    // row: an anisotropic pair has several short rows. (A single call
    // converting all the pairs of a query into one buffer was no faster.)
    static constexpr int kWideBlock = 3072;
    template <int C, typename S>
    static const float *widened(const detail::PairRef<T> &p, float *block) noexcept {
#if FBSDF_KERNELS_F16C_AT_RUN_TIME
        if constexpr (std::is_same<S, uint16_t>::value) {
            const int n = C * p.stride();
            if (n >= 8 && n <= kWideBlock && simd::f16c_available()) {
                simd::halves_to_floats(p.template coeffs<uint16_t>(), 0, n, 1, block, 0);
                return block;
            }
        }
#else
        (void)p;
        (void)block;
#endif
        return nullptr;
    }

    // v[c] = lane partial sums of sum_d row_c[d] t[d], d < m, for the C
    // channel rows stride apart, all channels in one pass over t with one
    // named accumulator each (an array of accumulators indexed in a loop the
    // compiler keeps in memory). The last partial block is the window
    // [m - 8, m) with the already summed entries masked out: every read stays
    // inside the row.
    template <int C, typename S>
    FBSDF_INLINE static void row_dot(const S *row, int stride, int m, const T *t,
                                     simd::pack8<T> v[size_t(C)]) noexcept {
        static_assert(C == 1 || C == 3, "one or three channels");
#if FBSDF_KERNELS_F16C_AT_RUN_TIME
        if constexpr (std::is_same<S, uint16_t>::value) {
            // F16C converts the rows into floats on the stack (m <= kChunk:
            // the callers' blocks), read back as a float row.
            if (m >= 8 && simd::f16c_available()) {
                alignas(64) float buf[size_t(C * detail::kChunk)];
                simd::halves_to_floats(row, stride, m, C, buf, detail::kChunk);
                return row_dot<C, float>(buf, detail::kChunk, m, t, v);
            }
        }
#endif
        using P = simd::pack8<T>;
        alignas(64) static constexpr T kMask[16] = {0, 0, 0, 0, 0, 0, 0, 0,
                                                    1, 1, 1, 1, 1, 1, 1, 1};
        if (m < 8) {
            // Short rows (grazing pairs): lane 8 - m + j holds term j, as
            // in short_row, so that both give the same sums.
            alignas(64) T x[size_t(C)][8] = {};
            for (int j = 0; j < m; ++j)
                for (int c = 0; c < C; ++c)
                    x[c][8 - m + j] = T(as_float(row[c * stride + j])) * t[j];
            for (int c = 0; c < C; ++c)
                v[c] = simd::load8t<T>(x[c]);
            return;
        }
        const S *r1 = row + stride, *r2 = row + 2 * stride;
        P a0 = simd::zero8<T>(), a1 = a0, a2 = a0;
        int d = 0;
        for (; d + 8 <= m; d += 8) {
            const P td = simd::load8t<T>(t + d);
            a0 += simd::load8<T>(row + d) * td;
            if (C == 3) {
                a1 += simd::load8<T>(r1 + d) * td;
                a2 += simd::load8<T>(r2 + d) * td;
            }
        }
        if (d < m) {
            const int w0 = m - 8;
            const P tm = simd::load8t<T>(t + w0) * simd::load8t<T>(kMask + (m - d));
            a0 += simd::load8<T>(row + w0) * tm;
            if (C == 3) {
                a1 += simd::load8<T>(r1 + w0) * tm;
                a2 += simd::load8<T>(r2 + w0) * tm;
            }
        }
        v[0] = a0;
        if (C == 3) {
            v[C - 2] = a1;
            v[C - 1] = a2;
        }
    }

    // The sum over the `rows` rows r of a pair (row_step apart, m >= 8
    // columns each) of row_dot against t + r * t_step: one pass over the
    // columns for all rows (their lengths are equal), so the loop and the
    // masked last window are set up once per pair instead of once per row.
    template <int C, typename S>
    FBSDF_INLINE static void rows_dot(const S *row, int row_step, int rows, int stride, int m,
                                      const T *t, int t_step,
                                      simd::pack8<T> v[size_t(C)]) noexcept {
        static_assert(C == 1 || C == 3, "one or three channels");
        using P = simd::pack8<T>;
        alignas(64) static constexpr T kMask[16] = {0, 0, 0, 0, 0, 0, 0, 0,
                                                    1, 1, 1, 1, 1, 1, 1, 1};
        // One accumulator per channel, as row_dot: channel 0 then has the
        // same bits whether C is 1 (pdf) or 3 (eval, the sampler's final
        // evaluation). (Two per channel, alternating rows, made pdf no faster
        // in float and spilled registers in double with three channels.)
        P a0 = simd::zero8<T>(), a1 = a0, a2 = a0;
        auto add = [&](const S *x, const P &tx) {
            a0 += simd::load8<T>(x) * tx;
            if (C == 3) {
                a1 += simd::load8<T>(x + stride) * tx;
                a2 += simd::load8<T>(x + 2 * stride) * tx;
            }
        };
        int d = 0;
        for (; d + 8 <= m; d += 8)
            for (int r = 0; r < rows; ++r)
                add(row + r * row_step + d, simd::load8t<T>(t + r * t_step + d));
        if (d < m) {
            const int w0 = m - 8;
            const P mask = simd::load8t<T>(kMask + (m - d));
            for (int r = 0; r < rows; ++r)
                add(row + r * row_step + w0, simd::load8t<T>(t + r * t_step + w0) * mask);
        }
        v[0] = a0;
        if (C == 3) {
            v[C - 2] = a1;
            v[C - 1] = a2;
        }
    }
