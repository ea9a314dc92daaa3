// Many threads querying one table: every const query must give,
// under contention, exactly the answer it gives on one thread, and
// ThreadSanitizer (scripts/run-sanitizers.sh builds this file alone with
// -fsanitize=thread) must see no data race. Tables are also loaded, and
// BSDF views made, concurrently, and one load's grid is built on several
// threads (LoadOptions::threads).

#include <catch2/catch.hpp>

#include <fourierbsdf/fourierbsdf.hpp>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "support/grid_checks.hpp"
#include "support/temp_dir.hpp"
#include "support/test_tables.hpp"

namespace test_threads {

namespace {

struct Dir {
    double x = 0, y = 0, z = 0;
};

// An RGB table with reflection and transmission, made in code: anisotropic
// with orders |s| <= K in phi_s (K = 0: isotropic).
fbsdf::TableData threads_table(int K = 2) {
    fbsdf::TableData d;
    const int m = 12;
    for (int k = 0; k < m; ++k)
        d.nodes.push_back(-1.0f + float(k) / float(m - 1));
    for (int k = 0; k < m; ++k)
        d.nodes.push_back(float(k) / float(m - 1));
    d.channels = 3;
    d.eta = 1.5f;
    const int n = int(d.nodes.size()), md = 24;
    d.pairs.resize(size_t(n) * n);
    for (int i = 0; i < n; ++i)
        for (int o = 0; o < n; ++o) {
            auto &p = d.pairs[size_t(i) * n + o];
            p.offset = uint32_t(d.coeffs.size());
            p.ms = 2 * K + 1;
            p.md = md;
            const double mirror = double(d.nodes[size_t(o)]) + d.nodes[size_t(i)];
            const double r = 0.05 + std::exp(-mirror * mirror / 0.08);
            for (int c = 0; c < 3; ++c)
                for (int s = -K; s <= K; ++s)
                    for (int j = 0; j < md; ++j) {
                        // Fejer weights keep every pair's series positive.
                        double v = r * (1.0 - double(j) / md) * (j ? 2.0 : 1.0) / md;
                        if (s != 0)
                            v *= 0.1 / (1 + std::abs(s));
                        d.coeffs.push_back(float(v * (1.0 + 0.1 * c)));
                    }
        }
    return d;
}

struct Query {
    Dir wi, wo;
    double u1, u2;
};

std::vector<Query> make_queries(int count, uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    auto sphere = [&] {
        const double z = 2 * u(rng) - 1, phi = 2 * fbsdf::kPi * u(rng);
        const double s = std::sqrt(std::max(0.0, 1 - z * z));
        return Dir{s * std::cos(phi), s * std::sin(phi), z};
    };
    std::vector<Query> q(static_cast<size_t>(count));
    for (Query &x : q)
        x = {sphere(), sphere(), u(rng), u(rng)};
    return q;
}

// Every answer to one query, as raw bits (so "equal" means bit-identical).
struct Answer {
    double v[16];
    bool operator==(const Answer &o) const { return std::memcmp(v, o.v, sizeof v) == 0; }
};

template <typename T>
void put(Answer &a, int &k, T x) {
    a.v[k++] = double(x);
}

Answer answer(const fbsdf::BSDF<double> &bd, const fbsdf::BSDF<float> &bf, const Query &q) {
    Answer a;
    std::memset(&a, 0, sizeof a);
    int k = 0;
    const fbsdf::Spectrum<double> e = bd.eval(q.wi, q.wo);
    put(a, k, e[0]);
    put(a, k, e[1]);
    put(a, k, e[2]);
    put(a, k, bd.pdf(q.wi, q.wo));
    const auto ep = bd.eval_pdf(q.wi, q.wo);
    put(a, k, ep.pdf);
    const auto s = bd.sample(q.wi, q.u1, q.u2);
    put(a, k, s.pdf);
    put(a, k, s.wo.x);
    put(a, k, s.wo.z);
    put(a, k, s.weight[1]);
    put(a, k, s.valid ? 1 : 0);
    struct F {
        float x, y, z;
    } wi{float(q.wi.x), float(q.wi.y), float(q.wi.z)}, wo{float(q.wo.x), float(q.wo.y),
                                                          float(q.wo.z)};
    put(a, k, bf.eval(wi, wo)[2]);
    put(a, k, bf.pdf(wi, wo));
    const auto sf = bf.sample(wi, float(q.u1), float(q.u2));
    put(a, k, sf.pdf);
    put(a, k, sf.wo.y);
    put(a, k, bf.rho(float(q.wi.z), 0.5f));
    put(a, k, bd.radiance_scale(q.wi, q.wo));
    return a;
}

// ThreadSanitizer finds a race from one unordered pair of accesses (it
// tracks happens-before, not timing) and runs ~10x slower: fewer queries.
#if defined(__SANITIZE_THREAD__)
constexpr int kQueryScale = 10;
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
constexpr int kQueryScale = 10;
#else
constexpr int kQueryScale = 1;
#endif
#else
constexpr int kQueryScale = 1;
#endif

unsigned thread_count() {
    // Oversubscribe the 2-core machines on purpose: contention is the point.
    return std::max(8u, std::thread::hardware_concurrency());
}

}  // namespace

TEST_CASE("many threads querying one table get the single-thread answers", "[threads]") {
    const fbsdf::Table table = fbsdf::Table::from_data(threads_table());
    const std::vector<Query> queries = make_queries(3000 / kQueryScale, 2024);
    std::vector<Answer> expected;
    {
        const fbsdf::BSDF<double> bd(table);
        const fbsdf::BSDF<float> bf(table);
        for (const Query &q : queries)
            expected.push_back(answer(bd, bf, q));
    }
    long valid = 0;
    for (const Answer &a : expected)
        valid += a.v[9] != 0;
    REQUIRE(valid > 2500 / kQueryScale);  // the queries really exercise sampling

    const unsigned nt = thread_count();
    std::atomic<long> mismatches{0}, done{0};
    std::atomic<bool> go{false};
    std::vector<std::thread> threads;
    for (unsigned t = 0; t < nt; ++t)
        threads.emplace_back([&, t] {
            // Each thread has its own views (they are light) and walks the
            // queries in its own order, so threads hit the same pairs at
            // different times.
            const fbsdf::BSDF<double> bd(table);
            const fbsdf::BSDF<float> bf(table);
            while (!go.load())
                std::this_thread::yield();
            const size_t n = queries.size(), stride = 2 * t + 1;
            for (int pass = 0; pass < 2; ++pass)
                for (size_t k = 0; k < n; ++k) {
                    const size_t idx = (k * stride + t * 97) % n;
                    if (!(answer(bd, bf, queries[idx]) == expected[idx]))
                        ++mismatches;
                    ++done;
                }
        });
    go = true;
    for (auto &th : threads)
        th.join();
    INFO(nt << " threads");
    CHECK(done.load() == long(nt) * 2 * long(queries.size()));
    CHECK(mismatches.load() == 0);
}

TEST_CASE("one shared BSDF view used by many threads", "[threads]") {
    // An anisotropic table without a sampling grid, then with one (the grid
    // sampler reads it only), then an isotropic table with one.
    const int config = GENERATE(0, 1, 2);
    const bool with_grid = config > 0;
    INFO((with_grid ? "with" : "without") << " a sampling grid, K = " << (config == 2 ? 0 : 2));
    const fbsdf::Table table = fbsdf::Table::from_data(threads_table(config == 2 ? 0 : 2));
    const fbsdf::SamplingGrid grid = with_grid ? fbsdf::SamplingGrid(table) : fbsdf::SamplingGrid();
    REQUIRE(grid.empty() == !with_grid);
    const fbsdf::BSDF<double> bd(table, grid);
    const fbsdf::BSDF<float> bf(table, grid);
    const std::vector<Query> queries = make_queries(1000 / kQueryScale, 77);
    std::vector<Answer> expected;
    for (const Query &q : queries)
        expected.push_back(answer(bd, bf, q));
    std::atomic<long> mismatches{0};
    std::vector<std::thread> threads;
    for (unsigned t = 0; t < thread_count(); ++t)
        threads.emplace_back([&, t] {
            for (size_t k = 0; k < queries.size(); ++k) {
                const size_t idx = (k + t * 131) % queries.size();
                if (!(answer(bd, bf, queries[idx]) == expected[idx]))
                    ++mismatches;
            }
        });
    for (auto &th : threads)
        th.join();
    CHECK(mismatches.load() == 0);
}

TEST_CASE("tables loaded concurrently from one file are identical", "[threads]") {
    const std::string path = fbsdf_test::case_temp_path("threads_table.bsdf");
    fbsdf::save_scatfun(fbsdf::Table::from_data(threads_table()), path);
    const fbsdf::Table ref = fbsdf::Table::load(path);
    const std::vector<Query> queries = make_queries(200, 5);
    std::atomic<long> mismatches{0}, failures{0};
    std::vector<std::thread> threads;
    for (unsigned t = 0; t < thread_count(); ++t)
        threads.emplace_back([&] {
            try {
                const fbsdf::Table mine = fbsdf::Table::load(path);
                const fbsdf::BSDF<double> a(mine), b(ref);
                const fbsdf::BSDF<float> af(mine), bf(ref);
                for (const Query &q : queries)
                    if (!(answer(a, af, q) == answer(b, bf, q)))
                        ++mismatches;
            } catch (const fbsdf::Error &) {
                ++failures;
            }
        });
    for (auto &th : threads)
        th.join();
    CHECK(failures.load() == 0);
    CHECK(mismatches.load() == 0);
}

TEST_CASE("a load on several threads builds the grid of a load on one, bit for bit",
          "[threads][grid]") {
    struct Case {
        const char *name;
        fbsdf::TableData d;
    };
    const Case cases[] = {
        {"isotropic RGB", fbsdf_test::iso_reflection_table(3).data()},
        {"anisotropic", fbsdf_test::aniso_reflection_table(1).data()},
        {"transmissive", fbsdf_test::transmissive_table(1).data()},
        // (Below kThreadedGridBins: the load keeps its grid on one thread.)
        {"ringing", fbsdf_test::ringing_table(false, true, 1).data()},
    };
    for (const Case &c : cases) {
        INFO(c.name);
        fbsdf::LoadOptions one;
        one.threads = 1;
        const fbsdf::Table ref = fbsdf::Table::from_data(c.d, "<memory>", one);
        REQUIRE(ref.has_sampling_grid());
        for (int threads : {0, 2, 3}) {
            INFO(threads << " threads");
            fbsdf::LoadOptions o;
            o.threads = threads;
            const fbsdf::Table t = fbsdf::Table::from_data(c.d, "<memory>", o);
            REQUIRE(fbsdf_test::same_grid(fbsdf::detail::table_state(t).grid(),
                                          fbsdf::detail::table_state(ref).grid()));
            REQUIRE(t.memory_bytes() == ref.memory_bytes());
            CHECK(fbsdf_test::same_samples<float>(t, ref, 14, 200) > 100);
        }
    }
}

TEST_CASE("run_beside runs every item once and passes on an exception", "[threads]") {
    for (int threads : {1, 2, 4}) {
        for (int count : {0, 1, 37}) {
            INFO(threads << " threads, " << count << " items");
            std::vector<std::atomic<int>> runs(static_cast<size_t>(count));
            for (auto &r : runs)
                r = 0;
            std::atomic<int> beside(0), bad_worker(0);
            fbsdf::detail::run_beside(
                count, threads,
                [&](int k, int worker) {
                    ++runs[size_t(k)];
                    if (worker < 0 || worker >= threads)
                        ++bad_worker;
                },
                [&] { ++beside; });
            CHECK(beside == 1);
            CHECK(bad_worker == 0);
            for (int k = 0; k < count; ++k)
                CHECK(runs[size_t(k)] == 1);
        }
        INFO(threads << " threads");
        std::atomic<int> after(0);
        CHECK_THROWS_WITH(fbsdf::detail::run_beside(
                              20, threads,
                              [&](int k, int) {
                                  if (k == 7)
                                      throw std::runtime_error("item 7");
                              },
                              [&] { ++after; }),
                          "item 7");
        CHECK(after == 1);
        CHECK_THROWS_WITH(fbsdf::detail::run_beside(
                              20, threads, [](int, int) {},
                              [] { throw std::runtime_error("beside"); }),
                          "beside");
    }
}

}  // namespace test_threads
