// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/features/gfpfh.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <string>
#include <unordered_map>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/features/grsd.hpp"
#include "pointkit/features/rsd.hpp"

namespace pointkit {

namespace {

using Key = std::array<uint32_t, 3>;

/// The bounding box of pcl::octree::OctreePointCloud after adding `points` in order: grown
/// from the first point by doubling (adoptBoundingBoxToPoint + getKeyBitSize), in the same
/// double arithmetic, so that keys and cell centres come out exactly as PCL's.
struct OctreeBox {
    double min[3] = {0.0, 0.0, 0.0};
    double max[3] = {0.0, 0.0, 0.0};
    unsigned depth = 0;
    double resolution = 0.0;

    Key key(const Eigen::Vector3f& p) const {
        return {static_cast<uint32_t>((static_cast<double>(p.x()) - min[0]) / resolution),
                static_cast<uint32_t>((static_cast<double>(p.y()) - min[1]) / resolution),
                static_cast<uint32_t>((static_cast<double>(p.z()) - min[2]) / resolution)};
    }
    Eigen::Vector3f centre(const Key& k) const {
        Eigen::Vector3f c;
        for (int a = 0; a < 3; ++a)
            c[a] = static_cast<float>((static_cast<double>(k[a]) + 0.5f) * resolution + min[a]);
        return c;
    }
};

constexpr unsigned kMaxDepth = 21;  // pcl::octree::OctreeKey::maxDepth for 32-bit keys / 3

/// Also returns each point's leaf key. PCL computes a point's key when it inserts the point,
/// against the box of that moment; later growth shifts existing leaves by whole subtrees, so
/// the key is the insertion-time key plus the shifts since. (Recomputing every key against the
/// final box differs for points within rounding of a leaf boundary.)
OctreeBox pcl_octree_box(const std::vector<Eigen::Vector3f>& points, double resolution,
                         std::vector<Key>& keys) {
    const double eps = std::numeric_limits<float>::epsilon();
    OctreeBox box;
    uint32_t shift[3] = {0, 0, 0};
    std::vector<std::array<uint32_t, 3>> shift_at(points.size());
    keys.resize(points.size());
    box.resolution = resolution;
    bool defined = false;
    for (std::size_t i = 0; i < points.size(); ++i) {
        const Eigen::Vector3f& p = points[i];
        const double x[3] = {p.x(), p.y(), p.z()};
        while (true) {
            bool lower = false;
            bool upper[3];
            for (int a = 0; a < 3; ++a) {
                lower = lower || x[a] < box.min[a];
                upper[a] = x[a] >= box.max[a];
            }
            if (!(lower || upper[0] || upper[1] || upper[2] || !defined)) break;
            if (defined) {
                double side = static_cast<double>(1u << box.depth) * resolution;
                for (int a = 0; a < 3; ++a)
                    if (!upper[a]) {
                        box.min[a] -= side;
                        shift[a] += 1u << box.depth;
                    }
                ++box.depth;
                if (box.depth > kMaxDepth)
                    throw InvalidArgument(
                        "compute_gfpfh: the cloud spans more than 2^21 octree leaves; "
                        "increase leaf_size");
                side = static_cast<double>(1u << box.depth) * resolution - eps;
                for (int a = 0; a < 3; ++a) box.max[a] = box.min[a] + side;
            } else {
                for (int a = 0; a < 3; ++a) {
                    box.min[a] = x[a] - resolution / 2;
                    box.max[a] = x[a] + resolution / 2;
                }
                // getKeyBitSize on an empty tree: one leaf, depth 1, centred on the point.
                uint32_t max_voxels = 2;
                for (int a = 0; a < 3; ++a)
                    max_voxels = std::max(
                        max_voxels, static_cast<uint32_t>(
                                        std::ceil((box.max[a] - box.min[a] - eps) / resolution)));
                box.depth = std::min<unsigned>(
                    kMaxDepth, static_cast<unsigned>(
                                   std::ceil(std::log2(static_cast<double>(max_voxels)) - eps)));
                const double side = static_cast<double>(1u << box.depth) * resolution;
                for (int a = 0; a < 3; ++a) {
                    const double over = (side - (box.max[a] - box.min[a])) / 2.0;
                    if (over > eps) {
                        box.min[a] -= over;
                        box.max[a] += over;
                    }
                }
                defined = true;
            }
        }
        keys[i] = box.key(p);
        shift_at[i] = {shift[0], shift[1], shift[2]};
    }
    for (std::size_t i = 0; i < points.size(); ++i)
        for (int a = 0; a < 3; ++a) keys[i][a] += shift[a] - shift_at[i][a];
    return box;
}

/// Position of a leaf in the octree's depth-first order (children 0..7 with x as bit 2).
uint64_t morton(const Key& k, unsigned depth) {
    uint64_t code = 0;
    for (int level = static_cast<int>(depth) - 1; level >= 0; --level) {
        code = (code << 3) | (uint64_t{(k[0] >> level) & 1u} << 2) |
               (uint64_t{(k[1] >> level) & 1u} << 1) | uint64_t{(k[2] >> level) & 1u};
    }
    return code;
}

/// Label of every cell of the occupied cells' key box (0 = empty), dense when it fits.
class LabelGrid {
  public:
    LabelGrid(const std::vector<Key>& keys, const std::vector<uint32_t>& labels) {
        for (int a = 0; a < 3; ++a) {
            lo_[a] = std::numeric_limits<uint32_t>::max();
            hi_[a] = 0;
        }
        for (const Key& k : keys)
            for (int a = 0; a < 3; ++a) {
                lo_[a] = std::min(lo_[a], k[a]);
                hi_[a] = std::max(hi_[a], k[a]);
            }
        for (int a = 0; a < 3; ++a) n_[a] = static_cast<uint64_t>(hi_[a] - lo_[a]) + 1;
        const uint64_t cells = n_[0] * n_[1] * n_[2];
        dense_ = cells <= (uint64_t{1} << 26);
        if (dense_) {
            grid_.assign(cells, 0);
            for (std::size_t c = 0; c < keys.size(); ++c) grid_[index(keys[c])] = labels[c];
        } else {
            sparse_.reserve(keys.size());
            for (std::size_t c = 0; c < keys.size(); ++c) sparse_[index(keys[c])] = labels[c];
        }
    }
    uint32_t operator()(const Key& k) const {
        for (int a = 0; a < 3; ++a)
            if (k[a] < lo_[a] || k[a] > hi_[a]) return 0;
        if (dense_) return grid_[index(k)];
        const auto it = sparse_.find(index(k));
        return it == sparse_.end() ? 0 : it->second;
    }

