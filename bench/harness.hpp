#pragma once

// The benchmark's own small harness: query streams with fixed seeds, a timer
// that runs a callable over a query range on 1..N threads, and the median of
// repeated runs after a warm-up pass.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <exception>
#include <random>
#include <string>
#include <thread>
#include <time.h>
#include <vector>

namespace bench {

template <typename T>
struct Vec3 {
    T x = T(0), y = T(0), z = T(0);
};

enum class Stream { Incoherent, Coherent, Transmission, Repeated };

inline const char *stream_name(Stream s) {
    return s == Stream::Incoherent     ? "incoherent"
           : s == Stream::Coherent     ? "coherent"
           : s == Stream::Transmission ? "transmission"
                                       : "repeated";
}
// The stream named by stream_name; false for any other name.
inline bool stream_from_name(const std::string &name, Stream &s) {
    for (Stream c : {Stream::Incoherent, Stream::Coherent, Stream::Transmission, Stream::Repeated})
        if (name == stream_name(c)) {
            s = c;
            return true;
        }
    return false;
}

// Queries for all four calls: pairs (wi, wo) for eval / pdf / eval_pdf and
// (wi, u1, u2) for sample, in the upper hemisphere (reflection) except for
// the transmission stream.
template <typename T>
struct Queries {
    std::vector<Vec3<T>> wi, wo;
    std::vector<T> u1, u2;
    size_t size() const { return wi.size(); }
};

// Uniform over the upper hemisphere (in solid angle): z uniform in (0, 1].
inline void hemisphere(std::mt19937_64 &rng, double &x, double &y, double &z) {
    std::uniform_real_distribution<double> U(0.0, 1.0);
    z = 1.0 - U(rng);
    double r = std::sqrt(std::max(0.0, 1.0 - z * z)), phi = 2.0 * 3.14159265358979323846 * U(rng);
    x = r * std::cos(phi);
    y = r * std::sin(phi);
}

// Incoherent: every direction drawn independently. Coherent: tiles of 256
// queries (a 16 x 16 pixel tile) whose directions lie within ~0.02 rad of a
// random pair, as neighbouring camera rays hitting one surface; u1, u2 stay
// independent (each pixel has its own random numbers). Transmission: as
// incoherent with wo in the lower hemisphere (sample() is unchanged: it
// picks reflection or transmission itself). Repeated: as incoherent, each
// query kRepeat times in a row, so that its data sits in L1 and its branches
// are learnt: the time left is the instructions' own (incoherent minus
// repeated is what cache misses and mispredicted branches cost).
constexpr size_t kRepeat = 64;
template <typename T>
Queries<T> make_queries(size_t n, Stream stream, uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> U(0.0, 1.0);
    Queries<T> q;
    q.wi.resize(n);
    q.wo.resize(n);
    q.u1.resize(n);
    q.u2.resize(n);
    double bi[3] = {0, 0, 1}, bo[3] = {0, 0, 1};
    auto store = [](Vec3<T> &v, double x, double y, double z) {
        double len = std::sqrt(x * x + y * y + z * z);
        v.x = T(x / len);
        v.y = T(y / len);
        v.z = T(z / len);
    };
    for (size_t k = 0; k < n; ++k) {
        double x, y, z;
        if (stream == Stream::Repeated && k % kRepeat != 0) {
            q.wi[k] = q.wi[k - 1];
            q.wo[k] = q.wo[k - 1];
            q.u1[k] = q.u1[k - 1];
            q.u2[k] = q.u2[k - 1];
            continue;
        }
        if (stream != Stream::Coherent) {
            hemisphere(rng, x, y, z);
            store(q.wi[k], x, y, z);
            hemisphere(rng, x, y, z);
            store(q.wo[k], x, y, stream == Stream::Transmission ? -z : z);
        } else {
            if (k % 256 == 0) {
                hemisphere(rng, bi[0], bi[1], bi[2]);
                hemisphere(rng, bo[0], bo[1], bo[2]);
            }
            auto jitter = [&](const double *b, Vec3<T> &v) {
                double jx = b[0] + 0.02 * (U(rng) - 0.5), jy = b[1] + 0.02 * (U(rng) - 0.5);
                double jz = std::max(1e-4, b[2] + 0.02 * (U(rng) - 0.5));
                store(v, jx, jy, jz);
            };
            jitter(bi, q.wi[k]);
            jitter(bo, q.wo[k]);
        }
        q.u1[k] = T(U(rng));
        q.u2[k] = T(U(rng));
    }
    return q;
}

// Keeps results alive so the compiler cannot drop the timed work.
inline volatile double g_sink = 0.0;

// CPU seconds used by the whole process so far (all threads): unlike the
// wall clock it does not count time spent waiting for a core, which matters
// on a machine shared with other jobs.
inline double process_cpu_seconds() {
    timespec ts{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

struct Elapsed {
    double wall = 0.0, cpu = 0.0;  // seconds
};

// Seconds to run f(begin, end) over [0, n) split into `threads` contiguous
// ranges, one std::thread each (the caller's thread when 1).
template <typename F>
Elapsed time_once(size_t n, int threads, const F &f) {
    const double c0 = process_cpu_seconds();
    auto t0 = std::chrono::steady_clock::now();
    if (threads <= 1) {
        g_sink = g_sink + f(size_t(0), n);
    } else {
        std::vector<double> part(size_t(threads), 0.0);
        std::vector<std::thread> pool;
        for (int t = 0; t < threads; ++t)
            pool.emplace_back([&, t] {
                part[size_t(t)] = f(n * size_t(t) / size_t(threads), n * size_t(t + 1) / size_t(threads));
            });
        for (auto &th : pool)
            th.join();
        for (double p : part)
            g_sink = g_sink + p;
    }
    auto t1 = std::chrono::steady_clock::now();
    return {std::chrono::duration<double>(t1 - t0).count(), process_cpu_seconds() - c0};
}

struct Timing {
    double ns_per_call = 0.0;  // median over runs of wall time / calls
    double min_ns = 0.0, max_ns = 0.0;
    double cpu_ns = 0.0;  // median over runs of CPU time (all threads) / calls
    size_t queries = 0;   // queries per timed run
};

inline double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    size_t m = v.size();
    return m % 2 ? v[m / 2] : 0.5 * (v[m / 2 - 1] + v[m / 2]);
}

// How long the timed runs of one measurement are. run_seconds = 0: every
// run covers all n queries. Otherwise the warm-up pass estimates the time
// per call and a run covers the first n' queries, n' = run_seconds / that
// estimate clamped to [min(min_queries, n), n] and rounded down to whole
// tiles of 256 (the coherent stream), so that a slow call does not cost
// minutes and a fast one still runs long enough to time. The queries are
// random, so any prefix is a sample of the same distribution.
struct Budget {
    double run_seconds = 0.0;
    size_t min_queries = 20000;
};

// Warm-up pass: a tenth of the queries (at least 256). It faults in the
// table and trains the caches and branch predictors; with a budget it also
// gives the time per call that sizes the runs.
inline size_t warmup_queries(size_t n) {
    return std::min(n, std::max<size_t>(n / 10, 256));
}

inline size_t run_queries(size_t n, size_t warmed, double warm_seconds, const Budget &b) {
    if (!(b.run_seconds > 0.0) || warmed == 0 || !(warm_seconds > 0.0))
        return n;
    const double per_call = warm_seconds / double(warmed);
    const double want = b.run_seconds / per_call;
    const size_t lo = std::min(b.min_queries, n);
    size_t k = want >= double(n) ? n : std::max(lo, size_t(want));
    if (k < n && k % 256) {
        // Whole tiles, but never below the minimum.
        const size_t down = k - k % 256;
        k = down >= lo && down > 0 ? down : std::min(n, down + 256);
    }
    return std::max<size_t>(k, 1);
}

// One warm-up pass, then `runs` timed passes; the median pass gives ns per
// call (wall time / calls, so with several threads it is the inverse of the
// combined throughput).
template <typename F>
Timing measure(size_t n, int threads, int runs, const Budget &budget, const F &f) {
    const size_t w = warmup_queries(n);
    const Elapsed warm = time_once(w, threads, f);
    const size_t k = run_queries(n, w, warm.wall, budget);
    std::vector<double> ns, cpu;
    for (int r = 0; r < runs; ++r) {
        Elapsed e = time_once(k, threads, f);
        ns.push_back(e.wall * 1e9 / double(k));
        cpu.push_back(e.cpu * 1e9 / double(k));
    }
    Timing t;
    t.ns_per_call = median(ns);
    t.cpu_ns = median(cpu);
    t.min_ns = *std::min_element(ns.begin(), ns.end());
    t.max_ns = *std::max_element(ns.begin(), ns.end());
    t.queries = k;
    return t;
}

inline double thread_cpu_seconds() {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

// Runs job(k) for k < count on up to `threads` threads (work that is not
// timed, done between timings). The first exception is rethrown.
template <typename Job>
void parallel_for(size_t count, int threads, const Job &job) {
    std::vector<std::thread> pool;
    std::vector<std::exception_ptr> errors(count);
    std::atomic<size_t> next{0};
    const int n = std::max(1, std::min(threads, int(count)));
    for (int t = 0; t < n; ++t)
        pool.emplace_back([&] {
            for (size_t k; (k = next++) < count;) {
                try {
                    job(k);
                } catch (...) {
                    errors[k] = std::current_exception();
                }
            }
        });
    for (auto &th : pool)
        th.join();
    for (auto &e : errors)
        if (e)
            std::rethrow_exception(e);
}

}  // namespace bench
