// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Shared pieces of the pointkit command-line tool: command registration, argument parsing helpers,
// a progress bar on stderr. Commands are thin: parse, call the library, report.

#include <chrono>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include <CLI/CLI.hpp>
#include <Eigen/Core>

#include "pointkit/core/progress.hpp"

namespace pointkit::cli {

/// Global flags every command sees.
struct GlobalOptions {
    bool verbose = false;
    bool quiet = false;
};
const GlobalOptions& global_options();
GlobalOptions& mutable_global_options();

/// Each command registers a subcommand; its callback runs the command and may throw
/// pointkit::Error.
void add_info_command(CLI::App& app);
void add_convert_command(CLI::App& app);
void add_normals_command(CLI::App& app);
void add_filter_command(CLI::App& app);
void add_generate_command(CLI::App& app);
void add_segment_command(CLI::App& app);

/// Commands in their own files register themselves, so adding a command touches only its file:
///   static const pointkit::cli::CommandRegistration kReg{60, &add_mesh_command};
/// `order` sets the position in `pointkit --help` (the built-in commands above use 10..35).
struct CommandRegistration {
    CommandRegistration(int order, void (*add)(CLI::App&));
};
/// Registered commands, sorted by order (then by registration).
std::vector<std::pair<int, void (*)(CLI::App&)>>& registered_commands();

/// Parses comma-separated numbers ("0.1,2,3e-3"); throws CLI::ValidationError naming `what`.
std::vector<float> parse_floats(const std::string& text, const std::string& what);

/// Parses "x,y,z" into a vector; throws CLI::ValidationError with `what` on failure.
Eigen::Vector3f parse_vector3(const std::string& text, const std::string& what);

/// Prints a line to stdout unless --quiet.
void say(std::string_view line);

/// A progress bar on stderr (only when stderr is a terminal and not --quiet); throttled; one
/// line per stage.
class ProgressBar {
  public:
    ProgressBar();
    /// The callback to hand to library functions.
    [[nodiscard]] ProgressCallback callback();
    void finish();
    ~ProgressBar();

  private:
    bool enabled_;
    std::string last_stage_;
    int last_percent_ = -1;
    std::chrono::steady_clock::time_point start_;
    bool finished_ = false;
};

/// Wall-clock stopwatch for "took N ms" reports.
class Stopwatch {
  public:
    Stopwatch() : start_(std::chrono::steady_clock::now()) {}
    [[nodiscard]] double seconds() const {
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    }

  private:
    std::chrono::steady_clock::time_point start_;
};

}  // namespace pointkit::cli
