// SPDX-License-Identifier: BSD-3-Clause
// Discrimination on real shapes (issue 8): one training view per class of PCL's ISM tutorial
// data (cat, horse, lioness, michael, wolf) and one test view each, nearest-neighbour
// classification with each global descriptor (L1 distance; for CVFH and OUR-CVFH the smallest
// distance over the two views' rows). The table is in docs/global-descriptors.md.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "pointkit/features/cvfh.hpp"
#include "pointkit/features/esf.hpp"
#include "pointkit/features/gfpfh.hpp"
#include "pointkit/features/global_pfh.hpp"
#include "pointkit/features/grsd.hpp"
#include "pointkit/features/normals.hpp"
#include "pointkit/features/vfh.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "test_data.hpp"

namespace pk = pointkit;

namespace {

constexpr std::array<const char*, 5> kClasses{"cat", "horse", "lioness", "michael", "wolf"};

/// The view in metres (the files are in millimetres) with PCA normals (k = 15) facing the
/// origin and their curvatures.
pk::PointCloud load_view(const std::string& kind, const char* name) {
    pk::PointCloud c = pk::read_point_cloud(
        pk::testing::data_path("pcl-tutorials/ism/ism_" + kind + "_" + name + ".pcd"));
    for (auto& p : c.positions) p *= 0.001f;
    return pk::with_normals(c, {.k = 15, .viewpoint = Eigen::Vector3f::Zero()});
}

using Describe = std::function<pk::Descriptors(const pk::PointCloud&)>;

double l1(std::span<const float> a, std::span<const float> b) {
    double s = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) s += std::fabs(static_cast<double>(a[i]) - b[i]);
    return s;
}

double distance(const pk::Descriptors& a, const pk::Descriptors& b) {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < a.rows(); ++i)
        for (std::size_t j = 0; j < b.rows(); ++j)
            if (a.is_valid(i) && b.is_valid(j)) best = std::min(best, l1(a.row(i), b.row(j)));
    return best;
}

std::vector<int> every_kth(const pk::PointCloud& c, std::size_t at_most) {
    std::vector<int> idx;
    const std::size_t step = std::max<std::size_t>(1, c.size() / at_most);
    for (std::size_t i = 0; i < c.size(); i += step) idx.push_back(static_cast<int>(i));
    return idx;
}

TEST(GlobalDiscrimination, IsmNearestNeighbour) {
    for (const char* name : kClasses) {
        POINTKIT_REQUIRE_DATA(std::string("pcl-tutorials/ism/ism_train_") + name + ".pcd");
        POINTKIT_REQUIRE_DATA(std::string("pcl-tutorials/ism/ism_test_") + name + ".pcd");
    }
    std::vector<pk::PointCloud> train, test;
    for (const char* name : kClasses) {
        train.push_back(load_view("train", name));
        test.push_back(load_view("test", name));
    }
    const std::vector<std::pair<std::string, Describe>> descriptors{
        {"VFH", [](const pk::PointCloud& c) { return pk::compute_vfh(c).descriptors; }},
        {"VFH (size, normalised)",
         [](const pk::PointCloud& c) {
             return pk::compute_vfh(c, {.normalize_distances = true, .size_component = true})
                 .descriptors;
         }},
        {"CVFH", [](const pk::PointCloud& c) { return pk::compute_cvfh(c).descriptors; }},
        {"OUR-CVFH", [](const pk::PointCloud& c) { return pk::compute_our_cvfh(c).descriptors; }},
        {"ESF", [](const pk::PointCloud& c) { return pk::compute_esf(c).descriptors; }},
        {"GRSD",
         [](const pk::PointCloud& c) {
             const pk::KdTree tree(c);
             return pk::compute_grsd(c, tree, {.width = 0.01f}).descriptors;
         }},
        {"GFPFH (RSD labels, counts / lines)",
         [](const pk::PointCloud& c) {
             const pk::KdTree tree(c);
             const auto labels = pk::rsd_surface_labels(c, tree, 0.01f);
             pk::Descriptors d = pk::compute_gfpfh(c, labels).descriptors;
             double sum = 0.0;
             for (const float v : d.row(0)) sum += v;
             for (float& v : d.row(0)) v = static_cast<float>(v / sum);
             return d;
         }},
        {"global PFH",
         [](const pk::PointCloud& c) {
             return pk::compute_global_pfh(c, {}, every_kth(c, 1000)).descriptors;
         }},
    };
    std::printf("| descriptor | correct | predicted (cat, horse, lioness, michael, wolf) |\n");
    std::printf("|---|---|---|\n");
    int best = 0;
    for (const auto& [label, describe] : descriptors) {
        std::vector<pk::Descriptors> tr;
        for (const auto& c : train) tr.push_back(describe(c));
        int correct = 0;
        std::string predicted;
        for (std::size_t t = 0; t < test.size(); ++t) {
            const pk::Descriptors d = describe(test[t]);
            std::size_t arg = 0;
            double bestd = std::numeric_limits<double>::infinity();
            for (std::size_t k = 0; k < tr.size(); ++k) {
                const double dist = distance(d, tr[k]);
                if (dist < bestd) {
                    bestd = dist;
                    arg = k;
                }
            }
            correct += arg == t;
            predicted += std::string(t ? ", " : "") + kClasses[arg];
        }
        best = std::max(best, correct);
        std::printf("| %s | %d / 5 | %s |\n", label.c_str(), correct, predicted.c_str());
    }
    // Chance is 1 in 5; the best global descriptor must do clearly better.
    EXPECT_GE(best, 3);
}

}  // namespace
