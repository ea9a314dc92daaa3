// The queries of bsdf.hpp: its detail types and class BSDF<T>. Included
// inside a namespace once per instruction set, by bsdf.hpp: into fbsdf for
// the translation unit's own target, and into fbsdf::avx2 under an AVX2
// target pragma where simd.hpp's FBSDF_DISPATCH_AVX2 holds. The includer
// sets FBSDF_KERNELS_DISPATCH (1: this copy hands the queries to the AVX2
// copy on a CPU that runs it), FBSDF_KERNELS_F16C_AT_RUN_TIME (1: binary16
// rows go through simd::halves_to_floats when the CPU has F16C) and
// FBSDF_KERNELS_ISA (what isa() says).
// No include guard, no includes.

namespace detail {
// One of the (up to) 16 neighbouring coefficient arrays blended by the
// Catmull-Rom weights.
template <typename T>
struct PairRef {
    // Channel 0, row s = -K, column 0: float or binary16 (uint16_t) values,
    // as the table holds them; the functions templated on the storage type
    // S read them.
    const void *p;
    int K, md;
    int index;  // its slot (Table::slot): envelope and marginal
    T w;
    int stride() const noexcept { return (2 * K + 1) * md; }  // between channels
    template <typename S>
    const S *coeffs() const noexcept {
        return static_cast<const S *>(p);
    }
};
constexpr int kChunk = 256;  // orders in phi_d processed per block
// Entries of the per-s blocks of anisotropic tables (series_values' trig
// table, the sampler's row blend): 2K + 1 rows of at least eight orders.
constexpr int kTrigTable = 4096;
static_assert((2 * kMaxOrderS + 1) * 8 <= kTrigTable, "eight orders of every row s");
// Orders per block when `rows` rows of a block share kTrigTable entries: a
// multiple of eight, at most kChunk.
inline int row_block(int rows) noexcept {
    return std::max(8, std::min(kChunk, kTrigTable / rows) & ~7);
}

// A query in the table convention with the cosine and sine of phi_i and of
// phi_d = phi_o - phi_i, taken straight from the direction vectors: no
// atan2 and no trig call on the eval / pdf path.
template <typename T>
struct Frame {
    T mu_i = 0, mu_o = 0;
    T ci = 1, si = 0;  // phi_i
    T cd = 1, sd = 0;  // phi_d
    bool valid = false;
};

// x clamped to [-1, 1] for a non-NaN x, as std::fmin(1, std::fmax(-1, x))
// but without the library calls.
inline double clamp1(double x) noexcept { return x < -1.0 ? -1.0 : (x > 1.0 ? 1.0 : x); }

// Share of the defensive uniform-sphere lobe on incident segments whose
// marginal is not proved non-negative (docs/sampling.md).
constexpr double kDefensiveFraction = 0.01;

// What the density needs that depends on the incident direction only.
template <typename T>
struct Incident {
    int off = 0, seg = 0, nm = 1;
    T w[4] = {0, 0, 0, 0};
    T c2[kMaxOrderS + 1];  // cos(2 j phi_i)
    T s2[kMaxOrderS + 1];  // sin(2 j phi_i)
    // The four incident nodes' CDF and marginal rows (index clamped into
    // the table, weight zeroed where the node does not exist): blends
    // without branches. Row k holds the o in [lo[k], hi[k]] from its slot
    // lo[k] on; the o outside read as the end they clamp to (Table::slot).
    const float *cdf[4] = {nullptr, nullptr, nullptr, nullptr};
    const float *marg[4] = {nullptr, nullptr, nullptr, nullptr};
    int lo[4] = {0, 0, 0, 0}, hi[4] = {0, 0, 0, 0};
    T wz[4] = {0, 0, 0, 0};
    bool exact = true;     // marginal proved >= 0 on this mu_i segment
    T total = 0;           // integral of max(0, g) d mu_o / (2 pi)
    T eps = 0;             // defensive fraction
};

// The envelope bin of phi in [0, 2 pi) (an even series folds (pi, 2 pi) back).
template <typename T>
inline int floor_bin(T phi, bool symmetric, int bins, T width) noexcept {
    const T x = symmetric && phi > T(kPi) ? T(kTwoPi) - phi : phi;
    return std::min(bins - 1, std::max(0, int(x / width)));
}

// Piecewise-constant floor e(phi_d) >= max(0, -h) of a series that may ring.
template <typename T>
struct Floor {
    bool active = false;
    bool symmetric = true;
    int bins = 0;
    T width = 0;  // of a bin
    T mass = 0;   // integral of e over [0, 2 pi)
    T e[2 * kEnvelopeBinsPerPi];
    T cum[2 * kEnvelopeBinsPerPi + 1];

    T at(T phi) const noexcept { return active ? e[floor_bin(phi, symmetric, bins, width)] : T(0); }
    // Integral of e from 0 to phi, phi in [0, span] (span = pi if symmetric).
    T integral(T phi) const noexcept {
        if (!active)
            return T(0);
        const int b = std::min(bins - 1, std::max(0, int(phi / width)));
        return cum[b] + e[b] * (phi - T(b) * width);
    }
};
}  // namespace detail

