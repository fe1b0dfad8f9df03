// SPDX-License-Identifier: BSD-3-Clause
// Filter rows: voxel grid (5 mm, 1 cm), statistical outlier removal (k 50, σ 1), uniform
// sampling and crop box on the milk scene, pointkit against PCL and Open3D at ctx.threads;
// moving least squares on the bun000 scan and the milk scene at 5 mm against PCL.
// PCL's VoxelGrid, UniformSampling, StatisticalOutlierRemoval and CropBox are single-threaded
// (PCL has no OMP variant of them); Open3D's VoxelDownSample and Crop are too, its
// RemoveStatisticalOutliers uses OpenMP.

#include <memory>

#include <fmt/core.h>
#include <omp.h>
#include <open3d/geometry/BoundingVolume.h>
#include <open3d/geometry/PointCloud.h>
#include <pcl/filters/crop_box.h>
#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/filters/uniform_sampling.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/io/pcd_io.h>
#include <pcl/search/kdtree.h>
#include <pcl/surface/mls.h>

#include "bench_common.hpp"
#include "oracle_convert.hpp"
#include "pointkit/filters/crop_box.hpp"
#include "pointkit/filters/moving_least_squares.hpp"
#include "pointkit/filters/statistical_outlier_removal.hpp"
#include "pointkit/filters/uniform_sampling.hpp"
#include "pointkit/filters/voxel_grid.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit::bench {

