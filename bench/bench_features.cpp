// SPDX-License-Identifier: BSD-3-Clause
// Local descriptor rows: FPFH on the milk scene down-sampled at 5 mm (issue 4's setting: normals
// 25 mm, FPFH 30 mm), every point a key point, search tree built inside the timed region for all
// three (PCL's FPFHEstimationOMP and Open3D's ComputeFPFHFeature build theirs internally), each
// filling a fresh output.
// Groups: `features` (FPFH side by side, PFH), `fpfh-memory-pointkit` / `-pcl` / `-open3d` (one
// implementation each, so that `/usr/bin/time -v` gives each one's peak memory).

#include <cmath>
#include <memory>

#include <fmt/core.h>
#include <open3d/pipelines/registration/Feature.h>
#include <pcl/features/fpfh_omp.h>
#include <pcl/features/pfh.h>

#include "bench_common.hpp"
#include "oracle_convert.hpp"
#include "pointkit/features/fpfh.hpp"
#include "pointkit/features/normals.hpp"
#include "pointkit/features/pfh.hpp"
#include "pointkit/filters/voxel_grid.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit::bench {

namespace {

constexpr const char* kMilkScene =
    "pcl-tutorials/correspondence_grouping/milk_cartoon_all_small_clorox.pcd";

struct Inputs {
    std::shared_ptr<PointCloud> cloud;
    pcl::PointCloud<pcl::PointXYZ>::Ptr xyz;
    pcl::PointCloud<pcl::Normal>::Ptr normals;
    std::shared_ptr<open3d::geometry::PointCloud> o3;  // built only when Open3D runs
};

Inputs prepare(const Context& ctx, bool with_open3d) {
    const PointCloud scene = read_point_cloud(ctx.data(kMilkScene));
    Inputs in;
    in.cloud = std::make_shared<PointCloud>(
        voxel_grid(scene, {.leaf_size = Eigen::Vector3f::Constant(0.005f)}));
    // Normals once, shared by all three so they describe the same surface.
    *in.cloud = with_normals(*in.cloud, {.radius = 0.025f});
    const PointCloud& cloud = *in.cloud;
    in.xyz = to_pcl_xyz(cloud);
    in.normals = std::make_shared<pcl::PointCloud<pcl::Normal>>();
    in.normals->resize(cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i) {
        (*in.normals)[i].normal_x = cloud.normals[i].x();
        (*in.normals)[i].normal_y = cloud.normals[i].y();
        (*in.normals)[i].normal_z = cloud.normals[i].z();
        (*in.normals)[i].curvature = cloud.curvatures[i];
    }
    if (!with_open3d) return in;
    // Open3D gets the points with a finite normal (it has no invalid rows).
    in.o3 = std::make_shared<open3d::geometry::PointCloud>();
    for (std::size_t i = 0; i < cloud.size(); ++i) {
        if (!is_finite(cloud.normals[i])) continue;
        in.o3->points_.push_back(cloud.positions[i].cast<double>());
        in.o3->normals_.push_back(cloud.normals[i].cast<double>());
    }
    return in;
}

constexpr float kRadius = 0.03f;

std::string dataset(const Inputs& in) {
    return fmt::format("milk scene 5 mm {}k", in.cloud->size() / 1000);
}

Impl fpfh_pointkit(const Inputs& in, int threads) {
    auto cloud = in.cloud;
    auto out = std::make_shared<DescriptorResult>();
    return Impl{
        {},
        [=] {
            *out = {};  // free the previous result first (PCL reuses its output)
            const KdTree tree(*cloud);
            *out = compute_fpfh(*cloud, tree, {.radius = kRadius, .threads = threads});
        },
        [=] { return fmt::format("{} rows, {} invalid", out->descriptors.rows(), out->invalid); }};
}

Impl fpfh_pcl(const Inputs& in, int threads) {
    auto xyz = in.xyz;
    auto normals = in.normals;
    auto out = std::make_shared<pcl::PointCloud<pcl::FPFHSignature33>>();
    return Impl{{},
                [=] {
                    *out = {};  // a fresh output, as pointkit's
                    pcl::FPFHEstimationOMP<pcl::PointXYZ, pcl::Normal, pcl::FPFHSignature33> fe(
                        static_cast<unsigned>(threads));
                    fe.setInputCloud(xyz);
                    fe.setInputNormals(normals);
                    fe.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
                    fe.setRadiusSearch(kRadius);
                    fe.compute(*out);
                },
                [=] { return fmt::format("{} rows", out->size()); }};
}

Impl fpfh_open3d(const Inputs& in) {
    auto o3 = in.o3;
    auto out = std::make_shared<std::shared_ptr<open3d::pipelines::registration::Feature>>();
    return Impl{{},
                [=] {
                    out->reset();
                    *out = open3d::pipelines::registration::ComputeFPFHFeature(
                        *o3, open3d::geometry::KDTreeSearchParamRadius(kRadius));
                },
                [=] { return fmt::format("{} rows", (*out)->Num()); }};
}

void add_cases(const Context& ctx, std::vector<Case>& cases) {
    if (!ctx.has_data(kMilkScene)) return;
    const Inputs in = prepare(ctx, true);
    const int threads = ctx.threads;
    const auto& cloud = in.cloud;
    const auto& pcl_xyz = in.xyz;
    const auto& pcl_normals = in.normals;
    cases.push_back(Case{fmt::format("FPFH r={} m (incl. tree)", kRadius), dataset(in),
                         fpfh_pointkit(in, threads), fpfh_pcl(in, threads), fpfh_open3d(in)});

    // PFH (all pairs of each neighbourhood, O(k^2)): a smaller radius on the same cloud. PCL's
    // PFHEstimation is single-threaded: compare the --threads 1 run for equal resources.
    constexpr float kPfhRadius = 0.015f;
    Case p{fmt::format("PFH r={} m (incl. tree)", kPfhRadius),
           fmt::format("milk scene 5 mm {}k", cloud->size() / 1000),
           {},
           {},
           {}};
    auto pk_pfh = std::make_shared<DescriptorResult>();
    auto pcl_pfh = std::make_shared<pcl::PointCloud<pcl::PFHSignature125>>();
    p.pointkit = Impl{
        {},
        [=] {
            const KdTree tree(*cloud);
            *pk_pfh = compute_pfh(*cloud, tree, {.radius = kPfhRadius, .threads = threads});
        },
        [=] {
            return fmt::format("{} rows, {} invalid", pk_pfh->descriptors.rows(), pk_pfh->invalid);
        }};
    p.pcl = Impl{{},
                 [=] {
                     pcl::PFHEstimation<pcl::PointXYZ, pcl::Normal, pcl::PFHSignature125> pe;
                     pe.setInputCloud(pcl_xyz);
                     pe.setInputNormals(pcl_normals);
                     pe.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
                     pe.setRadiusSearch(kPfhRadius);
                     pe.compute(*pcl_pfh);
                 },
                 [=] { return fmt::format("{} rows", pcl_pfh->size()); }};
    cases.push_back(std::move(p));
}

// Peak memory, one implementation per process (`/usr/bin/time -v pointkit_bench --filter
// fpfh-memory-<library> --repeat 1`): the same input preparation (Open3D's copy only for Open3D).
void add_memory(const Context& ctx, std::vector<Case>& cases, int library) {
    if (!ctx.has_data(kMilkScene)) return;
    const Inputs in = prepare(ctx, library == 2);
    Case c{"FPFH memory", dataset(in), {}, {}, {}};
    if (library == 0) c.pointkit = with_peak_memory(fpfh_pointkit(in, ctx.threads));
    if (library == 1) c.pcl = with_peak_memory(fpfh_pcl(in, ctx.threads));
    if (library == 2) c.open3d = with_peak_memory(fpfh_open3d(in));
    cases.push_back(std::move(c));
}

const Registrar kRegistrar("features", add_cases);
const Registrar kMemoryPointkit("fpfh-memory-pointkit",
                                [](const Context& ctx, std::vector<Case>& cases) {
                                    add_memory(ctx, cases, 0);
                                });
const Registrar kMemoryPcl("fpfh-memory-pcl", [](const Context& ctx, std::vector<Case>& cases) {
    add_memory(ctx, cases, 1);
});
const Registrar kMemoryOpen3d("fpfh-memory-open3d",
                              [](const Context& ctx, std::vector<Case>& cases) {
                                  add_memory(ctx, cases, 2);
                              });

}  // namespace

}  // namespace pointkit::bench
