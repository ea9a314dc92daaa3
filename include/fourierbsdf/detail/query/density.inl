// Members of detail::Kernels<T> (kernels.inl), included inside its class
// body: the azimuthal floor e >= max(0, -h) from the pairs' envelopes and
// the sampler's density built on it (docs/sampling.md).

    // L_b = sum_{w>0} w min_b + sum_{w<0} w max_b over the envelopes of the
    // blended pairs: a lower bound of h on bin b. Returns the bin count.
    int floor_lower_bounds(const detail::PairRef<T> *pr, int np, T *L) const noexcept {
        const RingingData &rd = t_->ringing();
        const int bins = rd.bins;
        if (bins == 16)
            return floor_lower_bounds_packs<2>(pr, np, L);
        if (bins == 32)
            return floor_lower_bounds_packs<4>(pr, np, L);
        if (bins == 8)
            return floor_lower_bounds_packs<1>(pr, np, L);
        std::fill(L, L + bins, T(0));
        for (int k = 0; k < np; ++k) {
            const int8_t *env;
            T w;
            int shift;
            if (!weighted_envelope(pr[k], env, w, shift))
                continue;
            T x[2 * kEnvelopeBinsPerPi];
            weighted_bounds(env, w, shift, bins, x);
            for (int b = 0; b < bins; ++b)
                L[b] += x[b];
        }
        return bins;
    }
    // x[b] = w times the decoded code of common bin b (the pair's bin b >> shift).
    static void weighted_bounds(const int8_t *env, T w, int shift, int bins, T *x) noexcept {
        for (int b = 0; b < bins; ++b)
            x[b] = w * T(RingingData::square(env[b >> shift]));
    }
    // The codes of the envelope a pair's weight picks (its minima where the
    // weight is positive, its maxima where negative) and the weight times
    // the pair's scale: code q stands for q |q| scale (RingingData). False
    // for an empty pair.
    bool weighted_envelope(const detail::PairRef<T> &p, const int8_t *&env, T &w,
                           int &shift) const noexcept {
        EnvelopeView v;
        if (!t_->ringing().envelope(size_t(p.index), v))
            return false;
        env = p.w > T(0) ? v.lo : v.hi;
        w = p.w * T(v.scale);
        shift = v.shift;
        return true;
    }
    // The same sums for 8 NB bins, held in registers across the pairs (a
    // running sum in memory makes each pair wait on the previous one's
    // store). Same additions in the same order.
    template <int NB>
    int floor_lower_bounds_packs(const detail::PairRef<T> *pr, int np, T *L) const noexcept {
        using P = simd::pack8<T>;
        constexpr int bins = 8 * NB;
        P acc[size_t(NB)];
        for (int j = 0; j < NB; ++j)
            acc[j] = simd::zero8<T>();
        for (int k = 0; k < np; ++k) {
            const int8_t *env;
            T w;
            int shift;
            if (!weighted_envelope(pr[k], env, w, shift))
                continue;
            if (shift == 0) {
                const P w8 = simd::splat8(w);
                for (int j = 0; j < NB; ++j)
                    acc[j] += w8 * simd::load8_squares<T>(env + 8 * j);
                continue;
            }
            alignas(64) T x[size_t(bins)];
            weighted_bounds(env, w, shift, bins, x);
            for (int j = 0; j < NB; ++j)
                acc[j] += simd::load8t<T>(x + 8 * j);
        }
        for (int j = 0; j < NB; ++j)
            simd::store8(L + 8 * j, acc[j]);
        return bins;
    }
    T floor_width() const noexcept {
        const RingingData &rd = t_->ringing();
        return T((rd.symmetric ? kPi : kTwoPi) / rd.bins);
    }

    // The floor and its running integral (the sampler); az_ok and raise as
    // in floor_bins.
    void azimuth_floor(const detail::PairRef<T> *pr, int np, bool az_ok, T raise,
                       detail::Floor<T> &fl) const noexcept {
        const int bins = floor_bins(pr, np, az_ok, raise, fl.e);
        fl.bins = bins;
        fl.symmetric = t_->ringing().symmetric;
        fl.width = floor_width();
        fl.cum[0] = T(0);
        for (int b = 0; b < bins; ++b)
            fl.cum[b + 1] = fl.cum[b] + fl.e[b] * fl.width;
        fl.mass = fl.symmetric ? T(2) * fl.cum[bins] : fl.cum[bins];
        fl.active = fl.mass > T(0);
    }

    // The envelope bin of phi_d. An even (isotropic) series folds phi_d into
    // [0, pi], where cos decreases: the bin is the number of inner bin edges
    // whose cosine is >= cos phi_d, no atan2 needed (TableState::floor_edges).
    int floor_bin_of(const detail::Frame<T> &f) const noexcept {
        const RingingData &rd = t_->ringing();
        if (rd.symmetric) {
            // The edges decrease: the count is found by halving (NaN: 0).
            const T *edge = t_->floor_edges<T>();
            const int inner = rd.bins - 1;
            int step = 1;
            while (2 * step <= inner)
                step *= 2;
            int b = 0;
            for (; step > 0; step >>= 1)
                b = b + step <= inner && f.cd <= edge[b + step - 1] ? b + step : b;
            return b;
        }
        T phi = std::atan2(f.sd, f.cd);
        if (phi < T(0))
            phi += T(kTwoPi);
        return detail::floor_bin(phi, false, rd.bins, floor_width());
    }
    // What pdf() needs of the floor: its value in bin `bin` and its mass (the
    // same sums as azimuth_floor, without the running integral).
    void floor_at(const detail::PairRef<T> *pr, int np, bool az_ok, T raise, int bin, T &e,
                  T &mass) const noexcept {
        T eb[2 * kEnvelopeBinsPerPi];
        const int bins = floor_bins(pr, np, az_ok, raise, eb);
        e = mass = T(0);
        if (bins)
            floor_of_bins(eb, bins, bin, e, mass);
    }
    // The floor's bins (docs/sampling.md "The density"): e_b = max(0, -L_b)
    // (floor_lower_bounds) where the cell's azimuth is not proved (!az_ok),
    // plus the cell's zenith floor `raise`, which spreads the mass it adds
    // to the zenith density uniformly over phi_d. Returns their count (0:
    // no floor).
    int floor_bins(const detail::PairRef<T> *pr, int np, bool az_ok, T raise, T *eb) const
        noexcept {
        int bins = 0;
        if (!az_ok) {
            bins = floor_lower_bounds(pr, np, eb);
            for (int b = 0; b < bins; ++b)
                eb[b] = eb[b] < T(0) ? -eb[b] : T(0);
        }
        if (raise > T(0)) {
            if (!bins) {
                bins = t_->ringing().bins;
                std::fill(eb, eb + bins, T(0));
            }
            for (int b = 0; b < bins; ++b)
                eb[b] += raise;
        }
        return bins;
    }
    // floor_at from the bins (floor_bins, or azimuth_floor's Floor::e).
    void floor_of_bins(const T *eb, int bins, int bin, T &e, T &mass) const noexcept {
        T sum = T(0);
        for (int b = 0; b < bins; ++b)
            sum += eb[b];
        mass = (t_->ringing().symmetric ? T(2) : T(1)) * sum * floor_width();
        e = mass > T(0) ? eb[bin] : T(0);
    }

    // a_0 = g(mu_o) / 2 pi: the constant term of the azimuthal series.
    T constant_term(const detail::PairRef<T> *pr, int np, const detail::Incident<T> &z) const
        noexcept {
        return t_->f16() ? constant_term<uint16_t>(pr, np, z) : constant_term<float>(pr, np, z);
    }
    template <typename S>
    T constant_term(const detail::PairRef<T> *pr, int np, const detail::Incident<T> &z) const
        noexcept {
        // M_j = A[-j, j] (Table's marginal; its entries for j > K or j >= md
        // are zeros).
        if (z.nm > 1 && z.nm <= 8) {
            // From the marginal table, the pair's slot (the same floats as
            // its rows hold): one product of eight lanes per pair, as
            // blend_rows, instead of nm strided reads of the rows. Lanes from
            // nm on meet c2 = 0 (TableState::kRowPad keeps the last slot's reads
            // inside).
            using P = simd::pack8<T>;
            const P c2 = simd::load8t<T>(z.c2);
            P acc = simd::zero8<T>();
            for (int k = 0; k < np; ++k)
                acc += simd::splat8<T>(pr[k].w) *
                       (simd::load8<T>(t_->marginal(size_t(pr[k].index))) * c2);
            return simd::hsum8<T>(acc);
        }
        // Otherwise from the pair's own rows, which the series has just
        // brought into the cache.
        T a0 = T(0);
        for (int k = 0; k < np; ++k) {
            const detail::PairRef<T> &p = pr[k];
            if (p.K == 0) {
                // A cosine series (every pair of an isotropic table): the
                // j = 0 term alone, c2[0] = 1.
                a0 += p.w * (p.md > 0 ? T(as_float(p.template coeffs<S>()[0])) : T(0));
                continue;
            }
            const int nj = std::min(p.K + 1, p.md);
            T v = T(0);
            for (int j = 0; j < nj; ++j)
                v += T(as_float(p.template coeffs<S>()[(p.K - j) * p.md + j])) * z.c2[j];
            a0 += p.w * v;
        }
        return a0;
    }

    // The zenith floor of cell (z.seg, seg_o): 0 on a proved row.
    T zenith_raise(const detail::Incident<T> &z, int seg_o) const noexcept {
        return z.exact ? T(0) : T(t_->ringing().zenith_floor(z.seg, seg_o));
    }

    // The sampler's density (docs/sampling.md "The density"):
    //   p = (1 - eps) g'(mu_o) / rho * (h(phi_d) + e(phi_d)) / Z(mu_o) + eps / (4 pi),
    // g' = a_0 + f (f the cell's zenith floor, 0 where its marginal is
    // proved), rho the integral of g', e the azimuthal floor plus f,
    // Z = 2 pi a_0 + integral of e. Where both certificates hold (no ringing)
    // eps = 0, e = 0 and this is h / rho = F / rho, at the old cost.
    // `known_floor`: azimuth_floor of the same pairs and weights (sample()).
    T density(const detail::Incident<T> &z, const detail::PairRef<T> *pr, int np, int seg_o,
              const detail::Frame<T> &f, T h,
              const detail::Floor<T> *known_floor = nullptr) const noexcept {
        const T hp = h > T(0) ? h : T(0);
        T main = T(0);
        if (z.total > T(0)) {
            const bool az_ok = t_->ringing().azimuth_ok.cell(z.seg, seg_o);
            if (az_ok && z.exact) {
                main = hp / (T(kTwoPi) * z.total);
            } else {
                const T raise = zenith_raise(z, seg_o);
                const T a0 = constant_term(pr, np, z), g = a0 + raise;
                if (g > T(0)) {
                    T e = T(0), mass = T(0);
                    if (!az_ok || raise > T(0)) {
                        if (known_floor)
                            floor_of_bins(known_floor->e, known_floor->bins, floor_bin_of(f), e,
                                          mass);
                        else
                            floor_at(pr, np, az_ok, raise, floor_bin_of(f), e, mass);
                    }
                    // The sampler inverts the CDF of h + e (>= 0: e covers h's dips).
                    const T he = h + e;
                    main = he > T(0) ? (g / z.total) * he / (T(kTwoPi) * a0 + mass) : T(0);
                }
            }
        }
        return finite_or_zero((T(1) - z.eps) * main + z.eps * T(1.0 / (4.0 * kPi)));
    }
