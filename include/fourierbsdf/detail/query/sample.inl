// detail::Kernels<T>::sample and its parts (kernels.inl): the defensive
// lobe, the two-step Fourier sampler (docs/representation.md section 3,
// docs/sampling.md), its retry at the ends of u1's range, and the grid
// sampler. Included after the class, inside the same namespace.

template <typename T>
template <typename V>
BSDFSample<T, V> Kernels<T>::sample(const V &wi, T u1, T u2) const noexcept {
    // The grid sampler (the default density) inlined here, the Fourier one
    // called: the grid's path then pays for one call's saved registers and
    // small frame, not for the Fourier sampler's frame of kilobytes.
    return g_ ? grid_sample(wi, u1, u2) : fourier_sampler(wi, u1, u2);
}

// wi's direction (direction()) and u1, u2 clamped to [0, kOneMinusEps];
// false where wi has none or u1 or u2 is NaN.
template <typename T>
template <typename V>
bool Kernels<T>::sample_inputs(const V &wi, T &u1, T &u2, double &z, double &cz,
                               double &sz) noexcept {
    if (!direction(wi, z, cz, sz) || !(u1 == u1) || !(u2 == u2))
        return false;
    const T one_minus = kOneMinusEps;
    // (No NaN is left: comparisons, not std::fmin / std::fmax, which are
    // library calls on the sampler's chain of dependent steps.)
    u1 = u1 > T(0) ? (u1 < one_minus ? u1 : one_minus) : T(0);
    u2 = u2 > T(0) ? (u2 < one_minus ? u2 : one_minus) : T(0);
    return true;
}

template <typename T>
template <typename V>
BSDFSample<T, V> Kernels<T>::fourier_sampler(const V &wi, T u1, T u2) const noexcept {
    BSDFSample<T, V> r;
    double z, cz, sz;
    if (!sample_inputs(wi, u1, u2, z, cz, sz))
        return r;
    detail::Frame<T> f;
    f.mu_i = T(detail::clamp1(z));
    f.ci = T(cz);
    f.si = T(sz);
    if (!(f.mu_i == f.mu_i) || !std::isfinite(f.ci) || !std::isfinite(f.si))
        return r;
    detail::Incident<T> zi;
    if (!incident(f.mu_i, f.ci, f.si, zi))
        return r;

    // Defensive lobe on incident segments whose marginal may ring: uniform
    // over the sphere, its density counted in pdf().
    const T eps = zi.eps;
    if (eps > T(0)) {
        if (u1 < eps)
            return sphere_sample(wi, z, u1 / eps, u2);
        const T v = (u1 - eps) / (T(1) - eps);
        u1 = v < kOneMinusEps ? v : kOneMinusEps;
    }
    const BSDFSample<T, V> r2 = fourier_sample(wi, z, cz, sz, f, zi, u1, u2);
    return r2.valid ? r2 : fourier_sample_edge(wi, z, cz, sz, f, zi, u1, u2);
}

// The defensive lobe's direction, uniform over the sphere (v, u2 in
// [0, 1)), with the value and density eval_pdf gives there.
template <typename T>
template <typename V>
BSDFSample<T, V> Kernels<T>::sphere_sample(const V &wi, double z, T v, T u2) const noexcept {
    BSDFSample<T, V> r;
    const T zo = T(1) - T(2) * v, so = std::sqrt(std::fmax(T(0), T(1) - zo * zo));
    const T ph = T(kTwoPi) * u2;
    V wo;
    wo.x = decltype(wo.x)(so * std::cos(ph));
    wo.y = decltype(wo.y)(so * std::sin(ph));
    wo.z = decltype(wo.z)(zo);
    r.wo = wo;
    if (!take_value(eval_pdf(wi, wo), r))
        return BSDFSample<T, V>();
    r.reflection = (zo > T(0) && z > 0.0) || (zo < T(0) && z < 0.0);
    return r;
}

