// Members of detail::Kernels<T> (kernels.inl), included inside its class
// body: the walk over the up to 16 stored pairs that the Catmull-Rom
// weights blend around (mu_i, mu_o) (docs/representation.md section 2).

    // The non-zero weights and non-empty pairs around (mu_i, mu_o); seg_i,
    // seg_o receive the spline segments (the cell).
    // z, when given, receives the incident weights (for incident_weights).
    // `known`: the incident weights of mu_i, already computed (sample()).
    int collect(T mu_i, T mu_o, detail::PairRef<T> *out, int &K, int &md, int &seg_i,
                int &seg_o, detail::Incident<T> *z = nullptr,
                const detail::Incident<T> *known = nullptr) const noexcept {
        K = md = 0;
        int oi, oo;
        T wi[4], wo[4];
        if (known) {
            oi = known->off;
            for (int a = 0; a < 4; ++a)
                wi[a] = known->w[a];
        } else if (!weights(mu_i, oi, wi)) {
            return 0;
        }
        if (!weights(mu_o, oo, wo))
            return 0;
        if (z) {
            z->off = oi;
            for (int a = 0; a < 4; ++a)
                z->w[a] = wi[a];
        }
        seg_i = oi + 1;
        seg_o = oo + 1;
        return t_->f16() ? collect_pairs<uint16_t>(oi, oo, wi, wo, out, K, md)
                         : collect_pairs<float>(oi, oo, wi, wo, out, K, md);
    }
    // collect()'s walk over the pairs of the cell at node offsets oi, oo,
    // for coefficients stored as S.
    template <typename S>
    int collect_pairs(int oi, int oo, const T wi[4], const T wo[4], detail::PairRef<T> *out,
                      int &K, int &md) const noexcept {
        // The maxima stay in locals: K and md are references that the
        // stores to `out` could alias.
        const S *coeffs = coefficient_base<S>();
        int np = 0, kmax = 0, mdmax = 0;
        auto put = [&](size_t slot, const TableData::Pair &p, T w) FBSDF_INLINE_LAMBDA {
            prefetch(coeffs + p.offset);
            const int k = int(p.ms / 2), m = int(p.md);
            out[np++] = {coeffs + p.offset, k, m, int(slot), w};
            kmax = k > kmax ? k : kmax;
            mdmax = m > mdmax ? m : mdmax;
            return true;
        };
        walk_pairs(oi, oo, wi, wo, put);
        K = kmax;
        md = mdmax;
        return np;
    }
    // A hint to the cache to fetch the first coefficients of the sixteen
    // pairs of full cell (ki, ko) (segments; nothing elsewhere), which a
    // query reads next: on incoherent queries their loads, issued one pair
    // after the other as the series reaches them, are a large share of
    // eval; issued at once they overlap (docs/bench.md).
    void prefetch_cell(int ki, int ko) const noexcept {
        const int n = t_->node_count();
        if (ki >= 1 && ko >= 1 && ki + 2 < n && ko + 2 < n && t_->full_cell(ki, ko))
            prefetch_full_cell(ki, ko);
    }
    // The same for a cell the caller knows is full (cell_blocks > 0).
    void prefetch_full_cell(int ki, int ko) const noexcept {
        const State::RowSlots *rows = t_->row_slot_data();
        const TableData::Pair *pairs = t_->pair_slot_data();
        const bool half = t_->f16();
        const char *base = half ? static_cast<const char *>(static_cast<const void *>(
                                      coefficient_base<uint16_t>()))
                                : static_cast<const char *>(static_cast<const void *>(
                                      coefficient_base<float>()));
        const size_t size = half ? sizeof(uint16_t) : sizeof(float);
        for (int a = 0; a < 4; ++a) {
            const State::RowSlots r = rows[ki - 1 + a];
            const TableData::Pair *p = pairs + size_t(r.base) + size_t(ko - 1 - int(r.lo));
            for (int b = 0; b < 4; ++b)
                prefetch(base + size * p[b].offset);
        }
    }
    static void prefetch(const void *p) noexcept {
#if defined(__GNUC__) || defined(__clang__)
        __builtin_prefetch(p);
#else
        (void)p;
#endif
    }

    // visit(slot, pair, weight) for the non-empty pairs of the cell at node
    // offsets oi, oo with their weights wi[a] wo[b], in collect()'s order;
    // false as soon as a visit returns false.
    template <typename Visit>
    FBSDF_INLINE bool walk_pairs(int oi, int oo, const T wi[4], const T wo[4],
                                 Visit &&visit) const noexcept {
        // The neighbours in range: [a0, a1) x [b0, b1) (edge segments have
        // fewer than four).
        const int n = t_->node_count();
        const int a0 = std::max(0, -oi), a1 = std::min(4, n - oi);
        const int b0 = std::max(0, -oo), b1 = std::min(4, n - oo);
        // (Table pointers in locals: the visits' stores could alias the
        // table's vectors, whose data would be reloaded per pair.)
        const State::RowSlots *rows = t_->row_slot_data();
        const TableData::Pair *pairs = t_->pair_slot_data();
        if (a0 == 0 && a1 == 4 && b0 == 0 && b1 == 4 && t_->full_cell(oi + 1, oo + 1)) {
            // Most queries: the sixteen pairs in the walk's order, as
            // straight-line code with no branch per pair, the walk's branches
            // being a visible share of eval and pdf. Unlike the walk it keeps
            // a row whose weight is zero (mu_i at a node): its terms add
            // zeros, and testing the four weights costs every query more.
            for (int a = 0; a < 4; ++a) {
                const State::RowSlots r = rows[oi + a];
                const size_t first = size_t(r.base) + size_t(oo - int(r.lo));
                for (int b = 0; b < 4; ++b)
                    if (!visit(first + size_t(b), pairs[first + size_t(b)], wi[a] * wo[b]))
                        return false;
            }
            return true;
        }
        for (int a = a0; a < a1; ++a) {
            if (wi[a] == T(0))
                continue;
            // Row oi + a holds slots for o in [lo, hi] (an o outside is an
            // empty pair): the columns b in [c0, c1).
            const State::RowSlots r = rows[oi + a];
            const int c0 = std::max(b0, int(r.lo) - oo), c1 = std::min(b1, int(r.hi) - oo + 1);
            const size_t first = size_t(r.base) + size_t(oo + c0 - int(r.lo));
            for (int b = c0; b < c1; ++b) {
                // (A zero weight wo[b], at a node, is kept: it adds zeros,
                // and testing it costs every pair a float compare.)
                const size_t slot = first + size_t(b - c0);
                const TableData::Pair &p = pairs[slot];
                if (p.ms != 0 && !visit(slot, p, wi[a] * wo[b]))
                    return false;
            }
        }
        return true;
    }
