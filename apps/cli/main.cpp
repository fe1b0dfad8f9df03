// SPDX-License-Identifier: BSD-3-Clause
// pointkit: command-line front end of the library. Exit codes: 0 success, 2 bad input or usage
// (one line on stderr naming the file or option and the problem), 1 unexpected internal error.

#include <algorithm>
#include <cstdio>
#include <exception>

#include <fmt/core.h>

#include "cli_common.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/log.hpp"
#include "pointkit/core/parallel.hpp"

int main(int argc, char** argv) {
    namespace cli = pointkit::cli;
    CLI::App app{"pointkit: 3D perception from depth sensors (descriptors, recognition, scanning)",
                 "pointkit"};
    app.set_version_flag("--version", std::string("pointkit ") + POINTKIT_VERSION);
    app.require_subcommand(1);
    app.fallthrough();
    auto& global = cli::mutable_global_options();
    app.add_flag("-v,--verbose", global.verbose, "Print library diagnostics to stderr");
    app.add_flag("-q,--quiet", global.quiet, "Print nothing but errors");

    cli::add_info_command(app);
    cli::add_convert_command(app);
    cli::add_normals_command(app);
    cli::add_filter_command(app);
    cli::add_generate_command(app);
    cli::add_segment_command(app);
    auto commands = cli::registered_commands();
    std::stable_sort(commands.begin(), commands.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    for (const auto& [order, add] : commands) add(app);

    app.parse_complete_callback([&global] {
        if (global.verbose) {
            pointkit::set_log_callback([](pointkit::LogLevel level, std::string_view msg) {
                const char* tag = level == pointkit::LogLevel::kWarning ? "warning" : "info";
                fmt::print(stderr, "pointkit: {}: {}\n", tag, msg);
            });
        }
    });

    try {
        app.parse(argc, argv);
    } catch (const CLI::Success& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        // Usage errors: CLI11's message on one line, exit 2 like the other bad-input errors.
        fmt::print(stderr, "pointkit: {} (see 'pointkit --help')\n", e.what());
        return 2;
    } catch (const pointkit::Error& e) {
        fmt::print(stderr, "pointkit: {}\n", e.what());
        return 2;
    } catch (const std::exception& e) {
        fmt::print(stderr, "pointkit: internal error: {}\n", e.what());
        return 1;
    }
    return 0;
}
