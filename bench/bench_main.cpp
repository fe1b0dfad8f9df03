// SPDX-License-Identifier: BSD-3-Clause
// pointkit_bench: runs each registered case in pointkit, PCL and Open3D, interleaved repetition by
// repetition so that machine noise hits all three alike, and prints medians and ratios.

#include <omp.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/core.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "bench_common.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/core/scratch_memory.hpp"

namespace pointkit::bench {

namespace {
std::map<std::string, Factory>& registry() {
    static std::map<std::string, Factory> r;
    return r;
}

double median(std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct Timing {
    std::vector<double> ms;
    std::string check;
};

/// CPU times [ms] and minor page faults of the process so far (all threads).
struct Usage {
    double user_ms = 0.0;
    double sys_ms = 0.0;
    long minor_faults = 0;
};

Usage usage_now() {
    rusage ru{};
    getrusage(RUSAGE_SELF, &ru);
    const auto ms = [](const timeval& t) {
        return static_cast<double>(t.tv_sec) * 1e3 + static_cast<double>(t.tv_usec) * 1e-3;
    };
    return {ms(ru.ru_utime), ms(ru.ru_stime), ru.ru_minflt};
}

/// --trace: one stderr line per run (warm-up or timed repetition) and library.
bool g_trace = false;

/// Runs impl once (setup untimed) and returns the wall time [ms] of impl.run(); with --trace,
/// also prints it with the run's minor page faults and user/system CPU time.
double time_once(const Impl& impl, const char* library, int repetition) {
    if (impl.setup) impl.setup();
    const Usage u0 = g_trace ? usage_now() : Usage{};
    const auto t0 = std::chrono::steady_clock::now();
    impl.run();
    const auto t1 = std::chrono::steady_clock::now();
    const double ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
    if (g_trace) {
        const Usage u1 = usage_now();
        const std::string rep =
            repetition < 0 ? std::string("warm-up") : fmt::format("rep {}", repetition + 1);
        fmt::print(stderr,
                   "    trace {:<8} {:<7} wall {:9.2f} ms  minor faults {:6}  user {:9.2f} ms  "
                   "sys {:8.2f} ms\n",
                   library, rep, ms, u1.minor_faults - u0.minor_faults, u1.user_ms - u0.user_ms,
                   u1.sys_ms - u0.sys_ms);
    }
    return ms;
}

std::string fmt_ms(const std::optional<Impl>& impl, const Timing& t) {
    if (!impl) return "—";
    return fmt::format("{:.1f}", median(t.ms));
}

std::string fmt_ratio(const std::optional<Impl>& other, const Timing& to, const Timing& tp) {
    if (!other) return "—";
    const double p = median(tp.ms);
    if (p <= 0.0) return "—";
    return fmt::format("{:.1f}×", median(to.ms) / p);
}
}  // namespace

namespace {
/// A field of /proc/self/status in kB (VmRSS, VmHWM), or -1.
long status_kb(const std::string& field) {
    std::ifstream f("/proc/self/status");
    std::string line;
    while (std::getline(f, line))
        if (line.rfind(field + ":", 0) == 0) return std::atol(line.c_str() + field.size() + 1);
    return -1;
}
}  // namespace

Impl with_peak_memory(Impl impl) {
    auto peak = std::make_shared<std::pair<long, long>>(-1, -1);  // start RSS, peak RSS (kB)
    auto run = impl.run;
    impl.run = [run, peak] {
        // The warm-up's blocks would otherwise still be resident in pointkit's scratch cache
        // and missing from this run's peak above its start.
        (void)pointkit::release_scratch_memory();
        {
            std::ofstream reset("/proc/self/clear_refs");
            reset << "5";
        }
        peak->first = status_kb("VmRSS");
        run();
        peak->second = status_kb("VmHWM");
    };
    auto check = impl.check;
    impl.check = [check, peak] {
        std::string s = check ? check() : "";
        return s + fmt::format("; peak {:.1f} MB above the {:.1f} MB at the start of the run",
                               static_cast<double>(peak->second - peak->first) / 1024.0,
                               static_cast<double>(peak->first) / 1024.0);
    };
    return impl;
}

void register_group(const std::string& group, Factory factory) {
    registry()[group] = std::move(factory);
}

}  // namespace pointkit::bench

int main(int argc, char** argv) {
    using namespace pointkit::bench;
    CLI::App app{"Side-by-side benchmarks: pointkit vs PCL 1.13 vs Open3D 0.16", "pointkit_bench"};
    Context ctx;
    std::string data_dir = POINTKIT_DATA_DIR;
    if (const char* env = std::getenv("POINTKIT_DATA_DIR")) data_dir = env;
    std::string filter;
    std::string json_path;
    bool markdown = false;
    bool list = false;
    app.add_option("-r,--repeat", ctx.repeat, "Repetitions per implementation (median reported)")
        ->check(CLI::Range(1, 1000));
    app.add_option("-j,--threads", ctx.threads, "Threads for every library")
        ->check(CLI::Range(1, 256));
    app.add_option("--data", data_dir, "Shared data folder (default ../shared/data)");
    app.add_option("-f,--filter", filter, "Comma-separated groups to run (default all)");
    app.add_option("--json", json_path, "Also write results as JSON to this file");
    app.add_flag("--markdown", markdown, "Print the table as Markdown (for docs/benchmarks.md)");
    app.add_flag("--list", list, "List the groups and exit");
    app.add_flag("--trace", g_trace,
                 "Print each run (warm-up and repetitions) of each library to stderr: wall time, "
                 "minor page faults and user/system CPU time of the process (getrusage)");
    CLI11_PARSE(app, argc, argv);
    ctx.data_dir = data_dir;

    if (list) {
        for (const auto& [name, f] : registry()) fmt::print("{}\n", name);
        return 0;
    }
    std::vector<std::string> wanted;
    {
        std::stringstream ss(filter);
        std::string g;
        while (std::getline(ss, g, ',')) wanted.push_back(g);
    }

    // Same thread count for all three: pointkit's default, OpenMP's (PCL OMP classes take it
    // explicitly, Open3D reads OpenMP's).
    pointkit::set_default_threads(ctx.threads);
    omp_set_num_threads(ctx.threads);

    fmt::print(stderr, "pointkit_bench: {} threads, {} repetitions, data {}\n", ctx.threads,
               ctx.repeat, data_dir);
    nlohmann::json results = nlohmann::json::array();
    std::vector<std::vector<std::string>> rows;
    for (const auto& [group, factory] : registry()) {
        if (!wanted.empty() && std::find(wanted.begin(), wanted.end(), group) == wanted.end())
            continue;
        std::vector<Case> cases;
        factory(ctx, cases);
        for (auto& c : cases) {
            fmt::print(stderr, "  {} / {} ...\n", c.name, c.dataset);
            Timing tp, tc, to;
            // Warm-up once each, then interleave repetitions.
            if (c.pointkit) (void)time_once(*c.pointkit, "pointkit", -1);
            if (c.pcl) (void)time_once(*c.pcl, "PCL", -1);
            if (c.open3d) (void)time_once(*c.open3d, "Open3D", -1);
            for (int r = 0; r < ctx.repeat; ++r) {
                if (c.pointkit) tp.ms.push_back(time_once(*c.pointkit, "pointkit", r));
                if (c.pcl) tc.ms.push_back(time_once(*c.pcl, "PCL", r));
                if (c.open3d) to.ms.push_back(time_once(*c.open3d, "Open3D", r));
            }
            if (c.pointkit && c.pointkit->check) tp.check = c.pointkit->check();
            if (c.pcl && c.pcl->check) tc.check = c.pcl->check();
            if (c.open3d && c.open3d->check) to.check = c.open3d->check();
            std::string check = tp.check;
            if (!tc.check.empty()) check += " | PCL " + tc.check;
            if (!to.check.empty()) check += " | O3D " + to.check;
            rows.push_back({group, c.name, c.dataset, fmt_ms(c.pointkit, tp), fmt_ms(c.pcl, tc),
                            fmt_ms(c.open3d, to), fmt_ratio(c.pcl, tc, tp),
                            fmt_ratio(c.open3d, to, tp), check});
            results.push_back({{"group", group},
                               {"case", c.name},
                               {"dataset", c.dataset},
                               {"threads", ctx.threads},
                               {"pointkit_ms", tp.ms},
                               {"pcl_ms", tc.ms},
                               {"open3d_ms", to.ms},
                               {"check", check}});
        }
    }

    const std::vector<std::string> header = {"group",       "case",   "data",
                                             "pointkit ms", "PCL ms", "Open3D ms",
                                             "PCL/pk",      "O3D/pk", "result"};
    if (markdown) {
        std::string line = "|";
        for (const auto& h : header) line += " " + h + " |";
        fmt::print("{}\n|", line);
        for (std::size_t i = 0; i < header.size(); ++i) fmt::print("---|");
        fmt::print("\n");
        for (const auto& r : rows) {
            std::string l = "|";
            for (const auto& cell : r) l += " " + cell + " |";
            fmt::print("{}\n", l);
        }
    } else {
        std::vector<std::size_t> w(header.size());
        for (std::size_t i = 0; i < header.size(); ++i) w[i] = header[i].size();
        for (const auto& r : rows)
            for (std::size_t i = 0; i < r.size(); ++i) w[i] = std::max(w[i], r[i].size());
        auto print_row = [&](const std::vector<std::string>& r) {
            std::string l;
            for (std::size_t i = 0; i < r.size(); ++i) l += fmt::format("{:<{}}  ", r[i], w[i]);
            fmt::print("{}\n", l);
        };
        print_row(header);
        for (const auto& r : rows) print_row(r);
    }
    if (!json_path.empty()) {
        std::ofstream f(json_path);
        f << results.dump(2) << "\n";
    }
    return 0;
}