namespace {

constexpr const char* kMilkScene =
    "pcl-tutorials/correspondence_grouping/milk_cartoon_all_small_clorox.pcd";
constexpr int kSorK = 50;
constexpr double kSorStddev = 1.0;

struct Inputs {
    std::shared_ptr<PointCloud> cloud;
    pcl::PointCloud<pcl::PointXYZRGBA>::Ptr pcl;        // as loaded (organized)
    pcl::PointCloud<pcl::PointXYZRGBA>::Ptr pcl_flat;   // height 1: PCL's SOR uses a k-d tree
    std::shared_ptr<open3d::geometry::PointCloud> o3d;  // finite points
};

void add_basic_cases(const Context& ctx, std::vector<Case>& cases) {
    if (!ctx.has_data(kMilkScene)) return;
    Inputs in;
    in.cloud = std::make_shared<PointCloud>(read_point_cloud(ctx.data(kMilkScene)));
    in.pcl = std::make_shared<pcl::PointCloud<pcl::PointXYZRGBA>>();
    pcl::io::loadPCDFile(ctx.data(kMilkScene).string(), *in.pcl);
    in.pcl_flat = std::make_shared<pcl::PointCloud<pcl::PointXYZRGBA>>(*in.pcl);
    in.pcl_flat->width = static_cast<uint32_t>(in.pcl_flat->size());
    in.pcl_flat->height = 1;
    in.o3d = to_open3d(*in.cloud);
    for (std::size_t i = 0; i < in.cloud->size(); ++i) {
        if (!is_finite(in.cloud->positions[i])) continue;
        const Color& c = in.cloud->colors.empty() ? Color{} : in.cloud->colors[i];
        in.o3d->colors_.emplace_back(c.r / 255.0, c.g / 255.0, c.b / 255.0);
    }
    const std::string dataset = fmt::format("milk scene {}k", in.cloud->size() / 1000);
    const int threads = ctx.threads;

    // --- voxel grid ----------------------------------------------------------------------
    for (const float leaf : {0.005f, 0.01f}) {
        Case c{fmt::format("voxel grid {:g} mm", leaf * 1000.0f), dataset, {}, {}, {}};
        auto pk_out = std::make_shared<PointCloud>();
        c.pointkit = Impl{
            {},
            [=] {
                *pk_out = voxel_grid(
                    *in.cloud, {.leaf_size = Eigen::Vector3f::Constant(leaf), .threads = threads});
            },
            [=] { return fmt::format("{} pts", pk_out->size()); }};
        auto pcl_out = std::make_shared<pcl::PointCloud<pcl::PointXYZRGBA>>();
        c.pcl = Impl{{},
                     [=] {
                         pcl::VoxelGrid<pcl::PointXYZRGBA> vg;
                         vg.setInputCloud(in.pcl);
                         vg.setLeafSize(leaf, leaf, leaf);
                         vg.filter(*pcl_out);
                     },
                     [=] { return fmt::format("{} pts", pcl_out->size()); }};
        auto o3_out = std::make_shared<std::shared_ptr<open3d::geometry::PointCloud>>();
        c.open3d = Impl{{},
                        [=] { *o3_out = in.o3d->VoxelDownSample(static_cast<double>(leaf)); },
                        [=] { return fmt::format("{} pts", (*o3_out)->points_.size()); }};
        cases.push_back(std::move(c));
    }

    // --- statistical outlier removal (tree build included for all three) ------------------
    {
        Case c{fmt::format("SOR k={} σ={:g}", kSorK, kSorStddev), dataset, {}, {}, {}};
        auto pk_out = std::make_shared<OutlierResult>();
        c.pointkit =
            Impl{{},
                 [=] {
                     *pk_out = statistical_outlier_removal(
                         *in.cloud, {.k = kSorK, .stddev_mul = kSorStddev, .threads = threads});
                 },
                 [=] { return fmt::format("{} kept", pk_out->kept.size()); }};
        auto pcl_out = std::make_shared<pcl::Indices>();
        c.pcl = Impl{{},
                     [=] {
                         pcl::StatisticalOutlierRemoval<pcl::PointXYZRGBA> sor;
                         sor.setInputCloud(in.pcl_flat);
                         sor.setMeanK(kSorK);
                         sor.setStddevMulThresh(kSorStddev);
                         sor.filter(*pcl_out);
                     },
                     [=] {
                         // PCL 1.13 keeps the NaN points; count the finite ones.
                         std::size_t n = 0;
                         for (int i : *pcl_out)
                             n += is_finite(in.cloud->positions[static_cast<std::size_t>(i)]);
                         return fmt::format("{} kept", n);
                     }};
        auto o3_out = std::make_shared<std::vector<std::size_t>>();
        c.open3d = Impl{[=] { omp_set_num_threads(threads); },
                        [=] {
                            auto [cloud, idx] =
                                in.o3d->RemoveStatisticalOutliers(kSorK, kSorStddev);
                            *o3_out = std::move(idx);
                        },
                        [=] { return fmt::format("{} kept", o3_out->size()); }};
        cases.push_back(std::move(c));
    }

    // --- uniform sampling (no Open3D equivalent) -----------------------------------------
    {
        constexpr float kLeaf = 0.01f;
        Case c{"uniform sampling 10 mm", dataset, {}, {}, {}};
        auto pk_out = std::make_shared<Indices>();
        c.pointkit = Impl{{},
                          [=] {
                              *pk_out = uniform_sampling(*in.cloud,
                                                         {.leaf_size = kLeaf, .threads = threads});
                          },
                          [=] { return fmt::format("{} pts", pk_out->size()); }};
        auto pcl_out = std::make_shared<pcl::PointCloud<pcl::PointXYZRGBA>>();
        c.pcl = Impl{{},
                     [=] {
                         pcl::UniformSampling<pcl::PointXYZRGBA> us;
                         us.setInputCloud(in.pcl);
                         us.setRadiusSearch(kLeaf);
                         us.filter(*pcl_out);
                     },
                     [=] { return fmt::format("{} pts", pcl_out->size()); }};
        cases.push_back(std::move(c));
    }

    // --- crop box: the central half of the bounds ----------------------------------------
    {
        const Bounds b = compute_bounds(*in.cloud);
        const Eigen::Vector3f lo = b.min + 0.25f * (b.max - b.min);
        const Eigen::Vector3f hi = b.max - 0.25f * (b.max - b.min);
        Case c{"crop box (axis-aligned)", dataset, {}, {}, {}};
        auto pk_out = std::make_shared<Indices>();
        c.pointkit = Impl{{},
                          [=] { *pk_out = crop_box(*in.cloud, {.min = lo, .max = hi}); },
                          [=] { return fmt::format("{} pts", pk_out->size()); }};
        auto pcl_out = std::make_shared<pcl::Indices>();
        c.pcl = Impl{{},
                     [=] {
                         pcl::CropBox<pcl::PointXYZRGBA> cb;
                         cb.setInputCloud(in.pcl);
                         cb.setMin(Eigen::Vector4f(lo.x(), lo.y(), lo.z(), 1.0f));
                         cb.setMax(Eigen::Vector4f(hi.x(), hi.y(), hi.z(), 1.0f));
                         cb.filter(*pcl_out);
                     },
                     [=] { return fmt::format("{} pts", pcl_out->size()); }};
        auto o3_out = std::make_shared<std::shared_ptr<open3d::geometry::PointCloud>>();
        const open3d::geometry::AxisAlignedBoundingBox box(lo.cast<double>(), hi.cast<double>());
        c.open3d = Impl{{},
                        [=] { *o3_out = in.o3d->Crop(box); },
                        [=] { return fmt::format("{} pts", (*o3_out)->points_.size()); }};
        cases.push_back(std::move(c));
    }
}

/// Moving least squares, order 2, simple projection, normals: pointkit (tree build included)
/// against pcl::MovingLeastSquares<PointXYZ, PointNormal> with setNumberOfThreads(threads) (its
/// OpenMP loop) and a k-d tree it builds itself.
void add_mls_case(const Context& ctx, std::vector<Case>& cases, const std::string& dataset,
                  std::shared_ptr<PointCloud> cloud, float radius) {
    auto pcl_in = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    for (const auto& p : cloud->positions) pcl_in->push_back({p.x(), p.y(), p.z()});
    const int threads = ctx.threads;
    Case c{fmt::format("MLS order 2 r={:g} mm", radius * 1000.0f), dataset, {}, {}, {}};
    auto pk_out = std::make_shared<MlsResult>();
    c.pointkit =
        Impl{{},
             [=] {
                 *pk_out = moving_least_squares(
                     *cloud,
                     {.radius = radius, .order = 2, .compute_normals = true, .threads = threads});
             },
             [=] { return fmt::format("{} pts", pk_out->cloud.size()); }};
    auto pcl_out = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
    c.pcl =
        Impl{{},
             [=] {
                 pcl::MovingLeastSquares<pcl::PointXYZ, pcl::PointNormal> mls;
                 mls.setInputCloud(pcl_in);
                 mls.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>(false));
                 mls.setSearchRadius(radius);
                 mls.setPolynomialOrder(2);
                 mls.setComputeNormals(true);
                 mls.setNumberOfThreads(static_cast<unsigned>(threads));
                 mls.process(*pcl_out);
             },
             [=] { return fmt::format("{} pts", pcl_out->size()); }};
    cases.push_back(std::move(c));
}

