// SPDX-License-Identifier: BSD-3-Clause
// The pointkit binary of this build, compiled in this file only (see tests/CMakeLists.txt).

#include "cli_run.hpp"

namespace pointkit::testing {

const char* cli_binary() { return POINTKIT_CLI; }

}  // namespace pointkit::testing
