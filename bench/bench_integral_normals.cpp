// SPDX-License-Identifier: BSD-3-Clause
// Integral-image normal rows: pointkit's compute_integral_image_normals at ctx.threads against
// pcl::IntegralImageNormalEstimation (single-threaded: PCL has no OMP variant) on the organized
// milk scene, COVARIANCE_MATRIX and AVERAGE_3D_GRADIENT, smoothing 10, max depth change 0.02.
// Open3D has no integral-image normals. Both sides include the depth-change map, the distance
// map and the integral images (PCL builds its images in setInputCloud, so it is timed too).

#include <memory>

#include <fmt/core.h>
#include <pcl/features/integral_image_normal.h>

#include "bench_common.hpp"
#include "oracle_convert.hpp"
#include "pointkit/features/integral_image_normals.hpp"
#include "pointkit/io/point_cloud_io.hpp"

namespace pointkit::bench {

namespace {

constexpr const char* kMilkScene =
    "pcl-tutorials/correspondence_grouping/milk_cartoon_all_small_clorox.pcd";
constexpr float kSmoothing = 10.0f;
constexpr float kMaxDepthChange = 0.02f;

using PclEstimator = pcl::IntegralImageNormalEstimation<pcl::PointXYZ, pcl::Normal>;

std::string count_valid(const pcl::PointCloud<pcl::Normal>& n) {
    std::size_t valid = 0;
    for (const auto& p : n) valid += std::isfinite(p.normal_x) ? 1 : 0;
    return fmt::format("{} normals", valid);
}

void add_cases(const Context& ctx, std::vector<Case>& cases) {
    if (!ctx.has_data(kMilkScene)) return;
    auto cloud = std::make_shared<PointCloud>(read_point_cloud(ctx.data(kMilkScene)));
    auto pcl_in = to_pcl_xyz(*cloud);
    const std::string dataset =
        fmt::format("milk scene {}x{} (organized)", cloud->width, cloud->height);
    struct Variant {
        const char* label;
        IntegralNormalMethod method;
        PclEstimator::NormalEstimationMethod pcl_method;
    };
    for (const Variant v :
         {Variant{"integral normals covariance", IntegralNormalMethod::kCovarianceMatrix,
                  PclEstimator::COVARIANCE_MATRIX},
          Variant{"integral normals 3d gradient", IntegralNormalMethod::kAverage3dGradient,
                  PclEstimator::AVERAGE_3D_GRADIENT}}) {
        Case c{v.label, dataset, {}, {}, {}};
        auto pk_out = std::make_shared<NormalResult>();
        const IntegralImageNormalParams params{.method = v.method,
                                               .smoothing_size = kSmoothing,
                                               .max_depth_change_factor = kMaxDepthChange,
                                               .threads = ctx.threads};
        c.pointkit = Impl{
            {},
            [=] { *pk_out = compute_integral_image_normals(*cloud, params); },
            [=] { return fmt::format("{} normals", pk_out->normals.size() - pk_out->invalid); }};
        auto pcl_out = std::make_shared<pcl::PointCloud<pcl::Normal>>();
        const auto pcl_method = v.pcl_method;
        c.pcl = Impl{{},
                     [=] {
                         PclEstimator ne;
                         ne.setNormalEstimationMethod(pcl_method);
                         ne.setNormalSmoothingSize(kSmoothing);
                         ne.setMaxDepthChangeFactor(kMaxDepthChange);
                         ne.setInputCloud(pcl_in);
                         ne.compute(*pcl_out);
                     },
                     [=] { return count_valid(*pcl_out); }};
        cases.push_back(std::move(c));
    }
}

}  // namespace

static const Registrar reg("integral_normals", add_cases);

}  // namespace pointkit::bench
