#pragma once

// The load's helper threads (Table::from_data, LoadOptions::threads): the
// grid's rows of one incident node at a time on every thread, while the
// calling thread first does the load's other work (the ringing
// certificates) and then takes rows too. Each node's rows are computed
// alone, whichever thread takes them, so the grid is the same bit for bit
// on any number of threads.

#include <atomic>
#include <exception>
#include <system_error>
#include <thread>
#include <vector>

namespace fbsdf {
namespace detail {

// The threads a load uses for `threads` (LoadOptions::threads): 0 gives
// two where the machine has two or more, else one.
inline int load_threads(int threads) noexcept {
    if (threads > 0)
        return threads < 64 ? threads : 64;
    return std::thread::hardware_concurrency() >= 2 ? 2 : 1;
}

// item(k, worker) for k = 0 .. count - 1, each once, on `threads` threads:
// threads - 1 helpers start at once, the calling thread runs beside() and
// then takes items too (worker 0; the helpers 1 .. threads - 1). Where a
// helper cannot start, the calling thread does its share. An exception of
// an item or of beside() is rethrown here once every thread has stopped.
template <typename Item, typename Beside>
void run_beside(int count, int threads, Item &&item, Beside &&beside) {
    std::atomic<int> next(0);
#if defined(__cpp_exceptions) || defined(__EXCEPTIONS)
    std::atomic<bool> failed(false);
    std::vector<std::exception_ptr> errors(size_t(threads > 1 ? threads : 1));
    auto work = [&](int worker) {
        try {
            for (int k; !failed.load(std::memory_order_relaxed) &&
                        (k = next.fetch_add(1, std::memory_order_relaxed)) < count;)
                item(k, worker);
        } catch (...) {
            errors[size_t(worker)] = std::current_exception();
            failed = true;
        }
    };
    std::vector<std::thread> helpers;
    for (int h = 1; h < threads; ++h) {
        try {
            helpers.emplace_back(work, h);
        } catch (const std::system_error &) {
            break;  // (no more threads: the others take the rest)
        }
    }
    std::exception_ptr first;
    try {
        beside();
    } catch (...) {
        first = std::current_exception();
        failed = true;
    }
    work(0);
    for (auto &h : helpers)
        h.join();
    for (auto &e : errors)
        if (!first && e)
            first = e;
    if (first)
        std::rethrow_exception(first);
#else
    // Without exceptions a thread that cannot start would abort: one thread.
    (void)threads;
    beside();
    for (int k; (k = next.fetch_add(1)) < count;)
        item(k, 0);
#endif
}

}  // namespace detail
}  // namespace fbsdf
