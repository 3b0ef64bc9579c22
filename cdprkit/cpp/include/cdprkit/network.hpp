// Forward pass of a saved guess network (cdprkit/nn.py, NumpyNetwork) in plain double precision.
//
// The same arithmetic as the numpy reference, written once more in C++ so that a batch runs in
// threads without the GIL and without numpy's temporaries: normalised features, G grouped MLPs,
// the optional polynomial skip term, de-normalisation. Nothing here is certified (the guess only
// places the interval solver's box), so plain double is fine; tests compare it with numpy.
#pragma once

#include <algorithm>
#include <atomic>
#include <cmath>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "cdprkit/interval.hpp"  // CDPRKIT_VECTOR_KERNEL

namespace cdprkit {

struct Network {
    enum class Activation { tanh, relu, logistic, silu, gelu };

    int inputs = 0;      // m cables
    int outputs = 0;     // 3 f coordinates
    int groups = 1;      // G independent MLPs, each owning outputs / G columns
    bool squared = false;  // features l_i^2 instead of l_i
    Activation activation = Activation::tanh;
    std::vector<int> widths;                   // inputs, hidden..., outputs / G
    std::vector<std::vector<double>> weights;  // per layer: G x in x out
    std::vector<std::vector<double>> biases;   // per layer: G x out
    std::vector<double> low, high;             // feature normalisation (m)
    std::vector<double> mean, std;             // output de-normalisation (3 f)
    // Polynomial skip term: monomials of [1, x] built level by level, column c of level L being
    // column parent[L][c] of level L-1 times extended feature last[L][c] (nn.py's _monomial_steps).
    std::vector<std::vector<int>> parent, last;
    std::vector<double> skip;                  // G x M x out (M monomials), empty: no skip term
    std::vector<double> residual_scale;        // G x out

    static constexpr int max_outputs = 12;  // 3 f with f <= 4

    int monomial_count() const { return parent.empty() ? inputs + 1 : static_cast<int>(parent.back().size()); }

    static Activation activation_named(const std::string& name) {
        if (name == "tanh") return Activation::tanh;
        if (name == "relu") return Activation::relu;
        if (name == "logistic") return Activation::logistic;
        if (name == "silu") return Activation::silu;
        if (name == "gelu") return Activation::gelu;
        throw std::invalid_argument("unknown activation '" + name + "'");
    }

    // Checks the sizes once, when the network is built.
    void check() const {
        if (widths.size() < 2 || widths.front() != inputs || widths.back() * groups != outputs)
            throw std::invalid_argument("network widths do not match its inputs and outputs");
        if (outputs > max_outputs) throw std::invalid_argument("at most 12 network outputs (4 reference points)");
        if (weights.size() != widths.size() - 1 || biases.size() != weights.size())
            throw std::invalid_argument("one weight matrix and bias per layer needed");
        for (std::size_t j = 0; j + 1 < widths.size(); ++j)
            if (weights[j].size() != std::size_t(groups) * widths[j] * widths[j + 1] ||
                biases[j].size() != std::size_t(groups) * widths[j + 1])
                throw std::invalid_argument("layer " + std::to_string(j) + " has the wrong size");
        if (low.size() != std::size_t(inputs) || high.size() != std::size_t(inputs) ||
            mean.size() != std::size_t(outputs) || std.size() != std::size_t(outputs))
            throw std::invalid_argument("normalisation arrays have the wrong size");
        if (parent.size() != last.size()) throw std::invalid_argument("monomial tables do not match");
        if (!skip.empty()) {
            const std::size_t out = widths.back();
            if (skip.size() != std::size_t(groups) * monomial_count() * out ||
                residual_scale.size() != std::size_t(groups) * out)
                throw std::invalid_argument("skip term has the wrong size");
        }
    }

    double activate(double v) const {
        switch (activation) {
            case Activation::tanh: return std::tanh(v);
            case Activation::relu: return v > 0.0 ? v : 0.0;
            case Activation::logistic: return 0.5 * (1.0 + std::tanh(0.5 * v));
            case Activation::silu: return v * (0.5 * (1.0 + std::tanh(0.5 * v)));
            case Activation::gelu: return 0.5 * v * (1.0 + std::erf(v / std::sqrt(2.0)));
        }
        return v;
    }

    // y[0..per) = sum over c < count of v(c) S[c, 0..per), summed in the order of c (the same sums as
    // a plain loop, bit for bit). For the usual widths (P > 0: 12 outputs, 9 planar) the
    // accumulators stay in vector registers; the skip term is most of the network's work.
    template <int P, class Coefficient>
    CDPRKIT_INLINE static void rows_sum(int count, int per, Coefficient v, const double* __restrict S,
                                        double* __restrict y) {
        if constexpr (P > 0) {
            double acc[P] = {};
            for (int c = 0; c < count; ++c) {
                const double s = v(c);
                const double* __restrict row = S + std::size_t(c) * P;
                for (int k = 0; k < P; ++k) acc[k] += s * row[k];
            }
            for (int k = 0; k < P; ++k) y[k] = acc[k];
        } else {
            for (int k = 0; k < per; ++k) y[k] = 0.0;
            for (int c = 0; c < count; ++c) {
                const double s = v(c);
                const double* __restrict row = S + std::size_t(c) * per;
                for (int k = 0; k < per; ++k) y[k] += s * row[k];
            }
        }
    }