void add_mls_cases(const Context& ctx, std::vector<Case>& cases) {
    constexpr const char* kBunnyScan = "stanford-bunny-scans/bun000.ply";
    if (ctx.has_data(kBunnyScan)) {
        auto cloud = std::make_shared<PointCloud>(read_point_cloud(ctx.data(kBunnyScan)));
        add_mls_case(ctx, cases, fmt::format("bun000 scan {}k", cloud->size() / 1000), cloud,
                     0.003f);
    }
    if (ctx.has_data(kMilkScene)) {
        // The scene at 5 mm, smoothed with a 2 cm radius (about 50 neighbours per point).
        const PointCloud scene = read_point_cloud(ctx.data(kMilkScene));
        auto cloud = std::make_shared<PointCloud>();
        cloud->positions =
            voxel_grid(scene, {.leaf_size = Eigen::Vector3f::Constant(0.005f)}).positions;
        cloud->width = static_cast<uint32_t>(cloud->positions.size());
        add_mls_case(ctx, cases, fmt::format("milk scene 5 mm {}k", cloud->size() / 1000), cloud,
                     0.02f);
    }
}

void add_cases(const Context& ctx, std::vector<Case>& cases) {
    add_basic_cases(ctx, cases);
    add_mls_cases(ctx, cases);
}

}  // namespace

static Registrar reg("filters", add_cases);

}  // namespace pointkit::bench
