// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Side-by-side benchmark harness: each case runs the same operation in pointkit, PCL and Open3D
// on the same input and thread count, several repetitions, and the table prints median times and
// ratios (PCL / pointkit, Open3D / pointkit). Cases register themselves from bench_<module>.cpp.

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace pointkit::bench {

/// One implementation of a case. `setup` runs untimed before each repetition (e.g. to copy
/// input); `run` is timed. `check` (optional) runs once after the last repetition and returns a
/// one-line summary of the result (point count, RMSE...) printed next to the timing, so that a
/// reader can see the three computed the same thing.
struct Impl {
    std::function<void()> setup;
    std::function<void()> run;
    std::function<std::string()> check;
};

struct Case {
    std::string name;     ///< operation, e.g. "normals r=0.03"
    std::string dataset;  ///< input description, e.g. "milk scene 307k"
    std::optional<Impl> pointkit;
    std::optional<Impl> pcl;
    std::optional<Impl> open3d;
};

/// Context handed to case factories: the data folder and the thread count for this run.
struct Context {
    std::filesystem::path data_dir;  ///< ../shared/data (may be absent: factories then skip)
    int threads = 2;
    int repeat = 5;
    bool has_data(const std::string& relative) const {
        return std::filesystem::exists(data_dir / relative);
    }
    std::filesystem::path data(const std::string& relative) const { return data_dir / relative; }
};

/// A factory adds cases given the context (so inputs are loaded only when the filter selects
/// the group). `group` is the name used by --filter (e.g. "io", "search", "normals").
using Factory = std::function<void(const Context&, std::vector<Case>&)>;
void register_group(const std::string& group, Factory factory);

/// Static registration helper: `static pointkit::bench::Registrar r("io", factory);`
struct Registrar {
    Registrar(const std::string& group, Factory factory) {
        register_group(group, std::move(factory));
    }
};

/// Wraps `impl` so that each run also measures its own peak memory: the kernel's peak RSS is
/// reset (/proc/self/clear_refs, "5") before the run and read (VmHWM) after it; `check` then
/// reports the last run's peak above the RSS it started from. For the *-memory-* groups.
Impl with_peak_memory(Impl impl);

/// Prevents the optimiser from discarding a result.
template <typename T>
inline void do_not_optimize(const T& value) {
    asm volatile("" : : "r,m"(value) : "memory");
}

}  // namespace pointkit::bench
