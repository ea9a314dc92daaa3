// detail::Kernels<T>: the code behind the queries of BSDF<T> (bsdf.hpp),
// a view of a Table and the grid it samples (its own or a SamplingGrid's),
// or none for the Fourier density. bsdf.hpp includes this
// file inside a namespace once per instruction set: into fbsdf for the
// translation unit's own target, and into fbsdf::avx2 under an AVX2 target
// pragma where FBSDF_DISPATCH_AVX2 holds (detail/simd/simd.hpp). The
// includer sets FBSDF_KERNELS_F16C_AT_RUN_TIME (1: binary16 rows go through
// simd::halves_to_floats when the CPU has F16C).
//
// The class body is split by job into the files it includes (frame.inl:
// directions to table coordinates; eval.inl: value and density; pairs.inl:
// the blended pairs; series.inl: the Fourier sums; azimuth.inl, zenith.inl:
// the two sampling steps' series; density.inl: the floor and the density;
// grid_density.inl: the grid sampler's density; sample.inl: sample()).
// None of them has an include guard or includes of its own.

namespace detail {

#include "types.inl"

template <typename T>
class Kernels {
public:
    // The kernels read the table's whole state (detail/table/state.hpp).
    using State = fbsdf::detail::TableState;
    // The grid sampler's arrays (detail/table/grid.hpp); nullptr: the
    // Fourier density.
    using Grid = fbsdf::detail::GridData;
    Kernels(const Table &table, const Grid *grid) noexcept
        : t_(&fbsdf::detail::table_state(table)), g_(grid) {}

    template <typename V>
    Spectrum<T> eval(const V &wi, const V &wo) const noexcept {
        return eval_frame(frame(wi, wo));
    }
    template <typename V>
    T pdf(const V &wi, const V &wo) const noexcept {
        return pdf_frame(frame(wi, wo));
    }
    template <typename V>
    EvalPdf<T> eval_pdf(const V &wi, const V &wo) const noexcept {
        return eval_pdf_frame(frame(wi, wo));
    }
    // sample.inl. Its random numbers are clamped to [0, kOneMinusEps].
    static constexpr T kOneMinusEps = T(1) - std::numeric_limits<T>::epsilon();
    template <typename V>
    BSDFSample<T, V> sample(const V &wi, T u1, T u2) const noexcept;

    Spectrum<T> eval_table(T mu_i, T phi_i, T mu_o, T phi_o) const noexcept {
        return eval_frame(angle_frame(mu_i, phi_i, mu_o, phi_o));
    }
    T pdf_table(T mu_i, T phi_i, T mu_o, T phi_o) const noexcept {
        return pdf_frame(angle_frame(mu_i, phi_i, mu_o, phi_o));
    }
    EvalPdf<T> eval_pdf_table(T mu_i, T phi_i, T mu_o, T phi_o) const noexcept {
        return eval_pdf_frame(angle_frame(mu_i, phi_i, mu_o, phi_o));
    }

    // Normalisation rho(mu_i, phi_i) = integral of F over the outgoing
    // sphere = 2 pi sum_j cos(2 j phi_i) CDF_j(mu_i, last node) (section 4).
    // This is the signed integral; the Fourier density's normaliser adds the
    // zenith floors' mass (docs/sampling.md), equal to it where no ringing is.
    T rho(T mu_i, T phi_i) const noexcept {
        detail::Incident<T> z;
        // (A NaN or infinite phi_i has no cosine: no value, as for mu_i.)
        if (!std::isfinite(phi_i) || !weights(mu_i, z.off, z.w))
            return T(0);
        z.nm = marginal_cosines(std::cos(phi_i), std::sin(phi_i), z.c2, z.s2);
        set_incident_rows(z);
        return T(kTwoPi) * z.total;
    }

#include "frame.inl"
#include "eval.inl"
#include "pairs.inl"
#include "series.inl"
#include "azimuth.inl"
#include "zenith.inl"
#include "density.inl"
#include "grid_density.inl"

    template <typename V>
    static FBSDF_INLINE bool sample_inputs(const V &wi, T &u1, T &u2, double &z, double &cz,
                                           double &sz) noexcept;
    template <typename V>
    FBSDF_NOINLINE BSDFSample<T, V> sphere_sample(const V &wi, double z, T v,
                                                  T u2) const noexcept;
    template <typename V>
    FBSDF_INLINE BSDFSample<T, V> grid_sample(const V &wi, T u1, T u2) const noexcept;
    // sample() without a grid: the defensive lobe and the two-step sampler.
    template <typename V>
    FBSDF_NOINLINE BSDFSample<T, V> fourier_sampler(const V &wi, T u1, T u2) const noexcept;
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

    const State *t_;
    const Grid *g_;  // non-empty and of the table's shape, or nullptr
};

#include "sample.inl"

}  // namespace detail
