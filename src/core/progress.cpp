// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/core/progress.hpp"

#include <string>

#include "pointkit/core/error.hpp"

namespace pointkit {

void report_progress(const ProgressCallback& callback, double fraction, std::string_view stage) {
    if (!callback) return;
    if (!callback(fraction, stage))
        throw Cancelled(std::string("cancelled during ") +
                        std::string(stage.empty() ? "work" : stage));
}

}  // namespace pointkit
