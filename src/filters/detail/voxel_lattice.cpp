// SPDX-License-Identifier: BSD-3-Clause
#include "filters/detail/voxel_lattice.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <map>
#include <string>

#include <fmt/core.h>

#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"

namespace pointkit::filters_detail {

namespace {

std::string vec_str(const Eigen::Vector3f& v) {
    return fmt::format("({:g}, {:g}, {:g})", v.x(), v.y(), v.z());
}

constexpr int kRadixBits = 11;
constexpr uint32_t kRadixBuckets = 1u << kRadixBits;
// Fixed chunk count per size, never derived from the thread count, so that the (stable) sort
// does the same work for any number of threads; the result is unique anyway.
constexpr std::size_t kRadixChunk = 1 << 16;

// Stable LSD radix sort of pairs by their upper 32 bits, only the `key_bits` low bits of which
// can be set.
void radix_sort_by_key(std::vector<uint64_t>& data, std::vector<uint64_t>& tmp, int key_bits,
                       int threads) {
    const std::size_t n = data.size();
    if (n < 2 || key_bits <= 0) return;
    tmp.resize(n);
    const std::size_t chunks = std::max<std::size_t>(1, (n + kRadixChunk - 1) / kRadixChunk);
    std::vector<std::size_t> hist(chunks * kRadixBuckets);
    for (int shift = 32; shift < 32 + key_bits; shift += kRadixBits) {
        std::fill(hist.begin(), hist.end(), 0);
        const auto chunk_range = [&](int64_t c) {
            const std::size_t b = static_cast<std::size_t>(c) * kRadixChunk;
            return std::pair{b, std::min(n, b + kRadixChunk)};
        };
        parallel_for(0, static_cast<int64_t>(chunks),
                     [&](int64_t c) {
                         auto [b, e] = chunk_range(c);
                         std::size_t* h = hist.data() + static_cast<std::size_t>(c) * kRadixBuckets;
                         for (std::size_t i = b; i < e; ++i)
                             ++h[(data[i] >> shift) & (kRadixBuckets - 1)];
                     },
                     {.threads = threads, .grain = 1});
        // Exclusive prefix, bucket-major then chunk: stable across chunks.
        std::size_t running = 0;
        for (uint32_t d = 0; d < kRadixBuckets; ++d) {
            for (std::size_t c = 0; c < chunks; ++c) {
                std::size_t& h = hist[c * kRadixBuckets + d];
                const std::size_t count = h;
                h = running;
                running += count;
            }
        }
        parallel_for(0, static_cast<int64_t>(chunks),
                     [&](int64_t c) {
                         auto [b, e] = chunk_range(c);
                         std::size_t* h = hist.data() + static_cast<std::size_t>(c) * kRadixBuckets;
                         for (std::size_t i = b; i < e; ++i)
                             tmp[h[(data[i] >> shift) & (kRadixBuckets - 1)]++] = data[i];
                     },
                     {.threads = threads, .grain = 1});
        data.swap(tmp);
    }
}

}  // namespace

void check_leaf_size(const Eigen::Vector3f& leaf_size, std::string_view who) {
    for (int a = 0; a < 3; ++a) {
        if (!std::isfinite(leaf_size[a]) || leaf_size[a] <= 0.0f) {
            throw InvalidArgument(
                fmt::format("{}: leaf_size {} must be finite and > 0 on every "
                            "axis",
                            who, vec_str(leaf_size)));
        }
    }
}

VoxelLattice make_lattice(const Bounds& bounds, const Eigen::Vector3f& leaf_size,
                          std::string_view who) {
    check_leaf_size(leaf_size, who);
    VoxelLattice lat;
    // Float reciprocal and float products, exactly as pcl::VoxelGrid (inverse_leaf_size_).
    for (int a = 0; a < 3; ++a) lat.inverse_leaf[a] = 1.0f / leaf_size[a];
    // PCL's overflow test (voxel_grid.hpp): it warns and returns the input; we refuse.
    const auto extent = [&](int a) {
        return static_cast<int64_t>((bounds.max[a] - bounds.min[a]) * lat.inverse_leaf[a]) + 1;
    };
    const double pcl_cells = static_cast<double>(extent(0)) * static_cast<double>(extent(1)) *
                             static_cast<double>(extent(2));
    const auto overflow = [&]() {
        return InvalidArgument(fmt::format(
            "{}: leaf_size {} is too small for the bounds {} - {}: the voxel index would overflow "
            "32 bits (PCL warns and merges voxels); use a larger leaf or crop the cloud first",
            who, vec_str(leaf_size), vec_str(bounds.min), vec_str(bounds.max)));
    };
    if (!(pcl_cells <= static_cast<double>(std::numeric_limits<int32_t>::max()))) throw overflow();
    constexpr float kIntRange = 2147483648.0f;  // 2^31
    for (int a = 0; a < 3; ++a) {
        const float lo = std::floor(bounds.min[a] * lat.inverse_leaf[a]);
        const float hi = std::floor(bounds.max[a] * lat.inverse_leaf[a]);
        if (!(lo >= -kIntRange && hi < kIntRange)) throw overflow();
        lat.min_b[a] = static_cast<int>(lo);
        const int64_t div = static_cast<int64_t>(hi) - static_cast<int64_t>(lo) + 1;
        if (div > std::numeric_limits<int32_t>::max()) throw overflow();
        lat.div_b[a] = static_cast<int>(div);
    }
    const uint64_t cells = static_cast<uint64_t>(lat.div_b.x()) *
                           static_cast<uint64_t>(lat.div_b.y()) *
                           static_cast<uint64_t>(lat.div_b.z());
    if (cells > std::numeric_limits<uint32_t>::max()) throw overflow();
    lat.key_bits = std::bit_width(cells - 1);
    return lat;
}

namespace {
// Buffers above this many pairs (64 MB per vector) are released after each call.
constexpr std::size_t kRetainedPairs = std::size_t{1} << 22;
}  // namespace

void VoxelScratch::trim() {
    if (pairs.capacity() > kRetainedPairs) std::vector<uint64_t>().swap(pairs);
    if (tmp.capacity() > kRetainedPairs) std::vector<uint64_t>().swap(tmp);
}

VoxelScratch& voxel_scratch() {
    thread_local VoxelScratch scratch;
    return scratch;
}

void sorted_voxel_pairs(const PointCloud& cloud, const VoxelLattice& lattice, int threads,
                        VoxelScratch& scratch) {
    const std::size_t n = cloud.size();
    constexpr uint64_t kInvalid = std::numeric_limits<uint64_t>::max();
    std::vector<uint64_t>& pairs = scratch.pairs;
    pairs.resize(n);
    parallel_for(0, static_cast<int64_t>(n),
                 [&](int64_t i) {
                     const Eigen::Vector3f& p = cloud.positions[static_cast<std::size_t>(i)];
                     pairs[static_cast<std::size_t>(i)] =
                         is_finite(p) ? (static_cast<uint64_t>(lattice.key(p)) << 32) |
                                            static_cast<uint64_t>(i)
                                      : kInvalid;
                 },
                 {.threads = threads, .grain = 4096});
    // Drop the invalid points, keeping index order (the sort below is stable).
    pairs.erase(std::remove(pairs.begin(), pairs.end(), kInvalid), pairs.end());
    // Serial on purpose: the passes are memory-bound, and every extra parallel region costs a
    // scheduler slice when the cores are shared (measured: 5x slower under load at 2 threads).
    radix_sort_by_key(pairs, scratch.tmp, lattice.key_bits, 1);
}

AttributeAverager::AttributeAverager(const PointCloud& cloud, PointCloud& out, std::size_t size)
    : cloud_(cloud), out_(out) {
    out_ = PointCloud{};
    out_.positions.resize(size);
    if (cloud.has_normals()) out_.normals.resize(size);
    if (cloud.has_colors()) out_.colors.resize(size);
    if (cloud.has_intensities()) out_.intensities.resize(size);
    if (cloud.has_curvatures()) out_.curvatures.resize(size);
    if (cloud.has_labels()) out_.labels.resize(size);
    for (const auto& f : cloud.extra_fields) {
        out_.extra_fields.push_back(
            {f.name, f.type, f.count,
             std::vector<double>(size * static_cast<std::size_t>(f.count))});
    }
    out_.width = static_cast<uint32_t>(size);
    out_.height = 1;
    out_.sensor_origin = cloud.sensor_origin;
    out_.sensor_orientation = cloud.sensor_orientation;
}

void AttributeAverager::average(std::span<const int> members, std::size_t o) const {
    average_impl(members, o);
}

void AttributeAverager::average(std::span<const uint64_t> pairs, std::size_t o) const {
    struct PairIndices {
        std::span<const uint64_t> pairs;
        struct Iter {
            const uint64_t* p;
            int operator*() const { return pair_index(*p); }
            Iter& operator++() {
                ++p;
                return *this;
            }
            bool operator!=(const Iter& other) const { return p != other.p; }
        };
        [[nodiscard]] Iter begin() const { return {pairs.data()}; }
        [[nodiscard]] Iter end() const { return {pairs.data() + pairs.size()}; }
        [[nodiscard]] std::size_t size() const { return pairs.size(); }
        int operator[](std::size_t i) const { return pair_index(pairs[i]); }
    };
    average_impl(PairIndices{pairs}, o);
}

template <typename Members>
void AttributeAverager::average_impl(const Members& members, std::size_t o) const {
    const auto count = static_cast<double>(members.size());
    const auto countf = static_cast<float>(members.size());
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (int i : members) sum += cloud_.positions[static_cast<std::size_t>(i)].cast<double>();
    out_.positions[o] = (sum / count).cast<float>();

    if (cloud_.has_normals()) {
        // PCL's AccumulatorNormal: the normalised sum (non-finite normals left out).
        Eigen::Vector3d ns = Eigen::Vector3d::Zero();
        bool any = false;
        for (int i : members) {
            const Eigen::Vector3f& nrm = cloud_.normals[static_cast<std::size_t>(i)];
            if (!is_finite(nrm)) continue;
            ns += nrm.cast<double>();
            any = true;
        }
        const double len = ns.norm();
        out_.normals[o] = any && len > 0.0
                              ? Eigen::Vector3f((ns / len).cast<float>())
                              : Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
    }
    if (cloud_.has_colors()) {
        // PCL's AccumulatorRGBA: float(sum) / n truncated, per channel.
        uint64_t r = 0, g = 0, b = 0, a = 0;
        for (int i : members) {
            const Color& c = cloud_.colors[static_cast<std::size_t>(i)];
            r += c.r;
            g += c.g;
            b += c.b;
            a += c.a;
        }
        const auto channel = [countf](uint64_t s) {
            return static_cast<uint8_t>(static_cast<uint32_t>(static_cast<float>(s) / countf));
        };
        out_.colors[o] = Color{channel(r), channel(g), channel(b), channel(a)};
    }
    if (cloud_.has_intensities()) {
        double s = 0.0;
        for (int i : members) s += cloud_.intensities[static_cast<std::size_t>(i)];
        out_.intensities[o] = static_cast<float>(s / count);
    }
    if (cloud_.has_curvatures()) {
        double s = 0.0;
        int finite = 0;
        for (int i : members) {
            const float c = cloud_.curvatures[static_cast<std::size_t>(i)];
            if (!std::isfinite(c)) continue;
            s += c;
            ++finite;
        }
        out_.curvatures[o] =
            finite > 0 ? static_cast<float>(s / finite) : std::numeric_limits<float>::quiet_NaN();
    }
    if (cloud_.has_labels()) {
        // PCL's AccumulatorLabel: the most frequent label, the smallest on ties.
        if (members.size() == 1) {
            out_.labels[o] = cloud_.labels[static_cast<std::size_t>(members[0])];
        } else {
            std::map<uint32_t, std::size_t> votes;
            for (int i : members) ++votes[cloud_.labels[static_cast<std::size_t>(i)]];
            std::size_t best = 0;
            for (const auto& [label, n] : votes) {
                if (n > best) {
                    best = n;
                    out_.labels[o] = label;
                }
            }
        }
    }
    for (std::size_t f = 0; f < cloud_.extra_fields.size(); ++f) {
        const ExtraField& src = cloud_.extra_fields[f];
        ExtraField& dst = out_.extra_fields[f];
        const auto c = static_cast<std::size_t>(src.count);
        for (std::size_t j = 0; j < c; ++j) {
            double s = 0.0;
            for (int i : members) s += src.values[static_cast<std::size_t>(i) * c + j];
            dst.values[o * c + j] = s / count;
        }
    }
}

}  // namespace pointkit::filters_detail
