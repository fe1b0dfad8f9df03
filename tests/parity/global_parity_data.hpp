// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The clouds the global-descriptor parity tests share: the milk model, bun0 (its stored normals)
// and the object clusters of table_scene_mug_stereo_textured.pcd, each with normals computed
// once and handed bit-identically to pointkit and PCL. Points without a finite normal are
// dropped first (pointkit leaves them out, PCL would bin NaN features).

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/features/normals.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/search/kdtree.hpp"
#include "pointkit/segmentation/tabletop.hpp"
#include "test_data.hpp"

namespace pointkit::testing {

constexpr const char* kMilkModel = "pcl-test/milk.pcd";
constexpr const char* kBun0 = "pcl-test/bun0.pcd";
constexpr const char* kMugScene = "pcl-test/table_scene_mug_stereo_textured.pcd";

/// One cluster, in both libraries' types.
struct ParityCloud {
    std::string label;
    PointCloud cloud;  ///< positions + normals (+ curvatures), all finite
    pcl::PointCloud<pcl::PointXYZ>::Ptr xyz{new pcl::PointCloud<pcl::PointXYZ>};
    pcl::PointCloud<pcl::Normal>::Ptr normals{new pcl::PointCloud<pcl::Normal>};
    pcl::PointCloud<pcl::PointNormal>::Ptr point_normals{new pcl::PointCloud<pcl::PointNormal>};
};

/// Keeps the points of `c` with finite position and normal and mirrors them into PCL types.
inline ParityCloud make_parity_cloud(std::string label, const PointCloud& c) {
    ParityCloud out;
    out.label = std::move(label);
    for (std::size_t i = 0; i < c.size(); ++i) {
        if (!is_finite(c.positions[i]) || !is_finite(c.normals[i])) continue;
        out.cloud.positions.push_back(c.positions[i]);
        out.cloud.normals.push_back(c.normals[i]);
        out.cloud.curvatures.push_back(c.has_curvatures() ? c.curvatures[i] : 0.0f);
    }
    out.cloud.width = static_cast<uint32_t>(out.cloud.size());
    out.cloud.height = 1;
    for (std::size_t i = 0; i < out.cloud.size(); ++i) {
        const auto& p = out.cloud.positions[i];
        const auto& n = out.cloud.normals[i];
        pcl::PointXYZ q;
        q.x = p.x();
        q.y = p.y();
        q.z = p.z();
        out.xyz->push_back(q);
        pcl::Normal m;
        m.normal_x = n.x();
        m.normal_y = n.y();
        m.normal_z = n.z();
        m.curvature = out.cloud.curvatures[i];
        out.normals->push_back(m);
        pcl::PointNormal pn;
        pn.x = p.x();
        pn.y = p.y();
        pn.z = p.z();
        pn.normal_x = n.x();
        pn.normal_y = n.y();
        pn.normal_z = n.z();
        pn.curvature = out.cloud.curvatures[i];
        out.point_normals->push_back(pn);
    }
    return out;
}

/// The milk model, bun0 and the mug scene's clusters (whatever of them is present).
inline std::vector<ParityCloud> load_parity_clouds() {
    std::vector<ParityCloud> out;
    if (std::filesystem::exists(data_path(kMilkModel))) {
        const PointCloud milk = read_point_cloud(data_path(kMilkModel));
        out.push_back(make_parity_cloud("milk", with_normals(milk, {.radius = 0.01f})));
    }
    if (std::filesystem::exists(data_path(kBun0))) {
        out.push_back(make_parity_cloud("bun0", read_point_cloud(data_path(kBun0))));
    }
    if (std::filesystem::exists(data_path(kMugScene))) {
        const PointCloud scene = read_point_cloud(data_path(kMugScene));
        const TabletopResult t = segment_tabletop(scene);
        for (std::size_t k = 0; k < t.clusters.size(); ++k) {
            const PointCloud cluster = select(scene, t.clusters[k]);
            out.push_back(make_parity_cloud("mug cluster " + std::to_string(k),
                                            with_normals(cluster, {.radius = 0.01f})));
        }
    }
    return out;
}

/// Relative L1 distance |a - b|_1 / |b|_1 (|a - b|_1 when b is 0).
inline double relative_l1(std::span<const float> a, std::span<const float> b) {
    double diff = 0.0;
    double norm = 0.0;
    for (std::size_t d = 0; d < a.size(); ++d) {
        diff += std::fabs(static_cast<double>(a[d]) - b[d]);
        norm += std::fabs(static_cast<double>(b[d]));
    }
    return norm > 0.0 ? diff / norm : diff;
}

}  // namespace pointkit::testing