  private:
    uint64_t index(const Key& k) const {
        return (static_cast<uint64_t>(k[0] - lo_[0]) * n_[1] + (k[1] - lo_[1])) * n_[2] +
               (k[2] - lo_[2]);
    }
    uint32_t lo_[3];
    uint32_t hi_[3];
    uint64_t n_[3];
    bool dense_ = true;
    std::vector<uint32_t> grid_;
    std::unordered_map<uint64_t, uint32_t> sparse_;
};

/// One bin of a line's transition histogram: (flat bin << 32) | count, bins increasing.
using Entry = uint64_t;

}  // namespace

DescriptorResult compute_gfpfh(const PointCloud& cloud, std::span<const uint32_t> labels,
                               const GfpfhParams& params) {
    if (!(params.leaf_size > 0.0 && std::isfinite(params.leaf_size)))
        throw InvalidArgument("compute_gfpfh: leaf_size must be finite and > 0, got " +
                              std::to_string(params.leaf_size));
    if (params.classes == 0 || params.classes > 4096)
        throw InvalidArgument("compute_gfpfh: classes must be in [1, 4096], got " +
                              std::to_string(params.classes));
    if (labels.size() != cloud.size())
        throw InvalidArgument("compute_gfpfh: " + std::to_string(labels.size()) + " labels for " +
                              std::to_string(cloud.size()) + " points");
    const uint32_t classes = params.classes;
    for (std::size_t i = 0; i < labels.size(); ++i)
        if (labels[i] > classes)
            throw InvalidArgument("compute_gfpfh: point " + std::to_string(i) + " has label " +
                                  std::to_string(labels[i]) + " > classes " +
                                  std::to_string(classes));

    DescriptorResult result;
    result.descriptors = Descriptors("gfpfh", kGfpfhSize, 1);

    std::vector<Eigen::Vector3f> points;
    std::vector<uint32_t> point_labels;
    for (std::size_t i = 0; i < cloud.size(); ++i)
        if (is_finite(cloud.positions[i])) {
            points.push_back(cloud.positions[i]);
            point_labels.push_back(labels[i]);
        }
    std::vector<Key> point_keys;
    const OctreeBox box = pcl_octree_box(points, params.leaf_size, point_keys);

    // Occupied cells in the octree's depth-first order, each with its dominant label.
    std::vector<std::pair<uint64_t, uint32_t>> coded(points.size());
    for (std::size_t i = 0; i < points.size(); ++i)
        coded[i] = {morton(point_keys[i], box.depth), static_cast<uint32_t>(i)};
    std::sort(coded.begin(), coded.end());
    std::vector<Key> keys;
    std::vector<uint32_t> cell_labels;
    std::vector<uint32_t> counts(classes + 1);
    for (std::size_t s = 0; s < coded.size();) {
        std::size_t e = s;
        std::fill(counts.begin(), counts.end(), 0u);
        while (e < coded.size() && coded[e].first == coded[s].first)
            ++counts[point_labels[coded[e++].second]];
        keys.push_back(point_keys[coded[s].second]);
        cell_labels.push_back(
            static_cast<uint32_t>(std::max_element(counts.begin(), counts.end()) - counts.begin()));
        s = e;
    }
    const std::size_t n = keys.size();
    if (n < 2) {
        result.descriptors.set_invalid(0);
        result.invalid = 1;
        return result;
    }
    std::vector<Eigen::Vector3f> centres(n);
    for (std::size_t c = 0; c < n; ++c) centres[c] = box.centre(keys[c]);
    const LabelGrid grid(keys, cell_labels);

    // Transition histograms of every line (i, j > i), kept sparse: lines_of[i] holds the
    // entries of lines (i, i+1) ... (i, n-1), line_end[i] the end of each line's entries.
    const uint32_t side = classes + 1;
    const std::size_t bins = static_cast<std::size_t>(side) * (side + 1) / 2;
    auto flat = [side](uint32_t m, uint32_t k) -> uint64_t {
        return uint64_t{m} * side - uint64_t{m} * (m - 1) / 2 + (k - m);
    };
    std::vector<std::vector<Entry>> lines_of(n);
    std::vector<std::vector<uint32_t>> line_end(n);
    const float step = static_cast<float>(box.resolution) * 0.5f;
    parallel_for(0, static_cast<int64_t>(n) - 1,
                 [&](int64_t ii) {
                     const auto i = static_cast<std::size_t>(ii);
                     const Eigen::Vector3f origin = centres[i];
                     std::vector<Entry>& entries = lines_of[i];
                     std::vector<uint32_t>& ends = line_end[i];
                     ends.reserve(n - 1 - i);
                     std::vector<uint64_t> transitions;
                     for (std::size_t j = i + 1; j < n; ++j) {
                         const Eigen::Vector3f& end = centres[j];
                         // getApproxIntersectedVoxelCentersBySegment(origin, end, cells, 0.5f).
                         // Eigen's own norm/normalize, as PCL (their summation order is Eigen's).
                         Eigen::Vector3f dir = end - origin;
                         const float norm = dir.norm();
                         dir.normalize();
                         const std::size_t steps =
                             std::max<std::size_t>(1, static_cast<std::size_t>(norm / step));
                         transitions.clear();
                         Key prev{};
                         bool have_prev = false;
                         uint32_t prev_label = 0;
                         auto visit = [&](const Key& k) {
                             const uint32_t label = grid(k);
                             if (have_prev) {
                                 const uint32_t a = std::min(prev_label, label);
                                 const uint32_t b = std::max(prev_label, label);
                                 transitions.push_back(flat(a, b));
                             }
                             prev = k;
                             have_prev = true;
                             prev_label = label;
                         };
                         for (std::size_t s = 0; s < steps; ++s) {
                             const float t = static_cast<float>(s);
                             const Eigen::Vector3f p = origin + (dir * step * t);
                             const Key k = box.key(p);
                             if (have_prev && k == prev) continue;
                             visit(k);
                         }
                         const Key end_key = box.key(end);
                         if (!(end_key == prev)) visit(end_key);
                         std::sort(transitions.begin(), transitions.end());
                         for (std::size_t s = 0; s < transitions.size();) {
                             std::size_t e = s;
                             while (e < transitions.size() && transitions[e] == transitions[s]) ++e;
                             entries.push_back((transitions[s] << 32) | (e - s));
                             s = e;
                         }
                         ends.push_back(static_cast<uint32_t>(entries.size()));
                     }
                 },
                 {.threads = params.threads,
                  .grain = 1,
                  .progress = params.progress,
                  .stage = "gfpfh lines"});

    // Mean histogram, summed line by line in PCL's order (float, so the order matters once
    // the sums pass 2^24; zero bins add nothing).
    const std::size_t line_count = n * (n - 1) / 2;
    std::vector<float> mean(bins, 0.0f);
    for (std::size_t i = 0; i + 1 < n; ++i)
        for (const Entry e : lines_of[i])
            mean[e >> 32] += static_cast<float>(static_cast<uint32_t>(e));
    for (float& m : mean) m /= static_cast<float>(line_count);

    // Histogram intersection of each line with the mean (PCL's computeHIKDistance).
    std::vector<float> distances(line_count);
    std::vector<std::size_t> first_line(n, 0);
    for (std::size_t i = 1; i < n; ++i) first_line[i] = first_line[i - 1] + (n - i);
    parallel_for(0, static_cast<int64_t>(n) - 1,
                 [&](int64_t ii) {
                     const auto i = static_cast<std::size_t>(ii);
                     uint32_t begin = 0;
                     for (std::size_t l = 0; l < line_end[i].size(); ++l) {
                         float sum = 0.0f;
                         for (uint32_t e = begin; e < line_end[i][l]; ++e) {
                             const Entry entry = lines_of[i][e];
                             sum += std::min(static_cast<float>(static_cast<uint32_t>(entry)),
                                             mean[entry >> 32]);
                         }
                         distances[first_line[i] + l] = sum / static_cast<float>(bins);
                         begin = line_end[i][l];
                     }
                 },
                 {.threads = params.threads, .grain = 4});

    const auto [lo, hi] = std::minmax_element(distances.begin(), distances.end());
    const float min_value = *lo;
    const float range = *hi - min_value;
    std::span<float> row = result.descriptors.row(0);
    for (const float d : distances) {
        std::size_t bin = kGfpfhSize - 1;
        if (range > 0.0f) {
            const float raw = static_cast<float>(kGfpfhSize) * (d - min_value) / range;
            bin = std::min<std::size_t>(kGfpfhSize - 1, static_cast<std::size_t>(std::floor(raw)));
        }
        row[bin] += 1.0f;
    }
    return result;
}

std::vector<uint32_t> rsd_surface_labels(const PointCloud& cloud, const KdTree& tree, float radius,
                                         int threads) {
    const RsdResult rsd =
        compute_rsd(cloud, cloud, tree, {.radius = radius, .threads = threads}, {});
    std::vector<uint32_t> labels(cloud.size(), 0);
    for (std::size_t i = 0; i < cloud.size(); ++i) {
        const auto r = rsd.radii.row(i);
        if (!std::isfinite(r[0]) || !std::isfinite(r[1])) continue;
        labels[i] = static_cast<uint32_t>(rsd_surface_type(r[0], r[1])) + 1;
    }
    return labels;
}

}  // namespace pointkit
