// Members of detail::Kernels<T> (kernels.inl), included inside its class
// body: the mapping from the API's directions to the table's coordinates
// (docs/api.md "Table convention", docs/representation.md section 5), the one
// every query uses: mu_i = wi.z, mu_o = -wo.z, and the cosine and sine of
// phi_i and of phi_d = phi(-wo) - phi(wi) without a trig call.

    template <typename V>
    static detail::Frame<T> frame(const V &wi, const V &wo) noexcept {
        double zi, ci, si, zo, co, so;
        if (!directions(wi, wo, zi, ci, si, zo, co, so))
            return detail::Frame<T>();
        // (directions() gives finite values or false: no checks.)
        return direction_frame<false>(zi, ci, si, zo, co, so);
    }
    // direction() of wi and wo, the square roots and divisions of both in
    // the two lanes of one register where no component needs scaling: the
    // same operations lane by lane, so the same results bit for bit, at half
    // the divider's time.
    template <typename V>
    static bool directions(const V &wi, const V &wo, double &zi, double &ci, double &si,
                           double &zo, double &co, double &so) noexcept {
#if defined(__SSE2__)
        const double xi = double(wi.x), yi = double(wi.y), wzi = double(wi.z);
        const double xo = double(wo.x), yo = double(wo.y), wzo = double(wo.z);
        const double mi = std::fabs(xi) + std::fabs(yi) + std::fabs(wzi),
                     mo = std::fabs(xo) + std::fabs(yo) + std::fabs(wzo);
        // Both sums in [2^-498, 2^499] (false for NaN and Inf): then each
        // vector's largest component is in [2^-500, 2^500], where direction()
        // takes its unscaled path, which this is lane by lane.
        if (mi >= 0x1p-498 && mi <= 0x1p499 && mo >= 0x1p-498 && mo <= 0x1p499) {
            const __m128d x = _mm_set_pd(xo, xi), y = _mm_set_pd(yo, yi), w = _mm_set_pd(wzo, wzi);
            const __m128d q = _mm_add_pd(_mm_mul_pd(x, x), _mm_mul_pd(y, y));
            const __m128d r = _mm_sqrt_pd(q);
            const __m128d z = _mm_div_pd(w, _mm_sqrt_pd(_mm_add_pd(q, _mm_mul_pd(w, w))));
            const __m128d inv = _mm_div_pd(_mm_set1_pd(1.0), r);
            double rr[2], zz[2], ii[2];
            _mm_storeu_pd(rr, r);
            _mm_storeu_pd(zz, z);
            _mm_storeu_pd(ii, inv);
            const double inv_i = rr[0] > 0 ? ii[0] : 0.0, inv_o = rr[1] > 0 ? ii[1] : 0.0;
            zi = zz[0];
            zo = zz[1];
            ci = rr[0] > 0 ? xi * inv_i : 1.0;
            co = rr[1] > 0 ? xo * inv_o : 1.0;
            si = yi * inv_i;
            so = yo * inv_o;
            return true;
        }
#endif
        return direction(wi, zi, ci, si) && direction(wo, zo, co, so);
    }
    // The frame of two directions given as direction() gives them. Checked
    // false: the caller knows all six finite (direction() gave them), so
    // valid holds without the tests (|ci|, |si|, |co|, |so| are about 1 at
    // most, and so are cd, sd).
    template <bool Checked = true>
    static detail::Frame<T> direction_frame(double zi, double ci, double si, double zo, double co,
                                            double so) noexcept {
        detail::Frame<T> f;
        f.mu_i = T(detail::clamp1(zi));
        f.mu_o = T(detail::clamp1(-zo));
        // phi_d = phi_o - phi_i with phi_o the azimuth of -wo. In double:
        // cos / sin of phi_d from float products would lose digits that a
        // high-order series amplifies.
        co = -co;
        so = -so;
        f.ci = T(ci);
        f.si = T(si);
        f.cd = T(co * ci + so * si);
        f.sd = T(so * ci - co * si);
        f.valid = !Checked || (f.mu_i == f.mu_i && f.mu_o == f.mu_o && std::isfinite(f.cd) &&
                               std::isfinite(f.sd) && std::isfinite(ci) && std::isfinite(si));
        return f;
    }
    // The z component of v / |v| and the cosine and sine of v's azimuth (1
    // and 0 on the pole, as atan2(0, 0)), in double; false for a
    // zero-length, NaN or infinite v. The three come from the components by
    // independent square roots and divisions (short dependency chains).
    // Vectors of very small (< 2^-500) or large (> 2^500) components are
    // scaled by their largest first, so that the squares neither underflow
    // nor overflow.
    template <typename V>
    static bool direction(const V &v, double &z, double &c, double &s) noexcept {
        double x = double(v.x), y = double(v.y), w = double(v.z);
        // (NaN fails every comparison: test the components themselves.)
        if (!(x == x && y == y && w == w))
            return false;
        // Plain comparisons, not std::fmax: without -ffinite-math-only that
        // is a library call, and no NaN is left here.
        const double ax = std::fabs(x), ay = std::fabs(y), az = std::fabs(w);
        const double myz = ay > az ? ay : az, m = ax > myz ? ax : myz;
        if (!(m > 0.0 && m <= std::numeric_limits<double>::max()))
            return false;
        if (!(m >= 0x1p-500 && m <= 0x1p500)) {
            const double k = 1.0 / m;
            x *= k;
            y *= k;
            w *= k;
        }
        direction_unscaled(x, y, w, z, c, s);
        return true;
    }
    // direction()'s arithmetic for (x, y, w) finite, its largest component
    // in [2^-500, 2^500] (no scaling): what direction() gives for such a
    // vector, without its tests (the grid sampler's wo, of length about 1).
    static void direction_unscaled(double x, double y, double w, double &z, double &c,
                                   double &s) noexcept {
        const double q = x * x + y * y, r = std::sqrt(q), inv_r = r > 0 ? 1.0 / r : 0.0;
        z = w / std::sqrt(q + w * w);
        c = r > 0 ? x * inv_r : 1.0;
        s = y * inv_r;
    }

    static detail::Frame<T> angle_frame(T mu_i, T phi_i, T mu_o, T phi_o) noexcept {
        detail::Frame<T> f;
        f.mu_i = mu_i;
        f.mu_o = mu_o;
        f.ci = std::cos(phi_i);
        f.si = std::sin(phi_i);
        f.cd = std::cos(phi_o - phi_i);
        f.sd = std::sin(phi_o - phi_i);
        f.valid = mu_i == mu_i && mu_o == mu_o && std::isfinite(f.cd) && std::isfinite(f.sd) &&
                  std::isfinite(f.ci);
        return f;
    }
