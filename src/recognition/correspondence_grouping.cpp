// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/recognition/correspondence_grouping.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/registration/correspondence_rejection.hpp"

namespace pointkit {

namespace {

bool finite3(const Eigen::Vector3f& v) { return v.allFinite(); }

void check_indices(const Correspondences& corrs, std::size_t model_size, std::size_t scene_size,
                   const char* who) {
    for (const auto& c : corrs) {
        if (c.query < 0 || static_cast<std::size_t>(c.query) >= model_size || c.match < 0 ||
            static_cast<std::size_t>(c.match) >= scene_size) {
            throw InvalidArgument(std::string(who) + ": correspondence (" +
                                  std::to_string(c.query) + ", " + std::to_string(c.match) +
                                  ") out of range of " + std::to_string(model_size) +
                                  " model and " + std::to_string(scene_size) + " scene points");
        }
    }
}

void check_ransac(const GroupingRansacParams& p, const char* who) {
    if (p.max_iterations < 1) {
        throw InvalidArgument(std::string(who) + ": ransac.max_iterations must be >= 1, got " +
                              std::to_string(p.max_iterations));
    }
}

/// RANSAC over one group (PCL's CorrespondenceRejectorSampleConsensus in both groupings).
void finish_group(CorrespondenceGroup& group, std::span<const Eigen::Vector3f> model,
                  std::span<const Eigen::Vector3f> scene, float threshold,
                  const GroupingRansacParams& ransac) {
    const SampleConsensusRejection r =
        reject_sample_consensus(group.consensus, model, scene,
                                {.inlier_threshold = threshold,
                                 .max_iterations = ransac.max_iterations,
                                 .refine = false,
                                 .seed = ransac.seed});
    group.correspondences = r.inliers;
    group.pose_found = r.model_found;
    group.T_scene_model = r.T_target_source.cast<float>();
}

}  // namespace

std::vector<CorrespondenceGroup> group_geometric_consistency(
    std::span<const Eigen::Vector3f> model_points, std::span<const Eigen::Vector3f> scene_points,
    const Correspondences& correspondences, const GeometricConsistencyParams& params) {
    constexpr const char* kWho = "group_geometric_consistency";
    if (!(params.consensus_size > 0.0f) || !std::isfinite(params.consensus_size)) {
        throw InvalidArgument(std::string(kWho) + ": consensus_size must be finite and > 0, got " +
                              std::to_string(params.consensus_size));
    }
    if (params.threshold < 0) {
        throw InvalidArgument(std::string(kWho) + ": threshold must be >= 0, got " +
                              std::to_string(params.threshold));
    }
    check_ransac(params.ransac, kWho);
    check_indices(correspondences, model_points.size(), scene_points.size(), kWho);

    // Sorted by increasing descriptor distance (PCL sorts with std::sort; stable here so that
    // equal distances keep their input order on every standard library).
    Correspondences sorted;
    sorted.reserve(correspondences.size());
    for (const auto& c : correspondences) {
        if (finite3(model_points[static_cast<std::size_t>(c.query)]) &&
            finite3(scene_points[static_cast<std::size_t>(c.match)]))
            sorted.push_back(c);
    }
    std::stable_sort(
        sorted.begin(), sorted.end(),
        [](const Correspondence& a, const Correspondence& b) { return a.distance < b.distance; });
    const std::size_t n = sorted.size();
    std::vector<Eigen::Vector3f> m(n);
    std::vector<Eigen::Vector3f> s(n);
    for (std::size_t i = 0; i < n; ++i) {
        m[i] = model_points[static_cast<std::size_t>(sorted[i].query)];
        s[i] = scene_points[static_cast<std::size_t>(sorted[i].match)];
    }

    std::vector<CorrespondenceGroup> groups;
    std::vector<char> taken(n, 0);
    std::vector<std::size_t> consensus;
    const double eps = params.consensus_size;
    for (std::size_t i = 0; i < n; ++i) {
        if (taken[i]) continue;
        consensus.assign(1, i);
        for (std::size_t j = 0; j < n; ++j) {
            if (j == i || taken[j]) continue;
            bool good = true;
            for (const std::size_t k : consensus) {
                // The pairwise-distance test of Chen and Bhanu, in PCL's arithmetic (float
                // norms, compared in double).
                const float scene_d = (s[k] - s[j]).norm();
                const float model_d = (m[k] - m[j]).norm();
                if (std::abs(static_cast<double>(scene_d - model_d)) > eps) {
                    good = false;
                    break;
                }
            }
            if (good) consensus.push_back(j);
        }
        if (static_cast<int>(consensus.size()) > params.threshold) {
            CorrespondenceGroup group;
            group.consensus.reserve(consensus.size());
            for (const std::size_t j : consensus) {
                group.consensus.push_back(sorted[j]);
                taken[j] = 1;
            }
            group.votes = static_cast<double>(consensus.size());
            finish_group(group, model_points, scene_points, params.consensus_size, params.ransac);
            groups.push_back(std::move(group));
        }
    }
    return groups;
}

namespace {

/// The sparse Hough space: PCL's dense grid (HoughSpace3D) without the empty bins. Bin indices
/// are PCL's linear ones (x fastest), so iteration in index order is PCL's order.
struct HoughSpace {
    Eigen::Vector3d min = Eigen::Vector3d::Zero();
    Eigen::Vector3d bin = Eigen::Vector3d::Zero();
    Eigen::Vector3i count = Eigen::Vector3i::Zero();
    int64_t stride[4] = {1, 0, 0, 0};
    std::unordered_map<int64_t, double> value;
    std::unordered_map<int64_t, std::vector<int>> voters;

