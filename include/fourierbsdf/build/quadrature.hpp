#pragma once

// The zenith quadrature of the layering code (docs/layered.md section 2):
// Gauss-Lobatto nodes and weights on [-1, 1] (Jakob et al. 2014, section 5.1,
// use the same rule), of which a stack keeps the positive half, one
// hemisphere. For an even count n the rule has no node at 0, so the
// hemisphere has n / 2 nodes in (0, 1], the last at 1, and its weights sum
// to 1 (the rule is symmetric and integrates 1 to 2).

#include <cmath>
#include <vector>

#include "../error.hpp"

namespace fbsdf {

struct Quadrature {
    std::vector<double> nodes;    // ascending
    std::vector<double> weights;  // of the same nodes
    // Directions without weight, ascending and below nodes[0], at which the
    // layers are evaluated too (ExtraBlock, layer.hpp): the output's grazing
    // nodes (docs/layered.md section 7). Empty: the nodes alone.
    std::vector<double> extra;
};

// The directions of one hemisphere, ascending: the extra ones, then the
// nodes (index k < extra.size(): extra k; extra.size() + a: node a).
inline std::vector<double> hemisphere_directions(const Quadrature &q) {
    std::vector<double> d = q.extra;
    d.insert(d.end(), q.nodes.begin(), q.nodes.end());
    return d;
}

// n-point Gauss-Lobatto rule on [-1, 1] (n >= 2): the nodes are -1, 1 and
// the roots of P'_{n-1}, the weights 2 / (n (n - 1) P_{n-1}(x)^2). The
// interior nodes are found by Newton's method on x P_N - P_{N-1} (N = n - 1),
// which vanishes exactly where (1 - x^2) P'_N does, started from the
// Chebyshev-Gauss-Lobatto points.
inline Quadrature gauss_lobatto(int n) {
    if (n < 2)
        FBSDF_THROW Error("gauss_lobatto: expected at least 2 nodes");
    const int N = n - 1;
    Quadrature q;
    q.nodes.resize(size_t(n));
    q.weights.resize(size_t(n));
    const double pi = 3.14159265358979323846;
    for (int k = 0; k < n; ++k) {
        double x = -std::cos(pi * double(k) / double(N));
        double pn = 0.0;
        for (int it = 0; it < 100; ++it) {
            // P_0 .. P_N at x by the three-term recurrence.
            double p0 = 1.0, p1 = x;
            for (int j = 2; j <= N; ++j) {
                const double p2 = (double(2 * j - 1) * x * p1 - double(j - 1) * p0) / double(j);
                p0 = p1;
                p1 = p2;
            }
            pn = N == 0 ? 1.0 : p1;
            const double pm = N == 0 ? 0.0 : (N == 1 ? 1.0 : p0);
            if (k == 0 || k == N)
                break;  // the end points are exact
            const double dx = (x * pn - pm) / (double(n) * pn);
            x -= dx;
            if (std::fabs(dx) < 1e-16)
                break;
        }
        q.nodes[size_t(k)] = x;
        q.weights[size_t(k)] = 2.0 / (double(n) * double(N) * pn * pn);
    }
    // Exactly symmetric (the hemispheres must be mirror images).
    for (size_t k = 0; k < size_t(n / 2); ++k) {
        const size_t m = size_t(n) - 1 - k;
        const double x = 0.5 * (q.nodes[m] - q.nodes[k]), w = 0.5 * (q.weights[m] + q.weights[k]);
        q.nodes[k] = -x;
        q.nodes[m] = x;
        q.weights[k] = q.weights[m] = w;
    }
    return q;
}

// The hemisphere (0, 1] of an even n-point rule: n / 2 nodes, ascending.
inline Quadrature hemisphere_quadrature(int n) {
    if (n < 4 || n % 2 != 0)
        FBSDF_THROW Error("hemisphere_quadrature: expected an even count >= 4");
    const Quadrature full = gauss_lobatto(n);
    Quadrature h;
    for (size_t k = size_t(n / 2); k < size_t(n); ++k) {
        h.nodes.push_back(full.nodes[k]);
        h.weights.push_back(full.weights[k]);
    }
    return h;
}

}  // namespace fbsdf
