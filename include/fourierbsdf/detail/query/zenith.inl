// Members of detail::Kernels<T> (kernels.inl), included inside its class
// body: the marginal g(mu_o) and its CDF at an incident direction, and the
// zenith step of sample() (docs/representation.md section 3.1,
// docs/sampling.md).

    // cos, sin(2 j phi_i), j = 0..K: the marginal is a cosine series in 2 phi_i.
    int marginal_cosines(T ci, T si, T *c2, T *s2) const noexcept {
        const int nm = t_->marginal_orders();
        c2[0] = T(1);
        s2[0] = T(0);
        if (nm > 1)
            multiples_cs(double(ci) * double(ci) - double(si) * double(si),
                         2.0 * double(si) * double(ci), nm - 1, c2, s2);
        for (int j = nm; j < 8; ++j)
            c2[j] = s2[j] = T(0);  // blend_rows reads eight
        return nm;
    }
    // The signed CDF S(o) and the marginal g(o) / 2 pi at the incident
    // direction z (incident_weights set its rows): sum_k w_k sum_j c2_j row_k[o][j].
    static T blend_rows(const detail::Incident<T> &z, const float *const rows[4], int o) noexcept {
        T sum = T(0);
        if (z.nm == 1) {
            // An isotropic table: one entry per node pair, no loop over j
            // (whose vectorized set-up costs more than the blend).
            for (int k = 0; k < 4; ++k) {
                const int c_o = o < z.lo[k] ? z.lo[k] : (o > z.hi[k] ? z.hi[k] : o);
                sum += z.wz[k] * T(rows[k][c_o - z.lo[k]]);
            }
            return sum;
        }
        if (z.nm <= 8) {
            // The row's entries and those after it (TableState::kRowPad keeps the
            // last row's eight reads inside), times c2 (zero from nm on):
            // one product per row instead of a serial sum over j.
            using P = simd::pack8<T>;
            const P c2 = simd::load8t<T>(z.c2);
            P acc = simd::zero8<T>();
            for (int k = 0; k < 4; ++k) {
                const int c_o = o < z.lo[k] ? z.lo[k] : (o > z.hi[k] ? z.hi[k] : o);
                const float *c = rows[k] + size_t(c_o - z.lo[k]) * size_t(z.nm);
                acc += simd::splat8<T>(z.wz[k]) * (simd::load8<T>(c) * c2);
            }
            return simd::hsum8<T>(acc);
        }
        for (int k = 0; k < 4; ++k) {
            const int c_o = o < z.lo[k] ? z.lo[k] : (o > z.hi[k] ? z.hi[k] : o);
            const float *c = rows[k] + size_t(c_o - z.lo[k]) * size_t(z.nm);
            T v = T(c[0]);
            for (int j = 1; j < z.nm; ++j)
                v += T(c[j]) * z.c2[j];
            sum += z.wz[k] * v;
        }
        return sum;
    }
    T cdf_at(const detail::Incident<T> &z, int o) const noexcept { return blend_rows(z, z.cdf, o); }
    T marginal_at(const detail::Incident<T> &z, int o) const noexcept {
        return blend_rows(z, z.marg, o);
    }

    // The zenith segment k of the marginal at the incident direction z:
    // node values, end derivatives (per unit of the segment's parameter) and width.
    struct Segment {
        T f0, f1, d0, d1, width;
    };
    Segment zenith_segment(const detail::Incident<T> &z, int k) const noexcept {
        const int n = t_->node_count();
        const float *nodes = t_->nodes();
        auto g = [&](int o) { return marginal_at(z, o); };
        Segment s;
        s.width = T(nodes[k + 1]) - T(nodes[k]);
        s.f0 = g(k);
        s.f1 = g(k + 1);
        catmull_rom_derivatives<T>(nodes, n, k, g, s.f0, s.f1, s.d0, s.d1);
        return s;
    }
    // Zenith step (docs/representation.md section 3.1, docs/sampling.md "The
    // density"): the node segment and the parameter t in it where the CDF of
    // the zenith density reaches target. That density is g, plus the floor
    // f_c on each cell c not proved non-negative (g + f_c >= 0 there), so its
    // CDF at node o is S(o) (the signed table) plus the floors' mass of the
    // unproved cells before o (RingingData::floor_cum): a binary search over
    // the row's unproved cells for the last that starts at or below target,
    // then within that cell (the inversion of its cubic, raised by f_c) or
    // on the table in the proved stretch after it.
    bool sample_zenith(const detail::Incident<T> &z, T target, int &seg, T &t) const noexcept {
        const int n = t_->node_count();
        T corr = T(0), dens;
        int start = 0, stop = n - 1;  // the stretch [start, stop] holding target
        T raise = T(0);               // the floor of the cell found
        bool in_cell = false;
        if (!z.exact) {
            const RingingData &rd = t_->ringing();
            const uint16_t *cell, *last;
            rd.unproved(z.seg, cell, last);
            const int count = int(last - cell);
            const float *cum = rd.floor_cum(z.seg), *floor = rd.floors(z.seg);
            // j: the first unproved cell that starts above target (count: none).
            int j = 0, len = count;
            while (len > 0) {
                const int half = len >> 1;
                if (target < cdf_at(z, cell[j + half]) + T(cum[j + half])) {
                    len = half;
                } else {
                    j += half + 1;
                    len -= half + 1;
                }
            }
            stop = j < count ? int(cell[j]) : n - 1;
            if (j > 0) {
                // Target at or past cell j - 1's start: in it, or after it.
                const int k = cell[j - 1];
                if (target < cdf_at(z, k + 1) + T(cum[j]) || k + 2 == n || k + 1 >= stop) {
                    start = k;
                    corr = T(cum[j - 1]);
                    raise = T(floor[j - 1]);
                    in_cell = true;
                } else {
                    start = k + 1;
                    corr = T(cum[j]);
                }
            } else if (stop == 0) {
                // (Below the first cell's start, which is node 0: rounding.)
                raise = T(floor[0]);
                in_cell = true;
            }
        }
        // Invariant P(lo) <= target < P(hi): it holds without monotonicity,
        // so the segment found carries the target.
        const T y = target - corr;
        int lo = start, hi = in_cell ? start + 1 : stop;
        if (!(hi > lo))
            return false;
        T p_lo = T(0);  // cdf_at(z, lo), kept from the probe that moved lo up
        while (hi - lo > 1) {
            const int mid = (lo + hi) >> 1;
            const T p = cdf_at(z, mid);
            if (p > y) {
                hi = mid;
            } else {
                lo = mid;
                p_lo = p;
            }
        }
        if (lo == start)
            p_lo = cdf_at(z, lo);
        const Segment s = zenith_segment(z, lo);
        seg = lo;
        // The cell's density g + f_c is the Hermite cubic of the raised node
        // values (the derivatives unchanged).
        const T f0 = s.f0 + raise, f1 = s.f1 + raise;
        if (!(s.width > T(0))) {
            t = T(0);
            return true;
        }
        T yn = (y - p_lo) / s.width;
        if (in_cell) {
            T whole, value;
            hermite_eval_integral(f0, f1, s.d0, s.d1, T(1), value, whole);
            if (!(whole > T(0)))
                return false;
            yn = std::min(whole, std::max(T(0), yn));
        }
        t = invert_hermite_integral(f0, f1, s.d0, s.d1, yn, dens);
        return true;
    }

    // z.wz, the four rows that cdf_at and marginal_at blend, and z.total, the
    // signed CDF at the last node.
    void set_incident_rows(detail::Incident<T> &z) const noexcept {
        const int n = t_->node_count();
        const State::RowSlots *rs = t_->row_slot_data();
        for (int k = 0; k < 4; ++k) {
            const int i = std::min(n - 1, std::max(0, z.off + k));
            const State::RowSlots r = rs[i];
            z.wz[k] = z.off + k == i ? z.w[k] : T(0);
            z.cdf[k] = t_->cdf(size_t(r.base));
            z.marg[k] = t_->marginal(size_t(r.base));
            z.lo[k] = r.lo;
            z.hi[k] = r.hi;
        }
        z.total = z.nm == 1 ? isotropic_total(z.off, z.w) : cdf_at(z, n - 1);
    }
    // cdf_at(z, last node) of an isotropic table, from the nodes' totals
    // (TableState::row_totals): the same products summed in the same order.
    T isotropic_total(int off, const T w[4]) const noexcept {
        const int n = t_->node_count();
        const float *tot = t_->row_totals();
        T sum = T(0);
        for (int k = 0; k < 4; ++k) {
            const int i = std::min(n - 1, std::max(0, off + k));
            sum += (off + k == i ? w[k] : T(0)) * T(tot[i]);
        }
        return sum;
    }

    // incident_weights for density() alone (pdf, eval_pdf): on an isotropic
    // table's segment proved non-negative that is the normaliser, four
    // products; the rows and cosines that only the sampler reads are left
    // unset. The same z.total, exact and eps as incident_weights.
    bool density_incident(T ci, T si, detail::Incident<T> &z) const noexcept {
        z.seg = z.off + 1;
        if (t_->marginal_orders() != 1 || !t_->ringing().marginal_row_ok[size_t(z.seg)])
            return incident_weights(ci, si, z);
        z.exact = true;
        z.eps = T(0);
        z.total = isotropic_total(z.off, z.w);
        if (!(z.total > T(0)) || !std::isfinite(z.total))
            z.total = T(0);
        return z.total > T(0);
    }
    // Incident-side data of the density. The normaliser is the CDF table's
    // total, plus on a mu_i segment whose marginal is not proved
    // non-negative the mass of its cells' zenith floors (a constant of the
    // segment), and a defensive lobe is mixed in there.
    bool incident(T mu_i, T ci, T si, detail::Incident<T> &z) const noexcept {
        return weights(mu_i, z.off, z.w) && incident_weights(ci, si, z);
    }
    // The same with z.off, z.w already set (collect() found them).
    bool incident_weights(T ci, T si, detail::Incident<T> &z) const noexcept {
        z.seg = z.off + 1;
        z.nm = marginal_cosines(ci, si, z.c2, z.s2);
        z.exact = t_->ringing().marginal_row_ok[size_t(z.seg)] != 0;
        set_incident_rows(z);
        z.eps = T(0);
        if (!z.exact) {
            z.total += T(t_->ringing().row_floor_mass(z.seg));
            z.eps = T(detail::kDefensiveFraction);
        }
        if (!(z.total > T(0)) || !std::isfinite(z.total)) {
            z.total = T(0);
            if (!z.exact)
                z.eps = T(1);  // nothing to sample from g+: the lobe only
        }
        return z.total > T(0) || z.eps > T(0);
    }
