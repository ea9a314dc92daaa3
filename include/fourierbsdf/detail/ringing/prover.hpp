#pragma once

// CellProver: the control series of a spline cell (the blend in the
// Bernstein basis of both segment parameters, one Fourier series per control
// point), each bounded by SeriesMinimum: proves a cell's blended series
// non-negative where the envelope rule cannot (docs/sampling.md).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "../fp_contract.hpp"
#include "../table/state.hpp"
#include "bounds.hpp"
#include "series_minimum.hpp"

FBSDF_NO_CONTRACT_BEGIN
namespace fbsdf {
namespace detail {

// The exact Bernstein form of the blend over one spline cell: with
// w_a(t) = sum_l bi[a][l] B_l(t) (weight_bernstein), the blend
// sum_ab w_a(t) w_b(u) S_ab is sum_lm B_l(t) B_m(u) Q_lm with
// Q_lm = sum_ab bi[a][l] bo[b][m] S_ab, one series of the stored layout. The
// B_l B_m are >= 0 and sum to 1, so min_lm min_phi Q_lm >= 0 proves the blend
// >= 0 on the whole cell; the sum over pairs is taken before the minimum, so
// neighbouring lobes cancel as they do in the blend (the per-bin envelopes of
// cell_lower_bound mix minima of some pairs with maxima of others). The
// corner control series are node pairs and the edge ones are shared by two
// cells, so their verdicts are cached.
class CellProver {
public:
    // `minimum`: the scratch of the envelopes, shared (its transforms are
    // the largest buffers of a table's construction).
    CellProver(const TableState &table, int max_k, SeriesMinimum &minimum)
        : t_(table), n_(table.node_count()), nm_(max_k + 1), minimum_(minimum) {
        const size_t n = size_t(n_), ns = n - 1;
        for (int kind = 0; kind < 2; ++kind) {
            corner_[kind].init(n);
            edge_u_[kind].init(ns * 2);
            edge_t_[kind].init(n * 2);
        }
    }
    // h >= 0 on cell (ki, ko) for every phi_d (and phi_i), resp. the marginal;
    // bi, bo: the weight_bernstein of segments ki and ko.
    bool azimuth(int ki, int ko, const double (*bi)[4], const double (*bo)[4]) {
        bi_ = bi[0];
        bo_ = bo[0];
        return cell(ki, ko, kAzimuth);
    }
    bool marginal(int ki, int ko, const double (*bi)[4], const double (*bo)[4]) {
        bi_ = bi[0];
        bo_ = bo[0];
        if (cell(ki, ko, kMarginal))
            return true;
        // Control points can be negative where the marginal is not: halve
        // the cell in t and u (de Casteljau) and prove the quarters. Cheap:
        // the marginal has max_k + 1 coefficients.
        const std::vector<double> net = marginal_net(ki, ko);
        return prove_subdivided(net.data(), kSubdivisions);
    }

    // A lower bound of the marginal over cell (ki, ko), every phi_i: for
    // a cell it could not prove, the negative part of this is the cell's
    // zenith floor (docs/sampling.md, "The density"). On an isotropic
    // table halving down to parts of 1/64 of the cell leaves the bound
    // within a small fraction of the marginal's curvature over a part; on
    // an anisotropic one each control point needs a series bound, and the
    // cell's own net is taken as it is (halving cost up to 29 % of a load
    // for a change in the weights' variance in the fifth digit).
    double marginal_lower_bound(int ki, int ko, const double (*bi)[4], const double (*bo)[4]) {
        bi_ = bi[0];
        bo_ = bo[0];
        const std::vector<double> net = marginal_net(ki, ko);
        double seen = std::numeric_limits<double>::infinity();
        int budget = kFloorParts;
        const double low = lower_bound_subdivided(net.data(), nm_ == 1 ? 6 : 0, seen, budget);
        return std::min(low, seen);
    }

private:
    static constexpr int kSubdivisions = 4;
    // Parts a cell's zenith floor may cut it into: the cost of a load stays
    // bounded on a table whose every cell rings.
    static constexpr int kFloorParts = 256;

    // net: 16 control series (l * 4 + m) of nm_ coefficients.
    bool prove_subdivided(const double *net, int depth) {
        bool all = true;
        for (int lm = 0; lm < 16; ++lm) {
            if (minimum_(net + size_t(lm) * size_t(nm_), 0, nm_) >= 0)
                continue;
            all = false;
            const int l = lm / 4, m = lm % 4;
            if ((l == 0 || l == 3) && (m == 0 || m == 3))
                return false;  // a corner is the marginal itself there
        }
        if (all)
            return true;
        if (depth == 0)
            return false;
        std::vector<double> quarters(4 * 16 * size_t(nm_));
        quarter(net, quarters.data());
        for (int q = 0; q < 4; ++q)
            if (!prove_subdivided(quarters.data() + size_t(q) * 16 * size_t(nm_), depth - 1))
                return false;
        return true;
    }