// Rounding in the stored CDF (floats, blended with the spline's negative
// outer weights) leaves a sliver of mass, about 2e-8 of u1's range on
// rough_dielectric, beyond the last mu_o with azimuthal mass (next to a
// node where the table falls to zero, e.g. mu_o = 0 of a reflection-only
// table): there the zenith step lands where the pairs are empty or a_0 <= 0
// (docs/sampling.md, "The edge of the lobe"). A u1 that gives no direction
// takes the sample of the last u1 that does in a bisection between it and
// 0.5. So every u1 gives a direction when 0.5 does; the sliver's
// probability goes to one direction at the edge of the lobe.
template <typename T>
template <typename V>
BSDFSample<T, V> Kernels<T>::fourier_sample_edge(const V &wi, double z, double cz, double sz,
                                              const detail::Frame<T> &f,
                                              const detail::Incident<T> &zi, T u1,
                                              T u2) const noexcept {
    T good = T(0.5), bad = u1;
    if (bad == good)
        return BSDFSample<T, V>();
    BSDFSample<T, V> r = fourier_sample(wi, z, cz, sz, f, zi, good, u2);
    if (!r.valid)
        return r;
    // At most one step per bit of the mantissa: then good and bad are adjacent.
    for (int it = 0; it < std::numeric_limits<T>::digits; ++it) {
        const T mid = T(0.5) * (good + bad);
        if (mid == good || mid == bad)
            break;
        const BSDFSample<T, V> m = fourier_sample(wi, z, cz, sz, f, zi, mid, u2);
        if (m.valid) {
            good = mid;
            r = m;
        } else {
            bad = mid;
        }
    }
    return r;
}

template <typename T>
template <typename V>
BSDFSample<T, V> Kernels<T>::fourier_sample(const V &wi, double z, double cz, double sz,
                                         detail::Frame<T> f, const detail::Incident<T> &zi, T u1,
                                         T u2) const noexcept {
    BSDFSample<T, V> r;
    const T one_minus = kOneMinusEps;
    // Zenith: invert the CDF of the zenith density along mu_o.
    const float *nodes = t_->nodes();
    int lo = 0;
    T tt = T(0);
    if (!sample_zenith(zi, u1 * zi.total, lo, tt))
        return r;
    const T x0 = T(nodes[lo]), width = T(nodes[lo + 1]) - x0;
    f.mu_o = std::fmin(T(1), std::fmax(T(-1), x0 + tt * width));

    // Azimuth: the luminance series in phi_d at (mu_i, mu_o, phi_i), plus the
    // floor where the cell is not proved non-negative.
    detail::PairRef<T> pr[16];
    int K, md, seg_i, seg_o;
    const int np = collect(f.mu_i, f.mu_o, pr, K, md, seg_i, seg_o, nullptr, &zi);
    if (!np)
        return r;
    alignas(64) T re[kMaxOrderD + kMaxOrderS + 8], im[kMaxOrderD + kMaxOrderS + 8];
    const int nq8 = azimuth_series(pr, np, K, md, zi, re, im);
    const T a0 = re[0];
    const bool az_ok = t_->ringing().azimuth_ok.cell(zi.seg, seg_o);
    const T raise = zenith_raise(zi, seg_o);
    if (!(a0 + raise > T(0)))
        return r;
    detail::Floor<T> fl;
    if (!az_ok || raise > T(0))
        azimuth_floor(pr, np, az_ok, raise, fl);
    // An isotropic series is even: sample [0, pi] and mirror with half of u2.
    const bool sym = t_->ringing().symmetric;
    bool mirror = false;
    T u = u2;
    if (sym) {
        mirror = u2 >= T(0.5);
        u = std::fmin(mirror ? T(2) * u2 - T(1) : T(2) * u2, one_minus);
    }
    const T span = sym ? T(kPi) : T(kTwoPi);
    const T total = a0 * span + fl.integral(span);
    const T yt = u * total;
    const T tol = (sizeof(T) == 4 ? T(1e-6) : T(1e-11)) * total;
    const T *recip = t_->reciprocals<T>();
    // Bracket the root between two of 17 grid points (exact values of the
    // CDF there, see series_integral_points) and start Newton from the chord.
    constexpr int G = SeriesCdfPoints<T>::kPoints;
    alignas(64) T Hg[SeriesCdfPoints<T>::kLanes];
    series_integral_points(re, sym ? nullptr : im, recip, nq8, sym ? 1 : 2, Hg);
    const T step = span / T(G);
    int g = 0;
    while (g + 1 < G && Hg[g + 1] + fl.integral(T(g + 1) * step) <= yt)
        ++g;
    const T ca = Hg[g] + fl.integral(T(g) * step),
            cb = g + 1 < G ? Hg[g + 1] + fl.integral(T(g + 1) * step) : total;
    T a = T(g) * step, b = g + 1 < G ? T(g + 1) * step : span, h = a0;
    T phi = cb > ca ? a + (b - a) * std::min(T(1), std::max(T(0), (yt - ca) / (cb - ca)))
                    : T(0.5) * (a + b);
    double cph = 1.0, sph = 0.0;
    // Halley's step on H + floor integral - yt (the floor is constant within
    // a bin: its derivative there is h's): cubic convergence, fewer series
    // evaluations than Newton's. Bisection where the step is not defined.
    phi = detail::bracketed_root(
        a, b, phi, tol, T(4) * std::numeric_limits<T>::epsilon() * span, 64, [&](T x, T &next) {
            // (In T: a float query's azimuth and direction are floats, and
            // the float pair costs a third of the double one.)
            cph = double(std::cos(x));
            sph = double(std::sin(x));
            T H, dh;
            series_eval_cs(re, sym ? nullptr : im, recip, nq8, x, cph, sph, h, H, dh);
            const T val = h + fl.at(x), res = H + fl.integral(x) - yt;
            const T den = T(2) * val * val - res * dh;
            next = val > T(0) && den > T(0) ? x - T(2) * res * val / den
                                            : std::numeric_limits<T>::quiet_NaN();
            return res;
        });
    if (mirror)
        sph = -sph;

    // phi_o = phi_i + phi_d; wo is minus the table's outgoing direction. In
    // double, rounded once to V's type: |wo| is then 1 to within that
    // rounding, so that normalizing wo (below, and in pdf(wi, wo)) keeps
    // mu_o for most samples.
    const double co = cz * cph - sz * sph, so_ = sz * cph + cz * sph;
    const double mo = double(f.mu_o), sin_o = std::sqrt(std::fmax(0.0, 1.0 - mo * mo));
    r.wo.x = decltype(r.wo.x)(-sin_o * co);
    r.wo.y = decltype(r.wo.y)(-sin_o * so_);
    r.wo.z = decltype(r.wo.z)(-f.mu_o);
    // Value and density of the direction as returned (rounded to V's type):
    // exactly what eval(wi, wo) and pdf(wi, wo) give, so that MIS weights
    // computed either way agree.
    // The frame comes from directions(wi, wo), as in pdf(wi, wo). Its wi
    // lane equals direction(wi) above bit for bit, so the unit vector,
    // spline weights and zi are reused; unless the compiler contracted the
    // two differently into FMAs (a -mfma build): then the incident data is
    // computed anew, as pdf(wi, wo) does.
    // Where the returned direction keeps the sampled mu_o bit for bit (most
    // samples, see above), collect would return the pairs and
    // weights above again, and the floor is the one built above: only the
    // series is evaluated anew, at the returned azimuth.
    double zv, cv, sv, zw, cw, sw;
    EvalPdf<T> ep;
    if (directions(wi, r.wo, zv, cv, sv, zw, cw, sw)) {
        const detail::Frame<T> fo = direction_frame(zv, cv, sv, zw, cw, sw);
        ep = !(zv == z && cv == cz && sv == sz) ? eval_pdf_frame(fo)
             : fo.valid && fo.mu_o == f.mu_o
                 ? eval_pdf_pairs(fo, &zi, pr, np, K, md, seg_o, fl.bins > 0 ? &fl : nullptr)
                 : eval_pdf_frame(fo, &zi);
    }
    if (!take_value(ep, r))
        return BSDFSample<T, V>();
    // Signs, not the product: it underflows for a denormal wi.z.
    r.reflection = (f.mu_i > T(0) && f.mu_o < T(0)) || (f.mu_i < T(0) && f.mu_o > T(0));
    return r;
}

