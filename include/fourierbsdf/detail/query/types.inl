// The plain types of the query kernels (kernels.inl): a blended pair, a
// query's frame, the incident-side data of the density, the azimuthal floor.
// Included inside namespace detail of each instruction set's copy; no
// include guard, no includes.

// One of the (up to) 16 neighbouring coefficient arrays blended by the
// Catmull-Rom weights.
template <typename T>
struct PairRef {
    // Channel 0, row s = -K, column 0: float or binary16 (uint16_t) values,
    // as the table holds them; the functions templated on the storage type
    // S read them.
    const void *p;
    int K, md;
    int index;  // its slot (TableState::slot): envelope and marginal
    T w;
    int stride() const noexcept { return (2 * K + 1) * md; }  // between channels
    template <typename S>
    const S *coeffs() const noexcept {
        return static_cast<const S *>(p);
    }
};
constexpr int kChunk = 256;  // orders in phi_d processed per block
// The most orders of an isotropic pair that cosine_values and cosine_cell
// take from one table of cos(d phi_d) (the recurrence's error stays below
// 4e-12 there, Kernels::cosine_extend); longer ones go by rotation in
// blocks of kChunk. Layered tables with a smooth coat reach several hundred.
constexpr int kCosineOrders = 1024;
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
    // lo[k] on; the o outside read as the end they clamp to (TableState::slot).
    const float *cdf[4] = {nullptr, nullptr, nullptr, nullptr};
    const float *marg[4] = {nullptr, nullptr, nullptr, nullptr};
    int lo[4] = {0, 0, 0, 0}, hi[4] = {0, 0, 0, 0};
    T wz[4] = {0, 0, 0, 0};
    bool exact = true;     // marginal proved >= 0 on this mu_i segment
    T total = 0;           // integral of the zenith density g + f d mu_o / (2 pi)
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