template <typename T>
class BSDF {
public:
    // An empty BSDF (a default-constructed Table's): every query gives
    // nothing. For arrays of materials filled later by assignment.
    BSDF() noexcept : BSDF(fbsdf::detail::empty_table(), nullptr) {}
    explicit BSDF(const Table &table) noexcept : BSDF(table, nullptr) {}
    // With a sampling grid built from the same table (sampling_grid.hpp):
    // sample() and pdf() use the grid's density; an empty grid or nullptr
    // keeps the Fourier density. Both objects must outlive the BSDF.
    BSDF(const Table &table, const SamplingGrid &grid) noexcept : BSDF(table, &grid) {}
    // A grid whose shape is not the table's (built from another table) is
    // not used: its arrays are sized by its own node count.
    BSDF(const Table &table, const SamplingGrid *grid) noexcept
        : t_(&table),
          g_(grid && !grid->empty() && grid->node_count() == table.node_count() &&
                     grid->full_circle() == table.anisotropic()
                 ? grid
                 : nullptr) {
#if FBSDF_KERNELS_DISPATCH
        avx2_ = simd::avx2_available();
#endif
    }
    // A BSDF keeps pointers: a temporary table or grid would be gone before
    // the first query, so binding one does not compile.
    explicit BSDF(const Table &&) = delete;
    BSDF(const Table &&, const SamplingGrid &) = delete;
    BSDF(const Table &, const SamplingGrid &&) = delete;
    BSDF(const Table &&, const SamplingGrid &&) = delete;
    BSDF(const Table &&, const SamplingGrid *) = delete;
    const Table &table() const noexcept { return *t_; }
    // The code the queries run: "avx2" for the copy compiled for AVX2, which
    // bsdf.hpp adds to a GCC or Clang x86-64 build without AVX2 and picks on
    // a CPU that runs it, or for a build whose own target has AVX2 (-mavx2,
    // -march=haswell); else "default", the build's own target. Both copies
    // give the same results, bit for bit.
    const char *isa() const noexcept { return avx2_ ? "avx2" : FBSDF_KERNELS_ISA; }
    int channels() const noexcept { return t_->channels(); }

    template <typename V>
    Spectrum<T> eval(const V &wi, const V &wo) const noexcept {
#if FBSDF_KERNELS_DISPATCH
        if (avx2_)
            return avx2::BSDF<T>(*t_, g_).eval(wi, wo);
#endif
        return eval_frame(frame(wi, wo));
    }
    template <typename V>
    T pdf(const V &wi, const V &wo) const noexcept {
#if FBSDF_KERNELS_DISPATCH
        if (avx2_)
            return avx2::BSDF<T>(*t_, g_).pdf(wi, wo);
#endif
        return pdf_frame(frame(wi, wo));
    }
    template <typename V>
    EvalPdf<T> eval_pdf(const V &wi, const V &wo) const noexcept {
#if FBSDF_KERNELS_DISPATCH
        if (avx2_)
            return avx2::BSDF<T>(*t_, g_).eval_pdf(wi, wo);
#endif
        return eval_pdf_frame(frame(wi, wo));
    }

    // Two-step sampling of the density documented in docs/sampling.md (for a
    // table that does not ring: f * |wo.z| / rho): u1 picks the zenith
    // cosine, u2 the azimuth; both in [0, 1).
    template <typename V>
    BSDFSample<T, V> sample(const V &wi, T u1, T u2) const noexcept;

    // Angle-level API in the API convention: mu = z and phi = atan2(y, x) of
    // each direction (wo pointing away from the surface).
    Spectrum<T> eval_angles(T mu_i, T phi_i, T mu_o, T phi_o) const noexcept {
        return eval_table(mu_i, phi_i, -mu_o, phi_o + T(kPi));
    }
    T pdf_angles(T mu_i, T phi_i, T mu_o, T phi_o) const noexcept {
        return pdf_table(mu_i, phi_i, -mu_o, phi_o + T(kPi));
    }

    // See the header comment: 1 for reflection, 1/eta^2 when wi is outside
    // (z > 0) and wo inside, eta^2 the other way round.
    template <typename V>
    T radiance_scale(const V &wi, const V &wo) const noexcept {
        // Signs, not the product zi * zo: it underflows for tiny components.
        const T zi = T(wi.z), zo = T(wo.z);
        if (!((zi > T(0) && zo < T(0)) || (zi < T(0) && zo > T(0))))
            return T(1);
        const T eta = T(t_->eta());
        return zi > T(0) ? T(1) / (eta * eta) : eta * eta;
    }

    // Table-convention queries (docs/api.md): mu_o, phi_o of -wo.
    Spectrum<T> eval_table(T mu_i, T phi_i, T mu_o, T phi_o) const noexcept {
#if FBSDF_KERNELS_DISPATCH
        if (avx2_)
            return avx2::BSDF<T>(*t_, g_).eval_table(mu_i, phi_i, mu_o, phi_o);
#endif
        return eval_frame(angle_frame(mu_i, phi_i, mu_o, phi_o));
    }
    T pdf_table(T mu_i, T phi_i, T mu_o, T phi_o) const noexcept {
#if FBSDF_KERNELS_DISPATCH
        if (avx2_)
            return avx2::BSDF<T>(*t_, g_).pdf_table(mu_i, phi_i, mu_o, phi_o);
#endif
        return pdf_frame(angle_frame(mu_i, phi_i, mu_o, phi_o));
    }
    EvalPdf<T> eval_pdf_table(T mu_i, T phi_i, T mu_o, T phi_o) const noexcept {
#if FBSDF_KERNELS_DISPATCH
        if (avx2_)
            return avx2::BSDF<T>(*t_, g_).eval_pdf_table(mu_i, phi_i, mu_o, phi_o);
#endif
        return eval_pdf_frame(angle_frame(mu_i, phi_i, mu_o, phi_o));
    }

