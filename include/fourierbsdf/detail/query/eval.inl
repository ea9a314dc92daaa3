// Members of detail::Kernels<T> (kernels.inl), included inside its class
// body: value and density at a frame (eval, pdf, eval_pdf), the spline
// weights of a cosine, and the luminance rule of three-channel tables
// (docs/representation.md section 2).

    // segs: where not null, mu_i's and mu_o's spline segments as collect
    // found them (-1 where it found none), for the grid's density.
    // seg_i: f.mu_i's segment where the caller has it (the grid sampler).
    Spectrum<T> eval_frame(const detail::Frame<T> &f, int *segs = nullptr,
                           int seg_i = -1) const noexcept {
        int si = seg_i, so = -1;
        T raw[3] = {T(0), T(0), T(0)};
        if (!cosine_frame(f, si, so, raw)) {
            detail::PairRef<T> pr[16];
            int K, md;
            si = so = -1;
            const int np = f.valid ? collect(f.mu_i, f.mu_o, pr, K, md, si, so) : 0;
            if (np)
                series(pr, np, K, md, f, raw);
        }
        if (segs) {
            segs[0] = si;
            segs[1] = so;
        }
        return to_rgb(raw);
    }
    T pdf_frame(const detail::Frame<T> &f) const noexcept {
        if (g_)
            return f.valid ? grid_pdf(f) : T(0);
        detail::PairRef<T> pr[16];
        int K, md, si, so;
        detail::Incident<T> z;
        const int np = f.valid ? collect(f.mu_i, f.mu_o, pr, K, md, si, so, &z) : 0;
        if (!np)
            return f.valid ? lobe_only(f) : T(0);
        T h = T(0);
        series_channels<1>(pr, np, K, md, f, &h);
        if (!density_incident(f.ci, f.si, z))
            return T(0);
        return density(z, pr, np, so, f, h);
    }
    // `known`: the incident data of the same wi, already computed (sample()).
    EvalPdf<T> eval_pdf_frame(const detail::Frame<T> &f,
                              const detail::Incident<T> *known = nullptr) const noexcept {
        if (g_)
            return grid_eval_pdf(f);
        detail::PairRef<T> pr[16];
        int K, md, si, so;
        detail::Incident<T> z;
        const int np =
            f.valid ? collect(f.mu_i, f.mu_o, pr, K, md, si, so, known ? nullptr : &z, known) : 0;
        if (!np) {
            EvalPdf<T> r;
            r.pdf = f.valid ? lobe_only(f) : T(0);
            return r;
        }
        const detail::Incident<T> *zi = known ? known
                                        : density_incident(f.ci, f.si, z) ? &z
                                                                          : nullptr;
        return eval_pdf_pairs(f, zi, pr, np, K, md, so);
    }
    // Value and density at f from the pairs collect() gave for it; no
    // incident data (z = nullptr): density 0. `known_floor` as in density().
    EvalPdf<T> eval_pdf_pairs(const detail::Frame<T> &f, const detail::Incident<T> *z,
                              const detail::PairRef<T> *pr, int np, int K, int md, int so,
                              const detail::Floor<T> *known_floor = nullptr) const noexcept {
        EvalPdf<T> r;
        T raw[3] = {T(0), T(0), T(0)};
        series(pr, np, K, md, f, raw);
        r.value = to_rgb(raw);
        if (z)
            r.pdf = density(*z, pr, np, so, f, raw[0], known_floor);
        return r;
    }

    // Spline weights of x on the table's nodes (TableState::segment finds the
    // segment without a binary search, TableState::spline_scales its scales: no
    // division). k: x's segment where the caller has it.
    bool weights(T x, int &off, T w[4], int k = -1) const noexcept {
        if (k < 0)
            k = t_->segment(x);
        if (k < 0)
            return false;
        catmull_rom_segment_weights(t_->nodes(), t_->node_count(), k, x, t_->spline_scales<T>()[k],
                                    off, w);
        return true;
    }

    // Where no pair is stored (F = 0) only the defensive lobe has density.
    T lobe_only(const detail::Frame<T> &f) const noexcept {
        int off;
        T w[4];
        if (!weights(f.mu_i, off, w) || t_->ringing().marginal_row_ok[size_t(off + 1)])
            return T(0);
        detail::Incident<T> z;
        return incident(f.mu_i, f.ci, f.si, z) ? z.eps * T(1.0 / (4.0 * kPi)) : T(0);
    }

    static T finite_or_zero(T p) noexcept { return std::isfinite(p) && p > T(0) ? p : T(0); }

    // Luminance rule of docs/representation.md section 2: Y <= 0 gives black,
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