    // The nets of the four quarters of a cell (halves in t and in u, de
    // Casteljau), 16 control series of nm_ coefficients each, quarter
    // ht * 2 + hu at out + (ht * 2 + hu) * 16 * nm_.
    void quarter(const double *net, double *out) const {
        // Halves of a cubic's control points p0..p3 at 1/2.
        auto split = [](const double p[4], double lo[4], double hi[4]) {
            const double p01 = 0.5 * (p[0] + p[1]), p12 = 0.5 * (p[1] + p[2]),
                         p23 = 0.5 * (p[2] + p[3]), a = 0.5 * (p01 + p12), b = 0.5 * (p12 + p23),
                         mid = 0.5 * (a + b);
            lo[0] = p[0], lo[1] = p01, lo[2] = a, lo[3] = mid;
            hi[0] = mid, hi[1] = b, hi[2] = p23, hi[3] = p[3];
        };
        const size_t L = size_t(nm_);
        for (size_t j = 0; j < L; ++j) {
            double t_half[2][4][4];  // [half in t][l][m]
            for (int m = 0; m < 4; ++m) {
                double p[4], lo[4], hi[4];
                for (int l = 0; l < 4; ++l)
                    p[l] = net[size_t(l * 4 + m) * L + j];
                split(p, lo, hi);
                for (int l = 0; l < 4; ++l) {
                    t_half[0][l][m] = lo[l];
                    t_half[1][l][m] = hi[l];
                }
            }
            for (int ht = 0; ht < 2; ++ht)
                for (int l = 0; l < 4; ++l) {
                    double lo[4], hi[4];
                    split(t_half[ht][l], lo, hi);
                    for (int m = 0; m < 4; ++m) {
                        out[(size_t(ht * 2 + 0) * 16 + size_t(l * 4) + size_t(m)) * L + j] = lo[m];
                        out[(size_t(ht * 2 + 1) * 16 + size_t(l * 4) + size_t(m)) * L + j] = hi[m];
                    }
                }
        }
    }
    // A lower bound of the marginal on a part of a cell (its net): the least
    // control point (each bounded over phi_i), tightened by halving (depth
    // levels) where it is negative, branch and bound: a part whose least
    // control point is not below `seen`, the least value of the marginal
    // found at a corner so far, cannot hold anything lower than that value.
    // `budget`: parts this cell may still be cut into (each halving takes
    // four); where it runs out a part keeps its own bound, which still holds.
    double lower_bound_subdivided(const double *net, int depth, double &seen, int &budget) {
        const size_t L = size_t(nm_);
        double least = std::numeric_limits<double>::infinity();
        for (int lm = 0; lm < 16; ++lm) {
            const double *q = net + size_t(lm) * L;
            const int l = lm / 4, m = lm % 4;
            if ((l == 0 || l == 3) && (m == 0 || m == 3))
                seen = std::min(seen, series_sample_min(q));
            least = std::min(least, minimum_(q, 0, nm_));
        }
        if (least >= 0 || least >= seen || depth == 0 || budget < 4)
            return least;
        budget -= 4;
        std::vector<double> quarters(4 * 16 * L);
        quarter(net, quarters.data());
        double low = std::numeric_limits<double>::infinity();
        for (int q = 0; q < 4; ++q)
            low = std::min(low, lower_bound_subdivided(quarters.data() + size_t(q) * 16 * L,
                                                       depth - 1, seen, budget));
        return low;
    }
    // The least of a corner's series (the marginal itself there, a cosine
    // series in 2 phi_i) at 16 values of phi_i: values it takes, so not below
    // its minimum.
    double series_sample_min(const double *c) const {
        if (nm_ == 1)
            return c[0];
        double least = std::numeric_limits<double>::infinity();
        for (int q = 0; q < 16; ++q) {
            double v = 0;
            for (int j = 0; j < nm_; ++j)
                v += c[j] * std::cos(double(j * q) * (kPi / 8.0));
            least = std::min(least, v);
        }
        return least;
    }

    // The 16 control series Q_lm of the marginal on cell (ki, ko), l * 4 + m.
    std::vector<double> marginal_net(int ki, int ko) const {
        std::vector<double> net(size_t(16) * size_t(nm_));
        for (int l = 0; l < 4; ++l)
            for (int m = 0; m < 4; ++m)
                marginal_control(ki, ko, l, m, net.data() + size_t(l * 4 + m) * size_t(nm_));
        return net;
    }
    // Control series Q_lm of the marginal on cell (ki, ko): nm_ coefficients
    // of the cosine series in 2 phi_i.
    void marginal_control(int ki, int ko, int l, int m, double *out) const {
        const double *bi = bi_, *bo = bo_;
        std::fill(out, out + nm_, 0.0);
        for (int a = 0; a < 4; ++a)
            for (int b = 0; b < 4; ++b) {
                const int i = ki - 1 + a, o = ko - 1 + b;
                const double w = bi[a * 4 + l] * bo[b * 4 + m];
                if (i < 0 || i >= n_ || o < 0 || o >= n_ || w == 0)
                    continue;
                const float *mg = t_.marginal(i, o);
                for (int j = 0; j < nm_; ++j)
                    out[j] += w * double(mg[j]);
            }
    }
    enum : uint8_t { kUnknown = 0, kProved = 1, kRefuted = 2 };
    enum { kAzimuth = 0, kMarginal = 1 };