    template <class Coefficient>
    CDPRKIT_INLINE static void skip_sum(int count, int per, Coefficient v, const double* S, double* y) {
        if (per == 12) rows_sum<12>(count, per, v, S, y);
        else if (per == 9) rows_sum<9>(count, per, v, S, y);
        else rows_sum<0>(count, per, v, S, y);
    }

    // One sample: lengths (m) -> outputs (3 f). scratch is reused between calls of one thread.
    // (AVX2 where the CPU has it: the products are most of the time; see interval.hpp.)
    CDPRKIT_VECTOR_KERNEL
    void evaluate(const double* lengths, double* out, std::vector<double>& scratch) const {
        int widest = 0;
        for (int w : widths) widest = std::max(widest, w);
        const int M = monomial_count();
        scratch.resize(inputs + 2 * std::size_t(widest) + 2 * std::size_t(M) + inputs + 1);
        double* x = scratch.data();
        double* a = x + inputs;
        double* b = a + widest;
        double* mono = b + widest;
        double* next = mono + M;
        for (int i = 0; i < inputs; ++i) {
            double f = squared ? lengths[i] * lengths[i] : lengths[i];
            x[i] = 2.0 * (f - low[i]) / (high[i] - low[i]) - 1.0;
        }
        double* ext = next + M;  // [1, x] (inputs + 1 values)
        if (!skip.empty()) {  // monomials of [1, x], level by level; the last one is fused with its product
            ext[0] = 1.0;
            std::copy(x, x + inputs, ext + 1);
            std::copy(ext, ext + inputs + 1, mono);
            for (std::size_t L = 0; L + 1 < parent.size(); ++L) {
                const std::vector<int>& p = parent[L];
                const std::vector<int>& q = last[L];
                for (std::size_t c = 0; c < p.size(); ++c) next[c] = mono[p[c]] * ext[q[c]];
                std::copy(next, next + p.size(), mono);
            }
        }
        const int per = widths.back();
        const int layers = static_cast<int>(weights.size());
        for (int g = 0; g < groups; ++g) {
            const double* h = x;
            for (int j = 0; j < layers; ++j) {
                const int in = widths[j], width = widths[j + 1];
                const double* W = weights[j].data() + std::size_t(g) * in * width;
                const double* bias = biases[j].data() + std::size_t(g) * width;
                double* __restrict o = (j % 2 == 0) ? a : b;
                for (int k = 0; k < width; ++k) o[k] = 0.0;
                for (int i = 0; i < in; ++i) {
                    const double hi = h[i];
                    const double* __restrict row = W + std::size_t(i) * width;
                    for (int k = 0; k < width; ++k) o[k] += hi * row[k];
                }
                for (int k = 0; k < width; ++k) o[k] += bias[k];
                if (j + 1 < layers)
                    for (int k = 0; k < width; ++k) o[k] = activate(o[k]);
                h = o;
            }
            double* y = out + g * per;
            if (skip.empty()) {
                std::copy(h, h + per, y);
            } else {
                const double* S = skip.data() + std::size_t(g) * M * per;
                const double* scale = residual_scale.data() + std::size_t(g) * per;
                double sum[max_outputs];
                if (parent.empty()) {
                    skip_sum(M, per, [&](int c) { return mono[c]; }, S, sum);
                } else {  // the last level's monomial c is parent(c) of the level before times last(c)
                    const int* __restrict p = parent.back().data();
                    const int* __restrict q = last.back().data();
                    skip_sum(M, per, [&](int c) { return mono[p[c]] * ext[q[c]]; }, S, sum);
                }
                for (int k = 0; k < per; ++k) y[k] = h[k] * scale[k] + sum[k];
            }
        }
        for (int k = 0; k < outputs; ++k) out[k] = out[k] * std[k] + mean[k];
    }

    // count samples: lengths (count x m) -> out (count x 3 f), on `threads` threads.
    void evaluate_batch(const double* lengths, std::size_t count, double* out, int threads) const {
        std::atomic<std::size_t> next{0};
        auto work = [&] {
            std::vector<double> scratch;
            for (std::size_t start; (start = next.fetch_add(64)) < count;)
                for (std::size_t i = start; i < std::min(count, start + 64); ++i)
                    evaluate(lengths + i * inputs, out + i * outputs, scratch);
        };
        int t = std::max(1, std::min<int>(threads, static_cast<int>((count + 63) / 64)));
        if (t <= 1) {
            work();
            return;
        }
        std::vector<std::thread> pool;
        for (int k = 0; k < t; ++k) pool.emplace_back(work);
        for (auto& th : pool) th.join();
    }
};

}  // namespace cdprkit
