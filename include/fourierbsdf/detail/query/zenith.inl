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
    // node values, end derivatives, width, and whether the cell is proved
    // non-negative (then the signed integral is the positive one).
    struct Segment {
        T f0, f1, d0, d1, width;
        bool proved;
    };
    // The marginal at the last four nodes read, node o in slot o mod 4:
    // consecutive unproved cells k, k + 1 share three of their four nodes,
    // and on an anisotropic table each node is a blend of 4 x nm entries
    // (on an isotropic one, nm = 1, four products: the callers pass no
    // cache there). The same values as marginal_at, so the same bits.
    struct NodeValues {
        int o[4] = {-1, -1, -1, -1};
        T g[4];
    };
    Segment zenith_segment(const detail::Incident<T> &z, int k,
                           NodeValues *known = nullptr) const noexcept {
        const int n = t_->node_count();
        const float *nodes = t_->nodes();
        auto g = [&](int o) {
            if (!known)
                return marginal_at(z, o);
            const int slot = o & 3;
            if (known->o[slot] != o) {
                known->o[slot] = o;
                known->g[slot] = marginal_at(z, o);
            }
            return known->g[slot];
        };
        Segment s;
        s.width = T(nodes[k + 1]) - T(nodes[k]);
        s.f0 = g(k);
        s.f1 = g(k + 1);
        catmull_rom_derivatives<T>(nodes, n, k, g, s.f0, s.f1, s.d0, s.d1);
        s.proved = t_->ringing().marginal_ok.cell(z.seg, k);
        return s;
    }
    // A zenith cell not proved non-negative: the integral of max(0, g) over
    // it (exact, cubic roots) and its difference to the signed integral that
    // the CDF table holds.
    struct UnprovedCell {
        Segment s;
        PositiveCubic<T> pc;
        T pos, corr;
    };
    UnprovedCell unproved_cell(const detail::Incident<T> &z, int k,
                               NodeValues *known = nullptr) const noexcept {
        UnprovedCell c;
        c.s = zenith_segment(z, k, known);
        c.pc = positive_cubic(c.s.f0, c.s.f1, c.s.d0, c.s.d1);
        c.pos = c.pc.total * c.s.width;
        c.corr = c.pos - hermite_segment_integral(c.s.f0, c.s.f1, c.s.d0, c.s.d1, c.s.width);
        return c;
    }
    // The first unproved cells of a row as incident_weights computed them,
    // for sample_zenith, which walks the same list from its start: on a
    // table whose marginal rings the cubic roots of a cell are most of its
    // cost, and the sampler would find them again (the same values).
    // (Raw bytes: the grid sampler's sample() declares one too and should
    // not pay for initializing it.)
    static constexpr int kKeptCells = 16;
    struct KeptCells {
        int count = 0;
        alignas(UnprovedCell) unsigned char bytes[kKeptCells * sizeof(UnprovedCell)];
        void put(const UnprovedCell &c) noexcept {
            std::memcpy(bytes + size_t(count++) * sizeof c, &c, sizeof c);
        }
        UnprovedCell get(int at) const noexcept {
            UnprovedCell c;
            std::memcpy(&c, bytes + size_t(at) * sizeof c, sizeof c);
            return c;
        }
    };

    // Zenith step (docs/representation.md section 3.1, docs/sampling.md): the node segment
    // and the parameter t in it where the CDF of max(0, g) reaches target.
    // That CDF at node o is P(o) = S(o) + the corrections of the unproved
    // cells before o (S: the signed table), so between unproved cells it is a
    // binary search on the table, and inside one the inversion of its cubic.
    // `kept`: incident_weights' cells of z's row (nullptr: computed here).
    bool sample_zenith(const detail::Incident<T> &z, T target, int &seg, T &t,
                       const KeptCells *kept = nullptr) const noexcept {
        const int n = t_->node_count();
        T corr = T(0), dens;
        int start = 0, stop = n - 1;  // the proved stretch [start, stop] holding target
        NodeValues known, *const cache = z.nm > 1 ? &known : nullptr;
        if (!z.exact) {
            const uint16_t *cell, *last;
            t_->ringing().unproved(z.seg, cell, last);
            for (int at = 0; cell != last; ++cell, ++at) {
                const int k = *cell;
                const T pk = cdf_at(z, k) + corr;
                if (target < pk && k > start) {
                    stop = k;  // in the proved stretch [start, k]
                    break;
                }
                const UnprovedCell c =
                    kept && at < kept->count ? kept->get(at) : unproved_cell(z, k, cache);
                // (target < pk with k == start: rounding between the two sums.)
                if (target < pk + c.pos || k + 2 == n) {
                    if (!(c.pos > T(0)))
                        return false;
                    seg = k;
                    const T y = std::min(c.pc.total, std::max(T(0), (target - pk) / c.s.width));
                    t = invert_positive_cubic(c.pc, y, dens);
                    return true;
                }
                corr += c.corr;
                start = k + 1;
            }
        }
        // Invariant P(lo) <= target < P(hi): it holds without monotonicity,
        // so the segment found carries the target.
        const T y = target - corr;
        int lo = start, hi = stop;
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
        const Segment s = zenith_segment(z, lo, cache);
        seg = lo;
        t = s.width > T(0) ? invert_hermite_integral(s.f0, s.f1, s.d0, s.d1,
                                                     (y - p_lo) / s.width, dens)
                           : T(0);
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
    // Incident-side data of the density. On a mu_i segment whose marginal is
    // proved non-negative the CDF table gives the normaliser directly;
    // otherwise it is the sum over segments of the integral of max(0, g)
    // (exact per segment, cubic roots), and a defensive lobe is mixed in.
    // `kept`: where not null, receives the first unproved cells (sample()).
    bool incident(T mu_i, T ci, T si, detail::Incident<T> &z,
                  KeptCells *kept = nullptr) const noexcept {
        return weights(mu_i, z.off, z.w) && incident_weights(ci, si, z, kept);
    }
    // The same with z.off, z.w already set (collect() found them).
    bool incident_weights(T ci, T si, detail::Incident<T> &z,
                          KeptCells *kept = nullptr) const noexcept {
        z.seg = z.off + 1;
        z.nm = marginal_cosines(ci, si, z.c2, z.s2);
        z.exact = t_->ringing().marginal_row_ok[size_t(z.seg)] != 0;
        // Signed CDF table, plus the positive-part correction of each cell
        // not proved non-negative (few per row): O(unproved cells), not O(n).
        set_incident_rows(z);
        z.eps = T(0);
        if (!z.exact) {
            const uint16_t *cell, *last;
            t_->ringing().unproved(z.seg, cell, last);
            NodeValues known, *const cache = z.nm > 1 ? &known : nullptr;
            for (; cell != last; ++cell) {
                const UnprovedCell c = unproved_cell(z, *cell, cache);
                if (kept && kept->count < kKeptCells)
                    kept->put(c);
                z.total += c.corr;
            }
            z.eps = T(detail::kDefensiveFraction);
        }
        if (!(z.total > T(0)) || !std::isfinite(z.total)) {
            z.total = T(0);
            if (!z.exact)
                z.eps = T(1);  // nothing to sample from g+: the lobe only
        }
        return z.total > T(0) || z.eps > T(0);
    }
