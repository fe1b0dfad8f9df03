// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Runs the pointkit binary (cli_binary(), configured in cli_binary.cpp) as a user would, for the
// CLI tests (one test_cli_<cmd>.cpp per command family).

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "test_data.hpp"

namespace pointkit::testing {

/// The pointkit binary of this build (tests/cli/cli_binary.cpp).
const char* cli_binary();

struct CliRun {
    int code = -1;
    std::string out;
    std::string err;
};

inline std::string slurp(const std::filesystem::path& p) {
    std::ifstream f(p);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
}

inline std::filesystem::path scratch() {
    static const std::filesystem::path dir = temp_dir("cli");
    return dir;
}

/// Runs `pointkit ARGS` through the shell, capturing stdout, stderr and the exit code.
inline CliRun run_cli(const std::string& args) {
    const std::filesystem::path out = scratch() / "stdout.txt";
    const std::filesystem::path err = scratch() / "stderr.txt";
    const std::string cmd = std::string("'") + cli_binary() + "' " + args + " >'" + out.string() +
                            "' 2>'" + err.string() + "' </dev/null";
    const int status = std::system(cmd.c_str());
    CliRun r;
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = slurp(out);
    r.err = slurp(err);
    return r;
}

inline int count_lines(const std::string& s) {
    int n = 0;
    for (char c : s) n += c == '\n' ? 1 : 0;
    return n;
}

}  // namespace pointkit::testing
