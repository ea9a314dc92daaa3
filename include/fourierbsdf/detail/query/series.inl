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
        if (K == 0 && md <= detail::kCosineOrders)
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
        // (Eight zeros below the tables and the widened block: rows_dot's
        // window of a row shorter than eight reads them, masked.)
        alignas(64) T tab_mem[8 + detail::kTrigTable];
        T *const tab = tab_mem + 8;
        std::fill(tab_mem, tab, T(0));
        alignas(64) float block_mem[8 + kWideBlock];
        float *const block = block_mem + 8;
        std::fill(block_mem, block, 0.0f);
        const S *base = coefficient_base<S>();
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
                auto rows = [&](const auto *c, bool below) FBSDF_INLINE_LAMBDA {
                    if (p.K == 0) {
                        P v[size_t(C)];
                        row_dot<C>(c + d0, p.stride(), m, K > 0 ? tab + K * len8 : cd, v);
                        for (int ch = 0; ch < C; ++ch)
                            acc[ch] += w * v[ch];
                        return;
                    }
                    // (Rows shorter than eight as rows_dot's window below
                    // them: below row 0 lie the entries before the pair, or
                    // the widened block's zeros.)
                    if (m >= 8 || below) {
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
                    rows(wide, true);
                else
                    rows(p.template coeffs<S>(), d0 >= 8 || p.template coeffs<S>() - base >= 8);
            }
        }
        for (int c = 0; c < C; ++c)
            out[c] = simd::hsum8<T>(acc[c]);
    }

    // cos(d phi_d) for the orders d < len into cd, extended on demand eight
    // orders at a time by the three-term recurrence cos((d + 8) x) =
    // 2 cos(8 x) cos(d x) - cos((d - 8) x) in eight double lanes (cur: the
    // next eight, prev: the eight before them), two operations per lane
    // where the rotation takes six (it also needs the sines); its error
    // grows like (d / 8)^2 ulp of double, below 4e-12 for d < kCosineOrders. The
    // entries do not depend on how the extensions were split. (The caller's
    // locals, not a struct, and copied into locals for the loop: GCC keeps
    // packs it reaches through a struct or a reference in memory.)
    FBSDF_INLINE static void cosine_start(const detail::Frame<T> &f, simd::pack8<double> &cur,
                                          simd::pack8<double> &prev,
                                          simd::pack8<double> &two_c8) noexcept {
        // cos(j x), j <= 8, by rotation from cos x and sin x both, scaled
        // onto the unit circle in double. The recurrence's frequency is
        // cos 8x, and near x = 0 or pi (a sharp lobe's peak) an error r in
        // it shifts order d's phase by about d r / (64 x): from cos x alone
        // r is a float's rounding over sin x, from the float pair unscaled
        // it is 8 times the pair's length less 1. (The scale 1 / sqrt(1 - e)
        // for e = 1 - cos^2 x - sin^2 x, a few 1e-8 of rounding, to second
        // order: no root's or division's latency.)
        const double c1 = double(f.cd), s1 = double(f.sd);
        const double e = 1.0 - (c1 * c1 + s1 * s1);
        const double inv = std::fabs(e) < 1e-4 ? 1.0 + e * (0.5 + 0.375 * e)
                           : e < 1.0          ? 1.0 / std::sqrt(1.0 - e)
                                              : 1.0;
        double c[9], s[9];
        TrigLanesCS<>::multiples(c1 * inv, s1 * inv, c, s);
        cur = simd::set8<double>(c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]);
        prev = simd::set8<double>(c[8], c[7], c[6], c[5], c[4], c[3], c[2], c[1]);
        two_c8 = simd::splat8<double>(2.0 * c[8]);
    }
    // m <= kCosineOrders.
    FBSDF_INLINE static void cosine_extend(T *cd, int &len, int m, simd::pack8<double> &cur,
                                           simd::pack8<double> &prev,
                                           const simd::pack8<double> &two_c8) noexcept {
        if (len >= m)
            return;
        simd::pack8<double> c = cur, p = prev;
        const simd::pack8<double> two = two_c8;
        for (; len < m; len += 8) {
            simd::store8_from<T>(cd + len, c);
            const simd::pack8<double> next = two * c - p;
            p = c;
            c = next;
        }
        cur = c;
        prev = p;
    }

    // a0 (a1, a2) += lane sums of w sum_d row_c[d] cos(d phi_d), d < m, for
    // the C channel rows m apart (a cosine series pair). The weight goes
    // into the eight cosines of a block once for all channels and the
    // channels add into the caller's accumulators (named, in registers): a
    // pair costs a splat and per block one multiply and a multiply-add per
    // channel, with no dot product or horizontal sum of its own. The last
    // partial block is the window [m - 8, m) with the already summed lanes
    // masked out; a row shorter than eight reads 8 - m finite entries below
    // it (cosine_stored ensures them) against the zeros below cd[0].
    template <int C, typename S>
    FBSDF_INLINE static void cosine_pair(const S *row, int m, T w, const T *cd,
                                         simd::pack8<T> &a0, simd::pack8<T> &a1,
                                         simd::pack8<T> &a2) noexcept {
        static_assert(C == 1 || C == 3, "one or three channels");
        using P = simd::pack8<T>;
        alignas(64) static constexpr T kMask[16] = {0, 0, 0, 0, 0, 0, 0, 0,
                                                    1, 1, 1, 1, 1, 1, 1, 1};
        const P wv = simd::splat8<T>(w);
        const S *r1 = row + m, *r2 = row + 2 * m;
        auto block = [&](std::ptrdiff_t d, const P &t) FBSDF_INLINE_LAMBDA {
            a0 += simd::load8<T>(row + d) * t;
            if (C == 3) {
                a1 += simd::load8<T>(r1 + d) * t;
                a2 += simd::load8<T>(r2 + d) * t;
            }
        };
        // One branch per pair, its loop's exit: the whole blocks before the
        // last, then the last block (whole or partial) always as the window
        // [m - 8, m) with the r = m - full lanes it adds unmasked. Fewer
        // data-dependent branches than two blocks per trip and separate
        // tests of the last whole and the partial block, which mispredict
        // as md varies from pair to pair; the same sums in the same order.
        // (Offsets as ptrdiff_t: no sign extension per pair. m >= 1.)
        const std::ptrdiff_t n = m, full = (n - 1) & ~std::ptrdiff_t(7);
        for (std::ptrdiff_t d = 0; d < full; d += 8)
            block(d, wv * simd::load8t<T>(cd + d));
        const std::ptrdiff_t w0 = n - 8;
        block(w0, wv * (simd::load8t<T>(cd + w0) * simd::load8t<T>(kMask + (n - full))));
    }

    // cosine_pair of pair coefficients c (storage S) with m orders: through
    // the widened block where widened() gives one, and through a copy with
    // eight zeros below it for a row shorter than eight at the start of the
    // table's coefficients (nothing to read below it). near_start false:
    // the caller knows c is at least eight coefficients into the table.
    template <int C, typename S, bool near_start = true>
    FBSDF_INLINE void cosine_stored(const S *c, int m, T w, const T *cd, const S *base,
                                    float *block, simd::pack8<T> &a0, simd::pack8<T> &a1,
                                    simd::pack8<T> &a2) const noexcept {
        if (const float *wide = widened<C, S>(c, m, block))
            return cosine_pair<C, float>(wide, m, w, cd, a0, a1, a2);
        if (near_start && m < 8 && c - base < 8) {
            S low[8 + 3 * 8] = {};
            std::copy(c, c + C * m, low + 8);
            return cosine_pair<C, S>(low + 8, m, w, cd, a0, a1, a2);
        }
        cosine_pair<C, S>(c, m, w, cd, a0, a1, a2);
    }

    // series_values where every pair is a cosine series (K = 0: isotropic
    // tables) of at most kCosineOrders orders: one table of cos(d phi_d), then
    // cosine_pair per pair.
    template <int C, typename S>
    void cosine_values(const detail::PairRef<T> *pr, int np, int md, const detail::Frame<T> &f,
                       T *out) const noexcept {
        using P = simd::pack8<T>;
        alignas(64) T cd_mem[8 + detail::kCosineOrders];
        T *const cd = cd_mem + 8;
        std::fill(cd_mem, cd, T(0));
        simd::pack8<double> cur, prev, two_c8;
        cosine_start(f, cur, prev, two_c8);
        int len = 0;
        cosine_extend(cd, len, md, cur, prev, two_c8);
        // Even and odd pairs in two sets of accumulators: two dependency
        // chains of additions per channel instead of one through all pairs.
        P a0 = simd::zero8<T>(), a1 = a0, a2 = a0, b0 = a0, b1 = a0, b2 = a0;
        alignas(64) float block_mem[8 + kWideBlock];
        float *const block = block_mem + 8;
        std::fill(block_mem, block, 0.0f);
        const S *base = coefficient_base<S>();
        for (int k = 0; k < np; ++k) {
            cosine_stored<C, S>(pr[k].template coeffs<S>(), pr[k].md, pr[k].w, cd, base, block,
                                a0, a1, a2);
            swap_sets(a0, a1, a2, b0, b1, b2);
        }
        finish_channels<C>(a0 + b0, a1 + b1, a2 + b2, out);
    }
    // The next pair adds into the other set (a + b is b + a bit for bit:
    // the sum does not depend on which set a pair went to). Double packs
    // keep one set: two would not leave registers for the loop (AVX2: two
    // registers per pack).
    FBSDF_INLINE static void swap_sets(simd::pack8<T> &a0, simd::pack8<T> &a1, simd::pack8<T> &a2,
                                       simd::pack8<T> &b0, simd::pack8<T> &b1,
                                       simd::pack8<T> &b2) noexcept {
        if constexpr (sizeof(T) == 4) {
            std::swap(a0, b0);
            std::swap(a1, b1);
            std::swap(a2, b2);
        }
    }

    // eval's value for an isotropic table (all pairs cosine series): the
    // pair walk fused with cosine_values (the same pairs in the same order,
    // the same cosines and sums: the same bits), the table of cosines
    // extended as the pairs need it; no list of pairs is written and read
    // back. False where it does not apply (an anisotropic table, or a pair
    // of more than kCosineOrders orders): collect() and series() then give the
    // value. seg_i, seg_o as collect() sets them; seg_i on entry: f.mu_i's
    // segment where the caller has it (else -1).
    bool cosine_frame(const detail::Frame<T> &f, int &seg_i, int &seg_o, T *raw) const noexcept {
        if (t_->max_order_s() != 0)
            return false;
        int oi, oo;
        T wi[4], wo[4];
        const int known_i = seg_i;
        seg_i = -1;
        if (!f.valid || !weights(f.mu_i, oi, wi, known_i) || !weights(f.mu_o, oo, wo))
            return true;
        seg_i = oi + 1;
        seg_o = oo + 1;
        if (t_->channels() == 3)
            return t_->f16() ? cosine_cell<3, uint16_t>(f, oi, oo, wi, wo, raw)
                             : cosine_cell<3, float>(f, oi, oo, wi, wo, raw);
        return t_->f16() ? cosine_cell<1, uint16_t>(f, oi, oo, wi, wo, raw)
                         : cosine_cell<1, float>(f, oi, oo, wi, wo, raw);
    }
    template <int C, typename S>
    bool cosine_cell(const detail::Frame<T> &f, int oi, int oo, const T wi[4], const T wo[4],
                     T *out) const noexcept {
        using P = simd::pack8<T>;
        alignas(64) T cd_mem[8 + detail::kCosineOrders];
        T *const cd = cd_mem + 8;
        std::fill(cd_mem, cd, T(0));
        simd::pack8<double> cur, prev, two_c8;
        cosine_start(f, cur, prev, two_c8);
        int len = 0;
        P a0 = simd::zero8<T>(), a1 = a0, a2 = a0, b0 = a0, b1 = a0, b2 = a0;
        alignas(64) float block_mem[8 + kWideBlock];
        float *const block = block_mem + 8;
        std::fill(block_mem, block, 0.0f);
        const S *base = coefficient_base<S>();
        const int nb = t_->cell_blocks(oi + 1, oo + 1);
        if (nb > 0 && nb <= detail::kCosineOrders / 8) {
            // The cell's sixteen pairs in the walk's order and weights, the
            // even ones into one set, the odd ones into the other (what
            // swap_sets does), with the cosines extended once: the walk's bits.
            prefetch_full_cell(oi + 1, oo + 1);
            cosine_extend(cd, len, 8 * nb, cur, prev, two_c8);
            const State::RowSlots *rows = t_->row_slot_data();
            const TableData::Pair *pairs = t_->pair_slot_data();
            auto take = [&](const TableData::Pair &q, T w, P &x0, P &x1,
                            P &x2) FBSDF_INLINE_LAMBDA {
                cosine_stored<C, S, false>(base + q.offset, int(q.md), w, cd, base, block, x0, x1,
                                           x2);
            };
            for (int a = 0; a < 4; ++a) {
                const State::RowSlots r = rows[oi + a];
                const TableData::Pair *p = pairs + size_t(r.base) + size_t(oo - int(r.lo));
                const T w = wi[a];
                if constexpr (sizeof(T) == 4) {
                    take(p[0], w * wo[0], a0, a1, a2);
                    take(p[1], w * wo[1], b0, b1, b2);
                    take(p[2], w * wo[2], a0, a1, a2);
                    take(p[3], w * wo[3], b0, b1, b2);
                } else {
                    for (int b = 0; b < 4; ++b)
                        take(p[b], w * wo[b], a0, a1, a2);
                }
            }
            finish_channels<C>(a0 + b0, a1 + b1, a2 + b2, out);
            return true;
        }
        auto add = [&](size_t, const TableData::Pair &p, T w) FBSDF_INLINE_LAMBDA {
            const int m = int(p.md);  // (p.ms is 1: an isotropic table)
            if (m > detail::kCosineOrders)
                return false;
            cosine_extend(cd, len, m, cur, prev, two_c8);
            cosine_stored<C, S>(base + p.offset, m, w, cd, base, block, a0, a1, a2);
            swap_sets(a0, a1, a2, b0, b1, b2);
            return true;
        };
        const bool all = walk_pairs(oi, oo, wi, wo, add);
        if (all)
            finish_channels<C>(a0 + b0, a1 + b1, a2 + b2, out);
        return all;
    }
    template <int C>
    static void finish_channels(const simd::pack8<T> &a0, const simd::pack8<T> &a1,
                                const simd::pack8<T> &a2, T *out) noexcept {
        out[0] = simd::hsum8<T>(a0);
        if (C == 3) {
            out[C - 2] = simd::hsum8<T>(a1);
            out[C - 1] = simd::hsum8<T>(a2);
        }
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
        return widened<C, S>(p.template coeffs<S>(), p.stride(), block);
    }
    // The same for coefficients c with `stride` entries per channel.
    template <int C, typename S>
    FBSDF_INLINE static const float *widened(const S *c, int stride, float *block) noexcept {
#if FBSDF_KERNELS_F16C_AT_RUN_TIME
        if constexpr (std::is_same<S, uint16_t>::value) {
            const int n = C * stride;
            if (n >= 8 && n <= kWideBlock && simd::f16c_available()) {
                simd::halves_to_floats(c, 0, n, 1, block, 0);
                return block;
            }
        }
#else
        (void)c;
        (void)stride;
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
            // Short rows (grazing pairs): lane 8 - m + j holds term j.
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

    // The sum over the `rows` = 2 K + 1 (odd) rows r of a pair (row_step
    // apart, m columns each) of row_dot against t + r * t_step: one pass
    // over the columns for all rows (their lengths are equal), so the loop
    // and the masked last window are set up once per pair instead of once
    // per row. For m < 8 that window reads 8 - m finite entries below row 0
    // and below t (the caller ensures them), masked out.
    template <int C, typename S>
    FBSDF_INLINE static void rows_dot(const S *row, int row_step, int rows, int stride, int m,
                                      const T *t, int t_step,
                                      simd::pack8<T> v[size_t(C)]) noexcept {
        static_assert(C == 1 || C == 3, "one or three channels");
        using P = simd::pack8<T>;
        alignas(64) static constexpr T kMask[16] = {0, 0, 0, 0, 0, 0, 0, 0,
                                                    1, 1, 1, 1, 1, 1, 1, 1};
        // Float: two accumulators per channel, the even rows into one and
        // the odd ones into the other, each sum's chain of dependent adds
        // half as long. Double keeps one (two sets of three would not leave
        // AVX2 registers for the loop: two per pack), in the rows' order.
        // The same for C = 1 (pdf) and C = 3 (eval): channel 0 has the same
        // bits either way.
        P a0 = simd::zero8<T>(), a1 = a0, a2 = a0, b0 = a0, b1 = a0, b2 = a0;
        constexpr bool two = sizeof(T) == 4;
        P &o0 = two ? b0 : a0, &o1 = two ? b1 : a1, &o2 = two ? b2 : a2;
        auto add = [&](const S *x, const P &tx, P &y0, P &y1, P &y2) FBSDF_INLINE_LAMBDA {
            y0 += simd::load8<T>(x) * tx;
            if (C == 3) {
                y1 += simd::load8<T>(x + stride) * tx;
                y2 += simd::load8<T>(x + 2 * stride) * tx;
            }
        };
        // rows = 2 K + 1 is odd: the pairs of rows, then the last one.
        auto block = [&](int d, const P *mask) FBSDF_INLINE_LAMBDA {
            const S *x = row + d;
            const T *tt = t + d;
            for (int r = 0; r + 1 < rows; r += 2) {
                P t0 = simd::load8t<T>(tt), t1 = simd::load8t<T>(tt + t_step);
                if (mask) {
                    t0 = t0 * *mask;
                    t1 = t1 * *mask;
                }
                add(x, t0, a0, a1, a2);
                add(x + row_step, t1, o0, o1, o2);
                x += 2 * row_step;
                tt += 2 * t_step;
            }
            P tl = simd::load8t<T>(tt);
            if (mask)
                tl = tl * *mask;
            add(x, tl, a0, a1, a2);
        };
        int d = 0;
        for (; d + 8 <= m; d += 8)
            block(d, nullptr);
        if (d < m) {
            const P mask = simd::load8t<T>(kMask + (m - d));
            block(m - 8, &mask);
        }
        if (two) {
            a0 += b0;
            if (C == 3) {
                a1 += b1;
                a2 += b2;
            }
        }
        v[0] = a0;
        if (C == 3) {
            v[C - 2] = a1;
            v[C - 1] = a2;
        }
    }
