// minipt: piecewise-constant 1D and 2D distributions (light selection, triangle
// areas, environment maps).
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

namespace minipt {

class Distribution1D {
public:
    Distribution1D() = default;
    explicit Distribution1D(std::vector<float> weights) : func_(std::move(weights)) {
        cdf_.assign(func_.size() + 1, 0.0);
        double acc = 0.0;
        for (size_t i = 0; i < func_.size(); ++i) {
            func_[i] = func_[i] > 0.0f ? func_[i] : 0.0f;  // also drops NaN
            acc += func_[i];
            cdf_[i + 1] = acc;
        }
        total_ = acc;
        if (acc > 0.0)
            for (double &c : cdf_) c /= acc;
    }

    size_t size() const { return func_.size(); }
    double total() const { return total_; }
    float pmf(size_t i) const { return total_ > 0.0 ? float(func_[i] / total_) : 0.0f; }

    // Index drawn with probability weight / total; *u_remapped receives the
    // position of u within the chosen cell, so u can be reused.
    size_t sample_discrete(float u, float *pmf_out, float *u_remapped = nullptr) const {
        const size_t i = find(u);
        if (pmf_out) *pmf_out = pmf(i);
        if (u_remapped) *u_remapped = float(within(i, u));
        return i;
    }

    // Continuous sample on [0, 1); *pdf_out receives the density in x.
    float sample_continuous(float u, float *pdf_out, size_t *index) const {
        const size_t i = find(u);
        if (pdf_out) *pdf_out = density(i);
        if (index) *index = i;
        return float((double(i) + within(i, u)) / double(func_.size()));
    }

    // Density in x of cell i.
    float density(size_t i) const {
        return total_ > 0.0 ? float(func_[i] * double(func_.size()) / total_) : 0.0f;
    }
    size_t cell(float x) const {
        const long i = long(x * float(func_.size()));
        return size_t(std::clamp(i, 0L, long(func_.size()) - 1));
    }

private:
    double within(size_t i, float u) const {
        const double w = cdf_[i + 1] - cdf_[i];
        const double r = w > 0.0 ? (double(u) - cdf_[i]) / w : 0.0;
        return std::min(std::max(r, 0.0), 0.99999994);
    }
    // Last i with cdf[i] <= u among the non-empty cells.
    size_t find(float u) const {
        const size_t n = func_.size();
        auto it = std::upper_bound(cdf_.begin(), cdf_.end(), double(u));
        size_t i = size_t(std::max<long>(0, long(it - cdf_.begin()) - 1));
        i = std::min(i, n - 1);
        while (i + 1 < n && func_[i] <= 0.0f) ++i;  // u on the boundary of an empty cell
        while (i > 0 && func_[i] <= 0.0f) --i;
        return i;
    }

    std::vector<float> func_;
    std::vector<double> cdf_;
    double total_ = 0.0;
};

// Density over [0, 1)^2: a marginal over rows (v), a conditional per row (u).
class Distribution2D {
public:
    Distribution2D() = default;
    Distribution2D(const std::vector<float> &weights, int nu, int nv) : nv_(nv) {
        std::vector<float> row_sums(static_cast<size_t>(nv));
        conditional_.reserve(size_t(nv));
        for (int v = 0; v < nv; ++v) {
            std::vector<float> row(weights.begin() + long(v) * nu,
                                   weights.begin() + long(v + 1) * nu);
            conditional_.emplace_back(std::move(row));
            row_sums[size_t(v)] = float(conditional_.back().total());
        }
        marginal_ = Distribution1D(std::move(row_sums));
    }

    bool valid() const { return nv_ > 0 && marginal_.total() > 0.0; }

    // (u, v) in [0, 1)^2 and the density in (u, v).
    void sample(float u1, float u2, float *u, float *v, float *pdf) const {
        float pv = 0.0f, pu = 0.0f;
        size_t row = 0;
        *v = marginal_.sample_continuous(u1, &pv, &row);
        *u = conditional_[row].sample_continuous(u2, &pu, nullptr);
        *pdf = pv * pu;
    }

    float pdf(float u, float v) const {
        const size_t row = marginal_.cell(v);
        const Distribution1D &c = conditional_[row];
        return marginal_.density(row) * c.density(c.cell(u));
    }

private:
    int nv_ = 0;
    std::vector<Distribution1D> conditional_;
    Distribution1D marginal_;
};

}  // namespace minipt