    HoughSpace(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double bin_size) {
        min = lo;
        bin.setConstant(bin_size);
        for (int d = 0; d < 3; ++d)
            count[d] = static_cast<int>(std::ceil((hi[d] - lo[d]) / bin[d]));
        for (int d = 1; d <= 3; ++d) stride[d] = stride[d - 1] * count[d - 1];
    }

    void add(int64_t index, double w, int voter) {
        value[index] += w;
        std::vector<int>& v = voters[index];
        if (v.empty() || v.back() != voter) v.push_back(voter);
    }

    /// The whole vote in its bin (HoughSpace3D::vote).
    void vote(const Eigen::Vector3d& p, double w, int voter) {
        int64_t index = 0;
        for (int d = 0; d < 3; ++d) {
            const int b = static_cast<int>(std::floor((p[d] - min[d]) / bin[d]));
            if (b < 0 || b >= count[d]) return;
            index += stride[d] * b;
        }
        add(index, w, voter);
    }

    /// Trilinear sharing among the 8 bins around the vote (HoughSpace3D::voteInt): per axis the
    /// central bin gets 1 - |offset from its centre| / bin and the neighbour on the vote's side
    /// the rest; PCL computes these weights in float.
    void vote_interpolated(const Eigen::Vector3d& p, double w, int voter) {
        int central[3];
        int side[3];
        float central_w[3];
        for (int d = 0; d < 3; ++d) {
            central[d] = static_cast<int>(std::floor((p[d] - min[d]) / bin[d]));
            if (central[d] < 0 || central[d] >= count[d]) return;
            const auto centre =
                static_cast<float>((2.0 * static_cast<double>(central[d]) * bin[d] + bin[d]) / 2.0);
            const double offset = p[d] - min[d];
            central_w[d] =
                static_cast<float>(1.0 - (std::abs(offset - static_cast<double>(centre)) / bin[d]));
            if (offset < static_cast<double>(centre))
                side[d] = central[d] - 1;
            else if (offset > static_cast<double>(centre))
                side[d] = central[d] + 1;
            else
                side[d] = central[d];
        }
        // PCL walks the 27 neighbours with x fastest; of them only the 8 whose coordinate on
        // every axis is the central or the side bin get weight (in that order of the walk).
        for (int n = 0; n < 27; ++n) {
            int64_t index = 0;
            float weight = 1.0f;
            bool valid = true;
            int code = n;
            for (int d = 0; d < 3 && valid; ++d) {
                const int c = central[d] + code % 3 - 1;
                code /= 3;
                if (c < 0 || c >= count[d]) {
                    valid = false;
                } else if (c == side[d]) {  // PCL tests the side bin first
                    weight *= 1.0f - central_w[d];
                } else if (c == central[d]) {
                    weight *= central_w[d];
                } else {
                    valid = false;
                }
                index += static_cast<int64_t>(c) * stride[d];
            }
            if (valid) add(index, w * static_cast<double>(weight), voter);
        }
    }

