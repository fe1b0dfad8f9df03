// SPDX-License-Identifier: BSD-3-Clause
#include "cli_common.hpp"

#include <unistd.h>

#include <cstdio>
#include <sstream>
#include <vector>

#include <fmt/core.h>

namespace pointkit::cli {

namespace {
GlobalOptions g_options;
}

const GlobalOptions& global_options() { return g_options; }
GlobalOptions& mutable_global_options() { return g_options; }

std::vector<float> parse_floats(const std::string& text, const std::string& what) {
    std::vector<float> v;
    std::stringstream ss(text);
    std::string part;
    while (std::getline(ss, part, ',')) {
        try {
            std::size_t used = 0;
            v.push_back(std::stof(part, &used));
            if (used != part.size()) throw std::invalid_argument(part);
        } catch (const std::exception&) {
            throw CLI::ValidationError(what,
                                       "expected numbers separated by commas, got '" + text + "'");
        }
    }
    return v;
}

Eigen::Vector3f parse_vector3(const std::string& text, const std::string& what) {
    const std::vector<float> v = parse_floats(text, what);
    if (v.size() != 3) throw CLI::ValidationError(what, "expected X,Y,Z but got '" + text + "'");
    return {v[0], v[1], v[2]};
}

void say(std::string_view line) {
    if (!g_options.quiet) fmt::print("{}\n", line);
}

ProgressBar::ProgressBar()
    : enabled_(!g_options.quiet && ::isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()) {}

ProgressCallback ProgressBar::callback() {
    return [this](double fraction, std::string_view stage) {
        if (!enabled_) return true;
        const int percent = static_cast<int>(fraction * 100.0);
        if (percent == last_percent_ && stage == last_stage_) return true;
        // A new stage starts a new line, so the finished stages stay on screen.
        if (last_percent_ >= 0 && stage != last_stage_) fmt::print(stderr, "\n");
        last_percent_ = percent;
        last_stage_ = std::string(stage);
        constexpr int kWidth = 30;
        const int filled = percent * kWidth / 100;
        fmt::print(stderr, "\r{:<16} [{:<{}}] {:3d}%", last_stage_.substr(0, 16),
                   std::string(static_cast<std::size_t>(filled), '#'), kWidth, percent);
        std::fflush(stderr);
        return true;
    };
}

void ProgressBar::finish() {
    if (enabled_ && !finished_ && last_percent_ >= 0) fmt::print(stderr, "\n");
    finished_ = true;
}

ProgressBar::~ProgressBar() { finish(); }

std::vector<std::pair<int, void (*)(CLI::App&)>>& registered_commands() {
    static std::vector<std::pair<int, void (*)(CLI::App&)>> commands;
    return commands;
}

CommandRegistration::CommandRegistration(int order, void (*add)(CLI::App&)) {
    registered_commands().emplace_back(order, add);
}

}  // namespace pointkit::cli
