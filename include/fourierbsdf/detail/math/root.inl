// detail::bracketed_root (root.hpp), without include guard or includes: root.hpp
// includes it into fbsdf::detail, and bsdf.hpp once more into the AVX2 copy's
// namespace, so that the copy's steps inline into it.

// Root of a non-decreasing residual in [a, b], the residual < 0 at a and
// > 0 at b (or a CDF that rings a little: any sign change will do), from the
// first guess t. step(t, next) returns the residual at t and sets `next` to
// the solver's next iterate from t (Newton's, Halley's), or to NaN where
// that is not defined. The bracket only shrinks; an iterate outside it is
// replaced by its midpoint, so the loop ends on a CDF that is locally not
// monotone. Stops where |residual| <= tol, where the bracket is at most
// `width` wide, or after max_iterations steps; returns the last t, at which
// step() was called last (its side effects are the caller's).
template <typename T, typename Step>
inline T bracketed_root(T a, T b, T t, T tol, T width, int max_iterations, Step &&step) noexcept {
    for (int it = 0;; ++it) {
        if (!(t > a && t < b))
            t = T(0.5) * (a + b);
        T next;
        const T r = step(t, next);
        if (std::abs(r) <= tol || b - a <= width || it + 1 >= max_iterations)
            break;
        if (r < T(0))
            a = t;
        else
            b = t;
        t = next == next ? next : T(0.5) * (a + b);
    }
    return t;
}