    [[nodiscard]] double at(int64_t index) const {
        const auto it = value.find(index);
        return it == value.end() ? 0.0 : it->second;
    }
};

}  // namespace

std::vector<CorrespondenceGroup> group_hough_3d(std::span<const Eigen::Vector3f> model_points,
                                                std::span<const Eigen::Matrix3f> model_frames,
                                                std::span<const Eigen::Vector3f> scene_points,
                                                std::span<const Eigen::Matrix3f> scene_frames,
                                                const Correspondences& correspondences,
                                                const Hough3dParams& params) {
    constexpr const char* kWho = "group_hough_3d";
    if (!(params.bin_size > 0.0f) || !std::isfinite(params.bin_size)) {
        throw InvalidArgument(std::string(kWho) + ": bin_size must be finite and > 0, got " +
                              std::to_string(params.bin_size));
    }
    if (!std::isfinite(params.threshold) || params.threshold < -1.0) {
        throw InvalidArgument(std::string(kWho) + ": threshold must be finite and >= -1, got " +
                              std::to_string(params.threshold));
    }
    check_ransac(params.ransac, kWho);
    if (model_frames.size() != model_points.size()) {
        throw InvalidArgument(std::string(kWho) + ": " + std::to_string(model_frames.size()) +
                              " model frames for " + std::to_string(model_points.size()) +
                              " model points");
    }
    if (scene_frames.size() != scene_points.size()) {
        throw InvalidArgument(std::string(kWho) + ": " + std::to_string(scene_frames.size()) +
                              " scene frames for " + std::to_string(scene_points.size()) +
                              " scene points");
    }
    check_indices(correspondences, model_points.size(), scene_points.size(), kWho);
    std::vector<CorrespondenceGroup> groups;
    if (correspondences.empty()) return groups;

    // Training (PCL's Hough3DGrouping::train): the centroid of the model key points, summed in
    // float as PCL, and each model point's vector to it in the point's frame.
    Eigen::Vector3f centroid = Eigen::Vector3f::Zero();
    std::size_t finite_model = 0;
    for (const auto& p : model_points) {
        if (!finite3(p)) continue;
        centroid += p;
        ++finite_model;
    }
    if (finite_model == 0) return groups;
    centroid /= static_cast<float>(finite_model);
    const auto dot3 = [](const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
        return (a.x() * b.x() + a.y() * b.y()) + a.z() * b.z();  // Eigen's unrolled order
    };

    // Votes (PCL's houghVoting), in float, stored in double.
    const std::size_t n = correspondences.size();
    std::vector<Eigen::Vector3d> votes(n);
    std::vector<char> votes_ok(n, 0);
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::max());
    Eigen::Vector3d hi = Eigen::Vector3d::Constant(-std::numeric_limits<double>::max());
    float max_distance = -std::numeric_limits<float>::max();
    for (std::size_t i = 0; i < n; ++i) {
        const auto mi = static_cast<std::size_t>(correspondences[i].query);
        const auto si = static_cast<std::size_t>(correspondences[i].match);
        const Eigen::Matrix3f& fm = model_frames[mi];
        const Eigen::Matrix3f& fs = scene_frames[si];
        const Eigen::Vector3f& s = scene_points[si];
        if (!fm.allFinite() || !fs.allFinite() || !finite3(s) || !finite3(model_points[mi]))
            continue;
        const Eigen::Vector3f to_centroid = centroid - model_points[mi];
        const Eigen::Vector3f v(dot3(fm.row(0).transpose(), to_centroid),
                                dot3(fm.row(1).transpose(), to_centroid),
                                dot3(fm.row(2).transpose(), to_centroid));
        Eigen::Vector3d vote;
        for (int d = 0; d < 3; ++d) {
            const float value = fs(0, d) * v.x() + fs(1, d) * v.y() + fs(2, d) * v.z() + s[d];
            vote[d] = static_cast<double>(value);
        }
        votes[i] = vote;
        votes_ok[i] = 1;
        lo = lo.cwiseMin(vote);
        hi = hi.cwiseMax(vote);
        if (params.interpolation && max_distance < correspondences[i].distance)
            max_distance = correspondences[i].distance;
    }
    if (lo.x() > hi.x()) return groups;  // no finite vote

    HoughSpace space(lo, hi, static_cast<double>(params.bin_size));
    for (std::size_t i = 0; i < n; ++i) {
        if (!votes_ok[i]) continue;
        double weight = 1.0;
        // As PCL: the maximum distance is only gathered when interpolating.
        if (params.distance_weight && max_distance != 0.0f)
            weight = 1.0 - static_cast<double>(correspondences[i].distance / max_distance);
        if (params.interpolation)
            space.vote_interpolated(votes[i], weight, static_cast<int>(i));
        else
            space.vote(votes[i], weight, static_cast<int>(i));
    }

    // Maxima (HoughSpace3D::findMaxima): value >= threshold and no face neighbour larger.
    double min_value = params.threshold;
    if (min_value < 0.0) {
        double largest = std::numeric_limits<double>::min();
        for (const auto& [index, value] : space.value) largest = std::max(largest, value);
        min_value = -min_value * largest;
    }
    std::vector<int64_t> bins;
    bins.reserve(space.value.size());
    for (const auto& [index, value] : space.value) {
        if (!(value < min_value)) bins.push_back(index);
    }
    std::sort(bins.begin(), bins.end());
    for (const int64_t index : bins) {
        const double value = space.at(index);
        bool maximum = true;
        int64_t rest = index;
        for (int d = 2; d >= 0 && maximum; --d) {
            rest %= space.stride[d + 1];
            const int64_t coord = rest / space.stride[d];
            if (coord > 0 && value < space.at(index - space.stride[d])) maximum = false;
            if (coord < space.count[d] - 1 && value < space.at(index + space.stride[d]))
                maximum = false;
        }
        if (!maximum) continue;
        CorrespondenceGroup group;
        group.votes = value;
        for (const int voter : space.voters.at(index))
            group.consensus.push_back(correspondences[static_cast<std::size_t>(voter)]);
        finish_group(group, model_points, scene_points, params.bin_size, params.ransac);
        groups.push_back(std::move(group));
    }
    return groups;
}

}  // namespace pointkit