    bool cell(int ki, int ko, int kind) {
        // Corners, then edges, then the interior: the cheap cached verdicts first.
        static const int order[16][2] = {{0, 0}, {0, 3}, {3, 0}, {3, 3}, {0, 1}, {0, 2},
                                         {3, 1}, {3, 2}, {1, 0}, {2, 0}, {1, 3}, {2, 3},
                                         {1, 1}, {1, 2}, {2, 1}, {2, 2}};
        for (const auto &lm : order) {
            const int l = lm[0], m = lm[1];
            const bool end_l = l == 0 || l == 3, end_m = m == 0 || m == 3;
            uint8_t *cache = nullptr;
            if (end_l && end_m)
                cache = corner_[kind].row(ki + l / 3) + ko + m / 3;
            else if (end_l)
                cache = edge_u_[kind].row(ki + l / 3) + size_t(ko) * 2 + (m - 1);
            else if (end_m)
                cache = edge_t_[kind].row(ki) + size_t(ko + m / 3) * 2 + (l - 1);
            uint8_t verdict = cache ? *cache : uint8_t(kUnknown);
            if (verdict == kUnknown) {
                verdict = control_series_min(ki, ko, l, m, kind) >= 0 ? kProved : kRefuted;
                if (cache)
                    *cache = verdict;
            }
            if (verdict == kRefuted)
                return false;
        }
        return true;
    }

    // Lower bound of min Q_lm over phi (and phi_i) on cell (ki, ko).
    double control_series_min(int ki, int ko, int l, int m, int kind) {
        const double *bi = bi_, *bo = bo_;
        double wt[4][4];
        int K = 0, md = 0;
        for (int a = 0; a < 4; ++a)
            for (int b = 0; b < 4; ++b) {
                const int i = ki - 1 + a, o = ko - 1 + b;
                wt[a][b] = 0;
                if (i < 0 || i >= n_ || o < 0 || o >= n_)
                    continue;
                const auto &p = t_.pair(i, o);
                wt[a][b] = bi[a * 4 + l] * bo[b * 4 + m];
                if (p.ms == 0 || wt[a][b] == 0)
                    continue;
                K = std::max(K, int(p.ms / 2));
                md = std::max(md, int(p.md));
            }
        if (kind == kMarginal) {
            q_.resize(size_t(nm_));
            marginal_control(ki, ko, l, m, q_.data());
            return minimum_(q_.data(), 0, nm_);  // cosine series in 2 phi_i
        }
        if (md == 0)
            return 0;
        q_.assign(size_t(2 * K + 1) * size_t(md), 0.0);
        for (int a = 0; a < 4; ++a)
            for (int b = 0; b < 4; ++b) {
                const int i = ki - 1 + a, o = ko - 1 + b;
                if (i < 0 || i >= n_ || o < 0 || o >= n_ || wt[a][b] == 0)
                    continue;
                const auto &p = t_.pair(i, o);
                const int pk = int(p.ms / 2), pmd = int(p.md);
                const float *c = t_.pair_coeffs(p, pair_scratch_);
                for (int s = -pk; s <= pk; ++s) {
                    double *row = q_.data() + size_t(K + s) * size_t(md);
                    const float *src = c + size_t(pk + s) * size_t(pmd);
                    for (int d = 0; d < pmd; ++d)
                        row[d] += wt[a][b] * double(src[d]);
                }
            }
        return minimum_(q_.data(), K, md);
    }

    const TableState &t_;
    const double *bi_ = nullptr, *bo_ = nullptr;  // the cell's weights (row-major 4 x 4)
    int n_, nm_;
    // Verdicts of control series shared between cells, by mu_i row (node
    // row for corners and u-edges, segment row for t-edges). Cells are
    // proved row after row, so two rows are live at a time: O(n) scratch
    // instead of O(n^2) (loading holds at most 1.5 x the file).
    class RowCache {
    public:
        void init(size_t width) {
            width_ = width;
            v_.assign(2 * width, kUnknown);
        }
        uint8_t *row(int r) {
            const int slot = r & 1;
            if (tag_[slot] != r) {
                std::fill(v_.begin() + std::ptrdiff_t(size_t(slot) * width_),
                          v_.begin() + std::ptrdiff_t(size_t(slot + 1) * width_),
                          uint8_t(kUnknown));
                tag_[slot] = r;
            }
            return v_.data() + size_t(slot) * width_;
        }

    private:
        std::vector<uint8_t> v_;
        size_t width_ = 0;
        int tag_[2] = {-1, -1};
    };
    RowCache corner_[2], edge_u_[2], edge_t_[2];
    std::vector<double> q_;
    std::vector<float> pair_scratch_;  // a binary16 pair decoded (TableData::pair_coeffs)
    SeriesMinimum &minimum_;
};

}  // namespace detail
}  // namespace fbsdf
FBSDF_NO_CONTRACT_END