    // Normalisation rho(mu_i, phi_i) = integral of F over the outgoing
    // sphere = 2 pi sum_j cos(2 j phi_i) CDF_j(mu_i, last node) (section 4).
    // This is the signed integral; the sampling density uses the integral of
    // the positive part (docs/sampling.md), equal to it where no ringing is.
    T rho(T mu_i, T phi_i) const noexcept {
        detail::Incident<T> z;
        // (A NaN or infinite phi_i has no cosine: no value, as for mu_i.)
        if (!std::isfinite(phi_i) || !weights(mu_i, z.off, z.w))
            return T(0);
        z.nm = marginal_cosines(std::cos(phi_i), std::sin(phi_i), z.c2, z.s2);
        set_incident_rows(z);
        return T(kTwoPi) * z.total;
    }

private:
    template <typename V>
    static detail::Frame<T> frame(const V &wi, const V &wo) noexcept {
        double zi, ci, si, zo, co, so;
        if (!directions(wi, wo, zi, ci, si, zo, co, so))
            return detail::Frame<T>();
        return direction_frame(zi, ci, si, zo, co, so);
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
    // The frame of two directions given as direction() gives them.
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
        f.valid = f.mu_i == f.mu_i && f.mu_o == f.mu_o && std::isfinite(f.cd) &&
                  std::isfinite(f.sd) && std::isfinite(ci) && std::isfinite(si);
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
        const double q = x * x + y * y, r = std::sqrt(q), inv_r = r > 0 ? 1.0 / r : 0.0;
        z = w / std::sqrt(q + w * w);
        c = r > 0 ? x * inv_r : 1.0;
        s = y * inv_r;
        return true;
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

    // segs: where not null, mu_i's and mu_o's spline segments as collect
    // found them (-1 where it found none), for the grid's density.
    Spectrum<T> eval_frame(const detail::Frame<T> &f, int *segs = nullptr) const noexcept {
        detail::PairRef<T> pr[16];
        int K, md, si = -1, so = -1;
        const int np = f.valid ? collect(f.mu_i, f.mu_o, pr, K, md, si, so) : 0;
        if (segs) {
            segs[0] = si;
            segs[1] = so;
        }
        T raw[3] = {T(0), T(0), T(0)};
        if (np)
            series(pr, np, K, md, f, raw);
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

    // Spline weights of x on the table's nodes (Table::segment finds the
    // segment without a binary search, Table::spline_scales its scales: no
    // division).
    bool weights(T x, int &off, T w[4]) const noexcept {
        const int k = t_->segment(x);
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

    // Luminance rule of ../shared/data/README.md: Y <= 0 gives black,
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
        // The neighbours in range: [a0, a1) x [b0, b1) (edge segments have
        // fewer than four). The maxima stay in locals: K and md are
        // references that the stores to `out` could alias.
        const int n = t_->node_count();
        const int a0 = std::max(0, -oi), a1 = std::min(4, n - oi);
        const int b0 = std::max(0, -oo), b1 = std::min(4, n - oo);
        const S *coeffs = coefficient_base<S>();
        // (Table pointers in locals too: the stores to `out` could alias
        // the table's vectors, whose data would be reloaded per pair.)
        const Table::RowSlots *rows = t_->row_slot_data();
        const TableData::Pair *pairs = t_->pair_slot_data();
        int np = 0, kmax = 0, mdmax = 0;
        // Pair p of `slot` with weight w as entry `at`.
        auto put = [&](int at, size_t slot, const TableData::Pair &p, T w) {
            const int k = int(p.ms / 2), m = int(p.md);
            out[at] = {coeffs + p.offset, k, m, int(slot), w};
            kmax = k > kmax ? k : kmax;
            mdmax = m > mdmax ? m : mdmax;
        };
        if (a0 == 0 && a1 == 4 && b0 == 0 && b1 == 4 && t_->full_cell(oi + 1, oo + 1)) {
            // Most queries (83 % of rough gold's): the sixteen pairs in the
            // walk's order, as straight-line code with no branch per pair,
            // which alone is 3-4 % of eval and pdf. Unlike the walk it keeps
            // a row whose weight is zero (mu_i at a node): its terms add
            // zeros, and testing the four weights costs every query more.
            for (int a = 0; a < 4; ++a) {
                const Table::RowSlots r = rows[oi + a];
                const size_t first = size_t(r.base) + size_t(oo - int(r.lo));
                for (int b = 0; b < 4; ++b)
                    put(4 * a + b, first + size_t(b), pairs[first + size_t(b)], wi[a] * wo[b]);
            }
            np = 16;
        } else {
            for (int a = a0; a < a1; ++a) {
                if (wi[a] == T(0))
                    continue;
                // Row oi + a holds slots for o in [lo, hi] (an o outside is
                // an empty pair): the columns b in [c0, c1).
                const Table::RowSlots r = rows[oi + a];
                const int c0 = std::max(b0, int(r.lo) - oo),
                          c1 = std::min(b1, int(r.hi) - oo + 1);
                const size_t first = size_t(r.base) + size_t(oo + c0 - int(r.lo));
                for (int b = c0; b < c1; ++b) {
                    // (A zero weight wo[b], at a node, is kept: it adds
                    // zeros, and testing it costs every pair a float compare.)
                    const size_t slot = first + size_t(b - c0);
                    const TableData::Pair &p = pairs[slot];
                    if (p.ms != 0)
                        put(np++, slot, p, wi[a] * wo[b]);
                }
            }
        }
        K = kmax;
        md = mdmax;
        return np;
    }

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
    // store forwarding cannot serve. A third of rough gold's pairs have
    // fewer than eight orders.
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
    // row: aniso gold has (2K + 1) = 9 rows of about 20 orders per pair. (A
    // single call converting all the pairs of a query into one buffer was
    // no faster on rough gold and 6 % slower on aniso gold.)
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

    // The luminance series along phi_d at fixed phi_i (DESIGN.md section 3,
    // step 2): cos(s phi_s + d phi_d) = cos(2 s phi_i + q phi_d), q = s + d,
    // so h(phi_d) = sum_{q>=0} Re(c_q e^{i q phi_d}) with
    // c_q += A e^{i 2 s phi_i} (q >= 0) or c_{-q} += A e^{-i 2 s phi_i} (q < 0).
    // Returns the number of coefficients (zero padded to a multiple of 8).
    FBSDF_INLINE int azimuth_series(const detail::PairRef<T> *pr, int np, int K, int md,
                                    const detail::Incident<T> &z, T *re, T *im) const noexcept {
        return t_->f16() ? azimuth_series<uint16_t>(pr, np, K, md, z, re, im)
                         : azimuth_series<float>(pr, np, K, md, z, re, im);
    }
    // Isotropic tables: binary16 pairs are widened a luminance block at a
    // time (widened<1>) where F16C converts them, as series_values does.
    // Anisotropic ones: row s of every pair is first blended at one
    // alignment, b_s = sum_p w_p A_p[s, .], and only b_s is added into c_q
    // at the offset q = s + d, with the trig factor of s: 2K + 1 shifted
    // read-modify-write passes instead of one per row of every pair (whose
    // pack loads straddle the previous row's stores, which store forwarding
    // cannot serve).
    template <typename S>
    FBSDF_INLINE int azimuth_series(const detail::PairRef<T> *pr, int np, int K, int md,
                                    const detail::Incident<T> &z, T *re, T *im) const noexcept {
        const int nq = K + md, nq8 = (nq + 7) & ~7;
        std::fill(re, re + nq8, T(0));
        if (K == 0) {
            azimuth_cosines<S>(pr, np, re);
            return nq8;
        }
        std::fill(im, im + nq8, T(0));
        azimuth_rows<S>(pr, np, K, md, z, re, im);
        return nq8;
    }
    // The isotropic blend: re += w_p A_p for every pair. Rows whose reads
    // rounded up to eight stay inside the coefficients (all but the table's
    // last) take axpy_padded.
    template <typename S>
    FBSDF_INLINE void azimuth_cosines(const detail::PairRef<T> *pr, int np, T *re) const noexcept {
        alignas(64) float block[kWideBlock];
        const S *const end = coefficient_end<S>();
        for (int k = 0; k < np; ++k) {
            const detail::PairRef<T> &p = pr[k];
            const S *c = p.template coeffs<S>();
            if (const float *wide = widened<1, S>(p, block))
                axpy(re, wide, p.w, p.md);
            else if (end - c >= p.md + 8)
                axpy_padded(re, c, p.w, p.md);
            else
                axpy(re, c, p.w, p.md);
        }
    }
    // The anisotropic blend: b_s = sum_p w_p A_p[s, .] for all 2K + 1 rows s
    // in one buffer, pair by pair (a pair's rows are contiguous, its checks
    // and masked last pack are set up once for all its rows; each b_s gets
    // its pairs in the same order as one row at a time would), then each b_s
    // into c_q. In blocks of `chunk` orders so that the buffer stays on the
    // stack (one block for md <= 256 at K = 4).
    template <typename S>
    void azimuth_rows(const detail::PairRef<T> *pr, int np, int K, int md,
                      const detail::Incident<T> &z, T *re, T *im) const noexcept {
        alignas(64) T b[detail::kTrigTable];
        const int nrows = 2 * K + 1;
        const int chunk = detail::row_block(nrows);
        const S *const end = coefficient_end<S>();
        for (int d0 = 0; d0 < md; d0 += chunk) {
            const int len = std::min(chunk, md - d0), len8 = (len + 7) & ~7;
            std::fill(b, b + nrows * len8, T(0));
            for (int k = 0; k < np; ++k) {
                const detail::PairRef<T> &p = pr[k];
                if (d0 >= p.md)
                    continue;
                const int m = std::min(len, p.md - d0), rows = 2 * p.K + 1;
                const S *c = p.template coeffs<S>() + d0;
                T *y = b + (K - p.K) * len8;
                if (end - (c + (rows - 1) * p.md) >= m + 8) {
                    for (int r = 0; r < rows; ++r)
                        axpy_padded(y + r * len8, c + r * p.md, p.w, m);
                } else {
                    for (int r = 0; r < rows; ++r)
                        axpy(y + r * len8, c + r * p.md, p.w, m);
                }
            }
            for (int s = -K; s <= K; ++s) {
                const int as = s < 0 ? -s : s;
                add_shifted(b + (s + K) * len8, len, s + d0, z.c2[as],
                            s < 0 ? -z.s2[as] : z.s2[as], re, im);
            }
        }
    }
    // c_q += b_j e^{i s phi} for q = q0 + j, j < len (ca, sa: cos and sin of
    // s phi); a negative q adds the conjugate at -q.
    static void add_shifted(const T *b, int len, int q0, T ca, T sa, T *re, T *im) noexcept {
        using P = simd::pack8<T>;
        int j = 0;
        for (; j < len && q0 + j < 0; ++j) {
            re[-(q0 + j)] += b[j] * ca;
            im[-(q0 + j)] -= b[j] * sa;
        }
        T *rq = re + q0, *iq = im + q0;
        const P c8 = simd::splat8<T>(ca), s8 = simd::splat8<T>(sa);
        for (; j + 8 <= len; j += 8) {
            const P x = simd::load8t<T>(b + j);
            simd::store8<T>(rq + j, simd::load8t<T>(rq + j) + x * c8);
            simd::store8<T>(iq + j, simd::load8t<T>(iq + j) + x * s8);
        }
        for (; j < len; ++j) {
            rq[j] += b[j] * ca;
            iq[j] += b[j] * sa;
        }
    }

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
            // The row's entries and those after it (Table::kRowPad keeps the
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

    // Zenith step (DESIGN.md section 3, docs/sampling.md): the node segment
    // and the parameter t in it where the CDF of max(0, g) reaches target.
    // That CDF at node o is P(o) = S(o) + the corrections of the unproved
    // cells before o (S: the signed table), so between unproved cells it is a
    // binary search on the table, and inside one the inversion of its cubic.
    bool sample_zenith(const detail::Incident<T> &z, T target, int &seg, T &t) const noexcept {
        const int n = t_->node_count();
        T corr = T(0), dens;
        int start = 0, stop = n - 1;  // the proved stretch [start, stop] holding target
        NodeValues known, *const cache = z.nm > 1 ? &known : nullptr;
        if (!z.exact) {
            const uint16_t *cell, *last;
            t_->ringing().unproved(z.seg, cell, last);
            for (; cell != last; ++cell) {
                const int k = *cell;
                const T pk = cdf_at(z, k) + corr;
                if (target < pk && k > start) {
                    stop = k;  // in the proved stretch [start, k]
                    break;
                }
                const UnprovedCell c = unproved_cell(z, k, cache);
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
        const Table::RowSlots *rs = t_->row_slot_data();
        for (int k = 0; k < 4; ++k) {
            const int i = std::min(n - 1, std::max(0, z.off + k));
            const Table::RowSlots r = rs[i];
            z.wz[k] = z.off + k == i ? z.w[k] : T(0);
            z.cdf[k] = t_->cdf(size_t(r.base));
            z.marg[k] = t_->marginal(size_t(r.base));
            z.lo[k] = r.lo;
            z.hi[k] = r.hi;
        }
        z.total = z.nm == 1 ? isotropic_total(z.off, z.w) : cdf_at(z, n - 1);
    }
    // cdf_at(z, last node) of an isotropic table, from the nodes' totals
    // (Table::row_totals): the same products summed in the same order.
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
    bool incident(T mu_i, T ci, T si, detail::Incident<T> &z) const noexcept {
        return weights(mu_i, z.off, z.w) && incident_weights(ci, si, z);
    }
    // The same with z.off, z.w already set (collect() found them).
    bool incident_weights(T ci, T si, detail::Incident<T> &z) const noexcept {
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
            for (; cell != last; ++cell)
                z.total += unproved_cell(z, *cell, cache).corr;
            z.eps = T(detail::kDefensiveFraction);
        }
        if (!(z.total > T(0)) || !std::isfinite(z.total)) {
            z.total = T(0);
            if (!z.exact)
                z.eps = T(1);  // nothing to sample from g+: the lobe only
        }
        return z.total > T(0) || z.eps > T(0);
    }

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

    // The floor e_b = max(0, -L_b) and its running integral (the sampler).
    void azimuth_floor(const detail::PairRef<T> *pr, int np, detail::Floor<T> &fl) const noexcept {
        const int bins = floor_bins(pr, np, fl.e);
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
    // whose cosine is >= cos phi_d, no atan2 needed (Table::floor_edges).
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
    void floor_at(const detail::PairRef<T> *pr, int np, int bin, T &e, T &mass) const noexcept {
        T eb[2 * kEnvelopeBinsPerPi];
        floor_of_bins(eb, floor_bins(pr, np, eb), bin, e, mass);
    }
    // The floor's bins e_b = max(0, -L_b) (floor_lower_bounds); returns their count.
    int floor_bins(const detail::PairRef<T> *pr, int np, T *eb) const noexcept {
        const int bins = floor_lower_bounds(pr, np, eb);
        for (int b = 0; b < bins; ++b)
            eb[b] = eb[b] < T(0) ? -eb[b] : T(0);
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
            // nm on meet c2 = 0 (Table::kRowPad keeps the last slot's reads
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

    // The sampler's density (docs/sampling.md):
    //   p = (1 - eps) g+(mu_o) / rho+ * (h+(phi_d) + e(phi_d)) / Z(mu_o) + eps / (4 pi),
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
                const T a0 = constant_term(pr, np, z);
                if (a0 > T(0)) {
                    T e = T(0), mass = T(0);
                    if (!az_ok) {
                        if (known_floor)
                            floor_of_bins(known_floor->e, known_floor->bins, floor_bin_of(f), e,
                                          mass);
                        else
                            floor_at(pr, np, floor_bin_of(f), e, mass);
                    }
                    // The sampler inverts the CDF of h + e (>= 0: e covers h's dips).
                    const T he = h + e;
                    main = he > T(0) ? (a0 / z.total) * he / (T(kTwoPi) * a0 + mass) : T(0);
                }
            }
        }
        return finite_or_zero((T(1) - z.eps) * main + z.eps * T(1.0 / (4.0 * kPi)));
    }

    // The grid sampler (sampling_grid.hpp, docs/sampling.md "The grid
    // sampler"): its mixture at an incident direction, the components with a
    // weight above zero, weights summing to 1; false where none has one.
    // Over incident nodes k, k + 1 of mu_i's segment, linear in mu_i (t);
    // on an anisotropic grid also over phi_i nodes q, q + 1 (cyclic, spacing
    // pi / P), bilinear. Components without density are dropped and the rest
    // scaled up. sample() and pdf() call it with the same mu_i, cos phi_i,
    // sin phi_i (those of the frame).
    struct GridMix {
        int n = 0;
        int comp[4] = {0, 0, 0, 0};
        double w[4] = {0, 0, 0, 0};
    };
    // k: mu_i's segment where the caller has it (-1: look it up).
    bool grid_mix(T mu_i, T ci, T si, GridMix &mx, int k = -1) const noexcept {
        mx.n = 0;
        if (k < 0)
            k = t_->segment(mu_i);
        if (k < 0)
            return false;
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
                mx.w[mx.n++] = a0;
            }
            if (a1 > 0) {
                mx.comp[mx.n] = k + 1;
                mx.w[mx.n++] = a1;
            }
            return mx.n > 0;
        }
        const int P = g_->phi_i_nodes();
        // phi_i modulo pi in units of the phi_i nodes' spacing.
        double u = std::atan2(double(si), double(ci)) * (P / kPi);
        if (!(u == u))
            return false;
        u -= P * std::floor(u / P);
        const double fq = std::floor(u);
        const double tp = std::min(1.0, std::max(0.0, u - fq));
        const int q0 = std::min(P - 1, std::max(0, int(fq))), q1 = q0 + 1 < P ? q0 + 1 : 0;
        const int cs[4] = {g_->component(k, q0), g_->component(k, q1), g_->component(k + 1, q0),
                           g_->component(k + 1, q1)};
        const double ws[4] = {(1 - tt) * (1 - tp), (1 - tt) * tp, tt * (1 - tp), tt * tp};
        double sum = 0.0;
        for (int c = 0; c < 4; ++c)
            if (ws[c] > 0 && g_->node_ok(cs[c])) {
                mx.comp[mx.n] = cs[c];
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
        const int lb = SamplingGrid::row_bits(row);
        if (!lb)
            return 0.0;
        const int B = 1 << lb;
        const bool full = g_->full_circle();
        const double bins = double(B) * (full ? 1.0 / kTwoPi : 1.0 / kPi);
        const int b = std::min(B - 1, std::max(0, int(phi * bins)));
        const float *m = g_->marginal(i);
        const uint16_t *c = g_->row_cdf(row);
        constexpr double unit = SamplingGrid::kPhiCdfUnit;
        const double pm = double(m[jb + 1]) - double(m[jb]);
        const double pb = ((b + 1 < B ? double(c[b + 1]) : unit) - double(c[b])) * (1.0 / unit);
        // A bin spans 2 pi / B of azimuth either way (an isotropic one in two
        // mirrored halves).
        return pm * pb * g_->inv_bin_width(jb) * (double(B) * (1.0 / kTwoPi));
    }
    // last_not_above (spline.hpp) on the grid's cumulative masses, the same
    // index: the binary search stops at a window of 32 and counts the
    // window's entries not above x, a loop without a dependent load per step
    // that the compiler vectorizes. a[0 .. n-1] non-decreasing, a[0] <= x;
    // X double for the marginal's floats, int for a row's 16-bit units (a
    // unit count c is not above v exactly where it is not above int(v)).
    template <typename A, typename X>
    static int grid_search(const A *a, int n, X x) noexcept {
        int base = 0, len = n;
        while (len > 32) {
            const int half = len >> 1;
            base = X(a[base + half]) <= x ? base + half : base;
            len -= half;
        }
        int count = 0;
        for (int j = 1; j < len; ++j)
            count += X(a[base + j]) <= x;
        return base + count;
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
    // value; std::atan2 itself within 1e-7 of an edge (0.03 % of queries).
    // A third of the time of a libm call.
    static double grid_azimuth(double y, double x) noexcept {
        const double ax = std::fabs(x), hi = ax > y ? ax : y, lo = ax > y ? y : ax;
        if (!(hi > 0))
            return std::atan2(y, x);
        const double a = lo / hi, z = a * a;
        double p = 0.0024682258759501198;
        p = p * z - 0.014458609316440316;
        p = p * z + 0.039899407469496169;
        p = p * z - 0.07247936619944513;
        p = p * z + 0.10507312453233404;
        p = p * z - 0.14164331215504666;
        p = p * z + 0.19986537155578807;
        p = p * z - 0.33332657829989382;
        p = p * z + 0.99999990554151685;
        double r = p * a;
        if (y > ax)
            r = 0.5 * kPi - r;
        if (x < 0)
            r = kPi - r;
        const double e = r * (4096.0 / kPi), d = e - std::floor(e + 0.5);
        return std::fabs(d) > 1e-7 * (4096.0 / kPi) ? r : std::atan2(y, x);
    }
    // `known`: grid_mix of f's mu_i, ci, si, already computed (sample());
    // `segs`: f's mu_i and mu_o segments from eval_frame (-1: look them up).
    T grid_pdf(const detail::Frame<T> &f, const GridMix *known = nullptr,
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
        for (int c = 0; c < mx.n; ++c)
            p += mx.w[c] * grid_node_pdf(mx.comp[c], jb, phi);
        const double eps = g_->defensive();
        return finite_or_zero(T((1.0 - eps) * p + eps / (4.0 * kPi)));
    }
    // eval_pdf with the grid's density, which takes mu_i's and mu_o's
    // segments from eval's pair walk; `mix`: grid_mix of f's incident
    // direction where the caller has it (sample()).
    EvalPdf<T> grid_eval_pdf(const detail::Frame<T> &f,
                             const GridMix *mix = nullptr) const noexcept {
        EvalPdf<T> r;
        int segs[2];
        r.value = eval_frame(f, segs);
        r.pdf = f.valid ? grid_pdf(f, mix, segs) : T(0);
        return r;
    }
    template <typename V>
    BSDFSample<T, V> grid_sample(const V &wi, double z, double cz, double sz, T u1,
                                 T u2) const noexcept;
    // The two-step sampler's main part (docs/sampling.md), and its retry
    // where that finds no direction for u1 (fourier_sample_edge).
    template <typename V>
    BSDFSample<T, V> fourier_sample(const V &wi, double z, double cz, double sz,
                                    detail::Frame<T> f, const detail::Incident<T> &zi, T u1,
                                    T u2) const noexcept;
    template <typename V>
    BSDFSample<T, V> fourier_sample_edge(const V &wi, double z, double cz, double sz,
                                         const detail::Frame<T> &f,
                                         const detail::Incident<T> &zi, T u1,
                                         T u2) const noexcept;
    // A sample's pdf and weights eval / pdf from the value and density at its
    // direction, and valid; false where it has none to use (pdf 0, or a
    // value / pdf that overflows T).
    template <typename V>
    static bool take_value(const EvalPdf<T> &ep, BSDFSample<T, V> &r) noexcept {
        if (!(ep.pdf > T(0)))
            return false;
        r.pdf = ep.pdf;
        for (int c = 0; c < 3; ++c) {
            r.weight.v[c] = ep.value.v[c] / ep.pdf;
            if (!std::isfinite(r.weight.v[c]))
                return false;
        }
        r.valid = true;
        return true;
    }

    const Table *t_;
    const SamplingGrid *g_ = nullptr;  // non-empty, or nullptr
    // The CPU runs the AVX2 copy. Present in every build, so that files
    // compiled with and without -mavx2 or FBSDF_NO_DISPATCH agree on the
    // layout of a BSDF.
    bool avx2_ = false;
};

template <typename T>
template <typename V>
BSDFSample<T, V> BSDF<T>::sample(const V &wi, T u1, T u2) const noexcept {
#if FBSDF_KERNELS_DISPATCH
    if (avx2_)
        return avx2::BSDF<T>(*t_, g_).sample(wi, u1, u2);
#endif
    BSDFSample<T, V> r;
    double z, cz, sz;
    if (!direction(wi, z, cz, sz) || !(u1 == u1) || !(u2 == u2))
        return r;
    const T one_minus = T(1) - std::numeric_limits<T>::epsilon();
    u1 = std::fmin(std::fmax(u1, T(0)), one_minus);
    u2 = std::fmin(std::fmax(u2, T(0)), one_minus);
    detail::Frame<T> f;
    f.mu_i = T(detail::clamp1(z));
    f.ci = T(cz);
    f.si = T(sz);
    if (!(f.mu_i == f.mu_i) || !std::isfinite(f.ci) || !std::isfinite(f.si))
        return r;
    detail::Incident<T> zi;
    if (!g_ && !incident(f.mu_i, f.ci, f.si, zi))
        return r;

    // Defensive lobe (the grid sampler's, or on incident segments whose
    // marginal may ring): uniform over the sphere, its density counted in
    // pdf().
    const T eps = g_ ? T(g_->defensive()) : zi.eps;
    if (eps > T(0)) {
        if (u1 < eps) {
            const T v = u1 / eps;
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
        u1 = std::fmin((u1 - eps) / (T(1) - eps), one_minus);
    }
    if (g_)
        return grid_sample(wi, z, cz, sz, u1, u2);
    const BSDFSample<T, V> r2 = fourier_sample(wi, z, cz, sz, f, zi, u1, u2);
    return r2.valid ? r2 : fourier_sample_edge(wi, z, cz, sz, f, zi, u1, u2);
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
BSDFSample<T, V> BSDF<T>::fourier_sample_edge(const V &wi, double z, double cz, double sz,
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
BSDFSample<T, V> BSDF<T>::fourier_sample(const V &wi, double z, double cz, double sz,
                                         detail::Frame<T> f, const detail::Incident<T> &zi, T u1,
                                         T u2) const noexcept {
    BSDFSample<T, V> r;
    const T one_minus = T(1) - std::numeric_limits<T>::epsilon();
    // Zenith: invert the CDF of max(0, g) along mu_o.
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
    if (!(a0 > T(0)))
        return r;
    detail::Floor<T> fl;
    if (!t_->ringing().azimuth_ok.cell(zi.seg, seg_o))
        azimuth_floor(pr, np, fl);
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
    // CDF there, see series_integral_grid) and start Newton from the chord.
    constexpr int G = SeriesGrid<T>::kPoints;
    alignas(64) T Hg[SeriesGrid<T>::kLanes];
    series_integral_grid(re, sym ? nullptr : im, recip, nq8, sym ? 1 : 2, Hg);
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
    for (int it = 0;; ++it) {
        if (!(phi > a && phi < b))
            phi = T(0.5) * (a + b);
        cph = std::cos(double(phi));
        sph = std::sin(double(phi));
        T H, dh;
        series_eval_cs(re, sym ? nullptr : im, recip, nq8, phi, cph, sph, h, H, dh);
        const T val = h + fl.at(phi), res = H + fl.integral(phi) - yt;
        if (std::abs(res) <= tol || b - a <= T(4) * std::numeric_limits<T>::epsilon() * span ||
            it + 1 >= 64)
            break;
        if (res < T(0))
            a = phi;
        else
            b = phi;
        // Halley's step on H + floor integral - yt (the floor is constant
        // within a bin: its derivative there is h's): cubic convergence,
        // 2.8 series evaluations per sample instead of Newton's 3.5 on
        // rough gold. Bisection where the step is not defined.
        const T den = T(2) * val * val - res * dh;
        phi = val > T(0) && den > T(0) ? phi - T(2) * res * val / den : T(0.5) * (a + b);
    }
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

// The grid sampler's main part (sample() has taken its defensive lobe and
// rescaled u1): a component by the mixture weights, then the component's
// mu_o bin, its phi_d bin and a uniform point of the bin (uniform in mu_o
// and phi_d is uniform in solid angle), for an isotropic grid mirrored to
// (pi, 2 pi) by half of u2. The returned direction's value and density come
// from eval() and pdf() at the direction as returned, as in sample().
template <typename T>
template <typename V>
BSDFSample<T, V> BSDF<T>::grid_sample(const V &wi, double z, double cz, double sz, T u1,
                                      T u2) const noexcept {
    BSDFSample<T, V> r;
    const T mu_i = T(detail::clamp1(z));
    GridMix mx;
    if (!grid_mix(mu_i, T(cz), T(sz), mx))
        return r;
    const double one_minus = 1.0 - 0x1p-53;
    double u = double(u1);
    // The component by its weight: the last takes what rounding leaves.
    int i = mx.comp[mx.n - 1];
    for (int c = 0; c < mx.n; ++c) {
        if (u < mx.w[c] || c + 1 == mx.n) {
            i = mx.comp[c];
            u /= mx.w[c];
            break;
        }
        u -= mx.w[c];
    }
    u = std::min(std::max(u, 0.0), one_minus);
    const int nb = g_->outgoing_bins();
    const float *m = g_->marginal(i);
    // m[0] = 0 <= u < m[nb] = 1: the bin with m[jb] <= u < m[jb + 1] (never
    // one without mass).
    const uint32_t *guide = g_->marginal_guide(i);
    const int gk = int(u * SamplingGrid::kMarginalGuide);  // exact: G is a power of two
    const int g0 = int(guide[gk]);
    const int g1 = gk + 1 < SamplingGrid::kMarginalGuide ? int(guide[gk + 1]) : nb - 1;
    const int jb = g0 + grid_search(m + g0, g1 - g0 + 1, u);
    const uint32_t row = g_->row(i, jb);
    const int lb = SamplingGrid::row_bits(row);
    const double inv_w = g_->inv_bin_width(jb);
    if (!lb || !(inv_w > 0))
        return r;
    const double m0 = double(m[jb]), m1 = double(m[jb + 1]);
    const double fr = m1 > m0 ? std::min(1.0, std::max(0.0, (u - m0) / (m1 - m0))) : 0.5;
    const double mu_o = detail::clamp1(g_->bin_lower(jb) + fr / inv_w);

    const int B = 1 << lb;
    const uint16_t *c = g_->row_cdf(row);
    // Isotropic: [0, pi] mirrored by half of u2. Anisotropic: all of u2 over
    // [0, 2 pi). In the row's 16-bit units, below the last (a bin of no
    // units is then never picked).
    constexpr double unit = SamplingGrid::kPhiCdfUnit;
    const bool full = g_->full_circle(), mirror = !full && u2 >= T(0.5);
    const double v = std::min(
        (full ? double(u2) : mirror ? 2.0 * double(u2) - 1.0 : 2.0 * double(u2)) * unit,
        unit - 0x1p-20);
    const int b = grid_search(c, B, int(v));  // v >= 0
    const double c0 = double(c[b]), c1 = b + 1 < B ? double(c[b + 1]) : unit;
    const double fr2 = c1 > c0 ? std::min(1.0, std::max(0.0, (v - c0) / (c1 - c0))) : 0.5;
    const double phi = (double(b) + fr2) * ((full ? kTwoPi : kPi) / B);
    // cos and sin in T: a float query's direction is rounded to float anyway.
    const T tc = std::cos(T(phi)), ts = std::sin(T(phi));
    const double cph = double(tc), sph = mirror ? -double(ts) : double(ts);

    // wo is minus the table's outgoing direction, phi_o = phi_i + phi_d (as
    // in sample()).
    const double co = cz * cph - sz * sph, so_ = sz * cph + cz * sph;
    const double sin_o = std::sqrt(std::fmax(0.0, 1.0 - mu_o * mu_o));
    r.wo.x = decltype(r.wo.x)(-sin_o * co);
    r.wo.y = decltype(r.wo.y)(-sin_o * so_);
    r.wo.z = decltype(r.wo.z)(-mu_o);
    // What eval_pdf(wi, r.wo) gives. Where directions() gives wi's unit
    // vector bit for bit as direction() did (unless a -mfma build contracted
    // the two differently), the frame's mu_i, ci, si are those above and
    // the mixture is mx.
    double zv, cv, sv, zw, cw, sw;
    if (!directions(wi, r.wo, zv, cv, sv, zw, cw, sw))
        return BSDFSample<T, V>();
    if (!take_value(grid_eval_pdf(direction_frame(zv, cv, sv, zw, cw, sw),
                                  zv == z && cv == cz && sv == sz ? &mx : nullptr),
                    r))
        return BSDFSample<T, V>();
    r.reflection = (mu_i > T(0) && mu_o < 0.0) || (mu_i < T(0) && mu_o > 0.0);
    return r;
}
