// Members of detail::Kernels<T> (kernels.inl), included inside its class
// body: the density of the opt-in grid sampler (sampling_grid.hpp,
// docs/sampling.md "The grid sampler"): its mixture at an incident
// direction, the bins of a direction, pdf and eval_pdf.

    // The grid sampler (sampling_grid.hpp, docs/sampling.md "The grid
    // sampler"): its mixture at an incident direction, the components with a
    // weight above zero, weights summing to 1; false where none has one.
    // Over incident nodes k, k + 1 of mu_i's segment, linear in mu_i (t);
    // on an anisotropic grid also over phi_i nodes q, q + 1 (cyclic, spacing
    // pi / P), bilinear. Components without density are dropped and the rest
    // scaled up. sample() and pdf() call it with the same mu_i, cos phi_i,
    // sin phi_i (those of the frame).
    // Entries n and on are not set (a query builds one per call: no stores
    // for entries that grid_mix does not fill).
    struct GridMix {
        int n = 0;
        int seg = -1;  // mu_i's spline segment
        int comp[4];
        double w[4];
        // The stored component read at 2 pi - phi_d (GridData::component).
        bool flip[4];
    };
    // k: mu_i's segment where the caller has it (-1: look it up). (Forced
    // inline: a call would save and restore six registers on a path of a
    // hundred instructions.)
    FBSDF_INLINE bool grid_mix(T mu_i, T ci, T si, GridMix &mx, int k = -1) const noexcept {
        mx.n = 0;
        if (k < 0)
            k = t_->segment(mu_i);
        if (k < 0)
            return false;
        mx.seg = k;
        const double x = (double(mu_i) - double(t_->nodes()[k])) *
                         t_->spline_scales<double>()[k].inv_width;
        const double tt = std::min(1.0, std::max(0.0, x));
        if (!g_->full_circle()) {
            const bool ok0 = g_->node_ok(k), ok1 = g_->node_ok(k + 1);
            // A node without density leaves the whole weight to the other,
            // but where mu_i sits on it (t = 0 or 1) there is none (F+ = 0
            // there).
            if (!((ok0 && tt < 1.0) || (ok1 && tt > 0.0)))
                return false;
            const double a0 = ok0 ? (ok1 ? 1.0 - tt : 1.0) : 0.0;
            const double a1 = ok1 ? (ok0 ? tt : 1.0) : 0.0;
            if (a0 > 0) {
                mx.comp[mx.n] = k;
                mx.flip[mx.n] = false;
                mx.w[mx.n++] = a0;
            }
            if (a1 > 0) {
                mx.comp[mx.n] = k + 1;
                mx.flip[mx.n] = false;
                mx.w[mx.n++] = a1;
            }
            return mx.n > 0;
        }
        const int P = g_->phi_i_nodes();
        // phi_i modulo pi in units of the phi_i nodes' spacing.
        double u = grid_phi_mod_pi(double(si), double(ci)) * (P / kPi);
        if (!(u == u))
            return false;
        u -= P * std::floor(u / P);
        const double fq = std::floor(u);
        const double tp = std::min(1.0, std::max(0.0, u - fq));
        const int q0 = std::min(P - 1, std::max(0, int(fq))), q1 = q0 + 1 < P ? q0 + 1 : 0;
        const int cs[4] = {g_->component(k, q0), g_->component(k, q1), g_->component(k + 1, q0),
                           g_->component(k + 1, q1)};
        const bool fl[2] = {g_->mirrored(q0), g_->mirrored(q1)};
        const double ws[4] = {(1 - tt) * (1 - tp), (1 - tt) * tp, tt * (1 - tp), tt * tp};
        double sum = 0.0;
        for (int c = 0; c < 4; ++c)
            if (ws[c] > 0 && g_->node_ok(cs[c])) {
                mx.comp[mx.n] = cs[c];
                mx.flip[mx.n] = fl[c & 1];
                mx.w[mx.n++] = ws[c];
                sum += ws[c];
            }
        if (!(sum > 0))
            return false;
        for (int c = 0; c < mx.n; ++c)
            mx.w[c] /= sum;
        return true;
    }
    // Component i's density per unit solid angle in mu_o bin jb, azimuth
    // phi in [0, pi] (isotropic) or [0, 2 pi) (anisotropic): bin masses as
    // differences of the cumulative floats and 16-bit units (exact in
    // double, and the sampler picks a bin with exactly that probability)
    // over the bin's solid angle (w / S) (2 pi / B).
    double grid_node_pdf(int i, int jb, double phi) const noexcept {
        const uint32_t row = g_->row(i, jb);
        const int lb = Grid::row_bits(row);
        if (!lb)
            return 0.0;
        const int B = 1 << lb;
        const bool full = g_->full_circle();
        const double bins = double(B) * (full ? 1.0 / kTwoPi : 1.0 / kPi);
        const int b = std::min(B - 1, std::max(0, int(phi * bins)));
        const float *m = g_->marginal(i);
        const uint16_t *c = g_->row_cdf(row);
        constexpr double unit = Grid::kPhiCdfUnit;
        const double pm = double(m[jb + 1]) - double(m[jb]);
        const double pb = ((b + 1 < B ? double(c[b + 1]) : unit) - double(c[b])) * (1.0 / unit);
        // A bin spans 2 pi / B of azimuth either way (an isotropic one in two
        // mirrored halves).
        return pm * pb * g_->inv_bin_width(jb) * (double(B) * (1.0 / kTwoPi));
    }
    // last_not_above (detail/math/spline.hpp) on the grid's cumulative masses, the same
    // index: the binary search stops at a window of 32 and counts the
    // window's entries not above x, a loop without a dependent load per step
    // that the compiler vectorizes. a[0 .. n-1] non-decreasing, a[0] <= x;
    // X double for the marginal's floats, uint16_t for a row's 16-bit
    // units (v in [0, 65535) is below a unit count exactly where uint16_t(v)
    // is): a row's window is then compared and counted in 16 bits, sixteen
    // entries to a 128-bit register instead of four.
    template <typename A, typename X>
    static int grid_search(const A *a, int n, X x) noexcept {
        int base = 0, len = n;
        while (len > 32) {
            const int half = len >> 1;
            base = X(a[base + half]) <= x ? base + half : base;
            len -= half;
        }
        // (A window of exactly 32, every search of n >= 32 entries, n a
        // power of two as a row's B: a loop of a fixed trip count, which the
        // compiler vectorizes without a remainder; a[base] <= x is counted
        // and taken off.)
        if (len == 32) {
            using W = typename std::conditional<sizeof(X) == 2, uint16_t, int>::type;
            W count = 0;
            for (int j = 0; j < 32; ++j)
                count = W(count + (X(a[base + j]) <= x));
            return base + int(count) - 1;
        }
        int count = 0;
        for (int j = 1; j < len; ++j)
            count += X(a[base + j]) <= x;
        return base + count;
    }
    // 2^-lb for a row's log2 B (0 .. 15): x / B is x * grid_inv_pow2(lb)
    // bit for bit, without the division's latency.
    static double grid_inv_pow2(int lb) noexcept {
        static constexpr double k[16] = {1.0,     0x1p-1,  0x1p-2,  0x1p-3,  0x1p-4,  0x1p-5,
                                         0x1p-6,  0x1p-7,  0x1p-8,  0x1p-9,  0x1p-10, 0x1p-11,
                                         0x1p-12, 0x1p-13, 0x1p-14, 0x1p-15};
        return k[lb & 15];
    }
    // j: mu_o's segment where the caller has it (-1: look it up).
    int grid_bin(T mu_o, int j = -1) const noexcept {
        if (j < 0)
            j = t_->segment(mu_o);
        if (j < 0)
            return -1;
        const int S = g_->mu_bins();
        const double u = (double(mu_o) - double(t_->nodes()[j])) * g_->inv_bin_width(j * S);
        return j * S + std::min(S - 1, std::max(0, int(u)));
    }
    // atan2(y, x) for y >= 0 as far as the grid's bins can tell: a
    // polynomial atan (error below 1e-8) where that is farther than 1e-7
    // from every edge j pi / 4096 (the bins' edges for every B <= 4096 are
    // among them), so that floor(phi B / pi) is the bin of std::atan2's
    // value; std::atan2 itself within 1e-7 of an edge (rare). Cheaper than a
    // libm call on every query.
    static double grid_azimuth(double y, double x) noexcept {
        const double ax = std::fabs(x), hi = ax > y ? ax : y, lo = ax > y ? y : ax;
        if (!(hi > 0))
            return std::atan2(y, x);
        // p(z) = sum_k c_k z^k by Estrin's scheme: the pairs c_2j + c_2j+1 z,
        // then pairs of those in z^2, then in z^4, a chain of four multiply-adds
        // instead of Horner's eight (its latency sits between the query's
        // direction and the bin whose masses it reads).
        const double a = lo / hi, z = a * a, z2 = z * z, z4 = z2 * z2;
        const double q0 = 0.99999990554151685 - 0.33332657829989382 * z,
                     q1 = 0.19986537155578807 - 0.14164331215504666 * z,
                     q2 = 0.10507312453233404 - 0.07247936619944513 * z,
                     q3 = 0.039899407469496169 - 0.014458609316440316 * z;
        const double r0 = q0 + q1 * z2, r1 = q2 + q3 * z2;
        const double p = r0 + z4 * (r1 + 0.0024682258759501198 * z4);
        double r = p * a;
        if (y > ax)
            r = 0.5 * kPi - r;
        if (x < 0)
            r = kPi - r;
        const double e = r * (4096.0 / kPi), d = e - std::floor(e + 0.5);
        return std::fabs(d) > 1e-7 * (4096.0 / kPi) ? r : std::atan2(y, x);
    }
    // atan2(y, x) modulo pi, in [0, pi], for grid_mix's phi_i nodes: a
    // polynomial instead of a libm call on every anisotropic query.
    // (x, y) -> (-x, -y) where y < 0 adds pi; then the octant (a = lo / hi
    // in [0, 1]) and, for a > tan(pi / 12), atan a = pi / 6 + atan((a sqrt 3
    // - 1) / (a + sqrt 3)) leave |a| <= tan(pi / 12), where a p(a^2), p the
    // degree-8 interpolant of atan(a) / a at Chebyshev nodes in a^2, is
    // within 6e-17 of atan a: std::atan2 to a few ulp, so that the mixture's
    // weights are its to about 1e-15 (docs/sampling.md, "The grid sampler").
    // NaN in, NaN out.
    static double grid_phi_mod_pi(double y, double x) noexcept {
        if (y < 0) {
            y = -y;
            x = -x;
        }
        const double ax = std::fabs(x), hi = ax > y ? ax : y, lo = ax > y ? y : ax;
        if (!(hi > 0))
            return x == x && y == y ? 0.0 : std::numeric_limits<double>::quiet_NaN();
        constexpr double kTan15 = 0.2679491924311227, kSqrt3 = 1.7320508075688772;
        double a = lo / hi, r0 = 0.0;
        if (a > kTan15) {
            a = (a * kSqrt3 - 1.0) / (a + kSqrt3);
            r0 = kPi / 6;
        }
        const double z = a * a;
        double p = 0.0438669475233615;
        p = p * z - 0.0646732489602564;
        p = p * z + 0.07677364433598753;
        p = p * z - 0.0909023639416789;
        p = p * z + 0.11111092808682516;
        p = p * z - 0.14285713999714494;
        p = p * z + 0.1999999999781197;
        p = p * z - 0.3333333333332879;
        p = p * z + 1.0;
        double r = r0 + a * p;
        if (y > ax)
            r = 0.5 * kPi - r;
        if (x < 0)
            r = kPi - r;
        return r;
    }
    // The mixture's density on an anisotropic grid at phi in [0, 2 pi): a
    // mirrored component's row read at 2 pi - phi (kept out of grid_pdf's
    // isotropic loop).
    double grid_full_mix_pdf(const GridMix &mx, int jb, double phi) const noexcept {
        double p = 0.0;
        for (int c = 0; c < mx.n; ++c)
            p += mx.w[c] * grid_node_pdf(mx.comp[c], jb, mx.flip[c] ? kTwoPi - phi : phi);
        return p;
    }
    // `known`: grid_mix of f's mu_i, ci, si, already computed (sample());
    // `segs`: f's mu_i and mu_o segments from eval_frame (-1: look them up).
    // (Forced inline: GCC would otherwise call it from the pdf paths.)
    FBSDF_INLINE T grid_pdf(const detail::Frame<T> &f, const GridMix *known = nullptr,
                            const int *segs = nullptr) const noexcept {
        const int jb = grid_bin(f.mu_o, segs ? segs[1] : -1);
        GridMix own;
        if (jb < 0 || (!known && !grid_mix(f.mu_i, f.ci, f.si, own, segs ? segs[0] : -1)))
            return T(0);
        const GridMix &mx = known ? *known : own;
        // phi_d folded onto [0, pi] (an isotropic density is even in phi_d),
        // or in [0, 2 pi).
        double phi = grid_azimuth(std::fabs(double(f.sd)), double(f.cd));
        if (g_->full_circle() && f.sd < T(0))
            phi = kTwoPi - phi;
        double p = 0.0;
        if (g_->full_circle())
            p = grid_full_mix_pdf(mx, jb, phi);
        else
            for (int c = 0; c < mx.n; ++c)
                p += mx.w[c] * grid_node_pdf(mx.comp[c], jb, phi);
        const double eps = g_->defensive();
        return finite_or_zero(T((1.0 - eps) * p + eps / (4.0 * kPi)));
    }
    // eval_pdf with the grid's density, which takes mu_i's and mu_o's
    // segments from eval's pair walk; `mix`: grid_mix of f's incident
    // direction where the caller has it (sample()). (Forced inline: in
    // sample() a call would save and restore registers around eval's.)
    FBSDF_INLINE EvalPdf<T> grid_eval_pdf(const detail::Frame<T> &f,
                                          const GridMix *mix = nullptr) const noexcept {
        EvalPdf<T> r;
        int segs[2];
        r.value = eval_frame(f, segs, mix ? mix->seg : -1);
        r.pdf = f.valid ? grid_pdf(f, mix, segs) : T(0);
        return r;
    }
