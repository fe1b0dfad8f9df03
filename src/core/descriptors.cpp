// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/core/descriptors.hpp"

#include <limits>

namespace pointkit {

void Descriptors::set_invalid(std::size_t i) {
    for (float& v : row(i)) v = std::numeric_limits<float>::quiet_NaN();
}

std::size_t Descriptors::count_invalid() const {
    std::size_t n = 0;
    for (std::size_t i = 0; i < rows(); ++i) n += is_valid(i) ? 0 : 1;
    return n;
}

}  // namespace pointkit
