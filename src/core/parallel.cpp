// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/core/parallel.hpp"

#include <atomic>

namespace pointkit {

namespace {
std::atomic<int> g_default_threads{0};
}

void set_default_threads(int threads) { g_default_threads.store(threads > 0 ? threads : 0); }

int resolve_threads(int requested) {
    if (requested > 0) return requested;
    const int d = g_default_threads.load();
    if (d > 0) return d;
#ifdef _OPENMP
    return omp_get_max_threads();
#else
    return 1;
#endif
}

}  // namespace pointkit
