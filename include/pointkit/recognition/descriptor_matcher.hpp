// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Nearest-neighbour matching of high-dimensional descriptors (SHOT 352, USC 1960, 3DSC 1980):
/// each query row to its nearest reference row (squared L2), as the local pipeline matches scene
/// descriptors to model descriptors. Three matchers:
///   - exact brute force through GEMM, re-measured in match_features' arithmetic (the default;
///     always available; identical to a k-d tree's answer);
///   - FAISS IndexFlatL2 (exact search; Johnson, Douze, Jégou, "Billion-scale similarity search
///     with GPUs", IEEE Trans. Big Data 2019), when pointkit is built with FAISS;
///   - FAISS IndexHNSWFlat (approximate; Malkov & Yashunin, "Efficient and robust approximate
///     nearest neighbor search using Hierarchical Navigable Small World graphs", IEEE TPAMI 2020).
/// FAISS is optional at configure time (-DPOINTKIT_WITH_FAISS, Debian libfaiss-dev).

#include <cstdint>
#include <vector>

#include "pointkit/core/descriptors.hpp"

namespace pointkit {

/// Which nearest-neighbour search matches descriptors.
enum class DescriptorMatcher : uint8_t {
    kExact,      ///< brute force through GEMM, exact (default)
    kFaissFlat,  ///< FAISS IndexFlatL2 (exact; needs FAISS)
    kFaissHnsw   ///< FAISS IndexHNSWFlat (approximate; needs FAISS)
};

/// Parameters of nearest_descriptors.
struct DescriptorMatchParams {
    DescriptorMatcher matcher = DescriptorMatcher::kExact;
    int hnsw_neighbors = 32;        ///< HNSW graph degree M (FAISS's default 32)
    int hnsw_ef_construction = 40;  ///< HNSW candidate list while building (FAISS's default 40)
    int hnsw_ef_search = 64;        ///< HNSW candidate list while searching (>= 1; recall grows)
    int threads = 0;                ///< 0 = default (the local pipeline passes its own)
};

/// For each query row, the nearest reference row and its squared distance.
struct DescriptorMatches {
    std::vector<int> index;      ///< reference row; -1 for an invalid (NaN) query row or no rows
    std::vector<float> sq_dist;  ///< squared L2 distance (+inf with index -1), always measured as
                                 ///< match_features does (a float sum in order), whatever matcher
};

/// True when this pointkit was built with FAISS (the FAISS matchers are usable).
[[nodiscard]] bool faiss_available();

/// Matches every valid row of `queries` to its nearest valid row of `reference` (invalid rows
/// are NaN and never match). Results are identical for any thread count (the HNSW graph is built
/// on one thread, searches run per block of queries).
/// @throws InvalidArgument for dimensions that differ, a bad HNSW parameter, or a FAISS matcher
///         when pointkit was built without FAISS.
[[nodiscard]] DescriptorMatches nearest_descriptors(const Descriptors& queries,
                                                    const Descriptors& reference,
                                                    const DescriptorMatchParams& params = {});

}  // namespace pointkit
