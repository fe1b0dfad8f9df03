// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// The one way pointkit runs loops in parallel (OpenMP underneath). Loop bodies write to pre-sized
/// output slots by index, so results never depend on the number of threads.

#include <atomic>
#include <cstdint>
#include <exception>
#include <mutex>
#include <string_view>

#include "pointkit/core/error.hpp"
#include "pointkit/core/progress.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace pointkit {

/// Sets the number of threads used when a call does not say (0 = OpenMP's default, usually the
/// number of cores). Affects only speed, never results.
void set_default_threads(int threads);

/// The thread count a call with `requested` threads will use (requested <= 0 means the default).
[[nodiscard]] int resolve_threads(int requested);

struct ParallelOptions {
    int threads = 0;      ///< 0 = set_default_threads() value
    int64_t grain = 256;  ///< iterations handed to a thread at a time (dynamic schedule)
    const ProgressCallback* progress = nullptr;  ///< optional; called from the calling thread only
    std::string_view stage = {};                 ///< stage name passed to `progress`
};

/// Runs body(i) for every i in [begin, end). The first exception thrown by a body stops the
/// remaining work and is rethrown on the calling thread; so is Cancelled from `progress`.
template <typename Body>
void parallel_for(int64_t begin, int64_t end, Body&& body, const ParallelOptions& options = {}) {
    if (end <= begin) return;
    const int64_t total = end - begin;
    const int threads = resolve_threads(options.threads);
    const int64_t grain = options.grain > 0 ? options.grain : 1;
    std::exception_ptr error;
    std::mutex error_mutex;
    std::atomic<bool> stop{false};
    std::atomic<int64_t> done{0};
    const bool report = options.progress != nullptr && *options.progress;

    auto run_chunk = [&](int64_t chunk_begin) {
        const int64_t chunk_end = chunk_begin + grain < end ? chunk_begin + grain : end;
        try {
            for (int64_t i = chunk_begin; i < chunk_end; ++i) body(i);
        } catch (...) {
            std::lock_guard<std::mutex> lock(error_mutex);
            if (!error) error = std::current_exception();
            stop.store(true, std::memory_order_relaxed);
        }
        done.fetch_add(chunk_end - chunk_begin, std::memory_order_relaxed);
    };

    if (threads <= 1 || total <= grain) {
        for (int64_t c = begin; c < end && !stop.load(std::memory_order_relaxed); c += grain) {
            run_chunk(c);
            if (report && !stop.load(std::memory_order_relaxed)) {
                try {
                    report_progress(*options.progress,
                                    static_cast<double>(done.load()) / static_cast<double>(total),
                                    options.stage);
                } catch (...) {
                    error = std::current_exception();
                    stop.store(true);
                }
            }
        }
    } else {
        const int64_t chunks = (total + grain - 1) / grain;
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
        for (int64_t c = 0; c < chunks; ++c) {
            if (stop.load(std::memory_order_relaxed)) continue;
            run_chunk(begin + c * grain);
#ifdef _OPENMP
            if (report && omp_get_thread_num() == 0 && !stop.load(std::memory_order_relaxed)) {
                try {
                    report_progress(*options.progress,
                                    static_cast<double>(done.load()) / static_cast<double>(total),
                                    options.stage);
                } catch (...) {
                    std::lock_guard<std::mutex> lock(error_mutex);
                    if (!error) error = std::current_exception();
                    stop.store(true, std::memory_order_relaxed);
                }
            }
#endif
        }
    }
    if (error) std::rethrow_exception(error);
    if (report) report_progress(*options.progress, 1.0, options.stage);
}

}  // namespace pointkit