// The grid sampler: its defensive lobe, else a component by the mixture
// weights, then the component's mu_o bin, its phi_d bin and a uniform point
// of the bin (uniform in mu_o and phi_d is uniform in solid angle), for an
// isotropic grid mirrored to (pi, 2 pi) by half of u2. The returned
// direction's value and density come from eval() and pdf() at the
// direction as returned (docs/sampling.md, "The grid sampler").
template <typename T>
template <typename V>
BSDFSample<T, V> Kernels<T>::grid_sample(const V &wi, T u1, T u2) const noexcept {
    double z, cz, sz;
    if (!sample_inputs(wi, u1, u2, z, cz, sz))
        return BSDFSample<T, V>();
    // (No frame checks: direction() gave a finite z and a finite cosine and
    // sine of phi_i, |x| <= r and r > 0 at least the square root of the
    // smallest denormal.)
    const T eps = T(g_->defensive());
    if (u1 < eps)
        return sphere_sample(wi, z, u1 / eps, u2);
    {
        const T v = (u1 - eps) / (T(1) - eps);
        u1 = v < kOneMinusEps ? v : kOneMinusEps;
    }
    BSDFSample<T, V> r;
    const T mu_i = T(detail::clamp1(z));
    GridMix mx;
    if (!grid_mix(mu_i, T(cz), T(sz), mx))
        return r;
    // (u in double whatever T: clamped to the largest double below 1.)
    const double one_minus = 1.0 - 0x1p-53;
    double u = double(u1);
    // The component by its weight: the last takes what rounding leaves.
    int k = 0;
    while (k + 1 < mx.n && !(u < mx.w[k]))
        u -= mx.w[k++];
    const int i = mx.comp[k];
    const bool flip = mx.flip[k];
    u /= mx.w[k];
    u = std::min(std::max(u, 0.0), one_minus);
    const int nb = g_->outgoing_bins();
    const float *m = g_->marginal(i);
    // m[0] = 0 <= u < m[nb] = 1: the bin with m[jb] <= u < m[jb + 1] (never
    // one without mass).
    const uint32_t *guide = g_->marginal_guide(i);
    const int gk = int(u * Grid::kMarginalGuide);  // exact: G is a power of two
    const int g0 = int(guide[gk]);
    const int g1 = gk + 1 < Grid::kMarginalGuide ? int(guide[gk + 1]) : nb - 1;
    const int jb = g0 + grid_search(m + g0, g1 - g0 + 1, u);
    const uint32_t row = g_->row(i, jb);
    const int lb = Grid::row_bits(row);
    const double inv_w = g_->inv_bin_width(jb);
    if (!lb || !(inv_w > 0))
        return r;
    const double m0 = double(m[jb]), m1 = double(m[jb + 1]);
    const double fr = m1 > m0 ? std::min(1.0, std::max(0.0, (u - m0) / (m1 - m0))) : 0.5;
    const double mu_o = detail::clamp1(g_->bin_lower(jb) + fr / inv_w);
    // The value's pairs, fetched while the azimuth is sampled (wo's mu_o
    // rounds to about this one: at worst the hint misses a cell).
    prefetch_cell(mx.seg, t_->segment(T(mu_o)));

    const int B = 1 << lb;
    const uint16_t *c = g_->row_cdf(row);
    // Isotropic: [0, pi] mirrored by half of u2. Anisotropic: all of u2 over
    // [0, 2 pi). In the row's 16-bit units, below the last (a bin of no
    // units is then never picked).
    constexpr double unit = Grid::kPhiCdfUnit;
    const bool full = g_->full_circle(), mirror = !full && u2 >= T(0.5);
    const double v = std::min(
        (full ? double(u2) : mirror ? 2.0 * double(u2) - 1.0 : 2.0 * double(u2)) * unit,
        unit - 0x1p-20);
    const int b = grid_search(c, B, uint16_t(v));  // 0 <= v < 65535
    const double c0 = double(c[b]), c1 = b + 1 < B ? double(c[b + 1]) : unit;
    const double fr2 = c1 > c0 ? std::min(1.0, std::max(0.0, (v - c0) / (c1 - c0))) : 0.5;
    const double phi = (double(b) + fr2) * ((full ? kTwoPi : kPi) * grid_inv_pow2(lb));
    // cos and sin in T: a float query's direction is rounded to float anyway.
    const T tc = std::cos(T(phi)), ts = std::sin(T(phi));
    // (A mirrored component's phi_d is 2 pi - phi: sin changes sign.)
    const double cph = double(tc), sph = mirror != flip ? -double(ts) : double(ts);

    // wo is minus the table's outgoing direction, phi_o = phi_i + phi_d (as
    // in fourier_sample()).
    const double co = cz * cph - sz * sph, so_ = sz * cph + cz * sph;
    const double q = 1.0 - mu_o * mu_o, sin_o = std::sqrt(q > 0.0 ? q : 0.0);
    r.wo.x = decltype(r.wo.x)(-sin_o * co);
    r.wo.y = decltype(r.wo.y)(-sin_o * so_);
    r.wo.z = decltype(r.wo.z)(-mu_o);
    // What eval_pdf(wi, r.wo) gives. Its frame(wi, wo) is direction() of
    // each vector (directions() computes both lanes with direction()'s
    // operations, and no product is contracted: detail/fp_contract.hpp), so
    // wi's is z, cz, sz above, the frame's mu_i, ci, si are those above and
    // the mixture is mx: only wo's direction is new. wo is finite and of
    // length about 1 (mu_o and sin_o times a unit (co, so_)): direction()
    // takes its unscaled path there.
    double zw, cw, sw;
    direction_unscaled(double(r.wo.x), double(r.wo.y), double(r.wo.z), zw, cw, sw);
    if (!take_value(grid_eval_pdf(direction_frame<false>(z, cz, sz, zw, cw, sw), &mx), r))
        return BSDFSample<T, V>();
    r.reflection = (mu_i > T(0) && mu_o < 0.0) || (mu_i < T(0) && mu_o > 0.0);
    return r;
}
