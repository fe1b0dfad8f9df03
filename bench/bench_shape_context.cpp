// SPDX-License-Identifier: BSD-3-Clause
// Shape-context style descriptors on the milk model (13.7k points, normals 10 mm computed once
// and given to both), every 10th point a key point, the whole model the search surface, search
// tree built inside the timed region for both (PCL's estimators build theirs). PCL's 3DSC, USC and
// spin images have no OpenMP variant, so their times do not change with --threads.

#include <cmath>
#include <memory>

#include <fmt/core.h>
#include <pcl/features/3dsc.h>
#include <pcl/features/spin_image.h>
#include <pcl/features/usc.h>
#include <pcl/search/kdtree.h>

#include "bench_common.hpp"
#include "pointkit/features/normals.hpp"
#include "pointkit/features/shape_context.hpp"
#include "pointkit/features/spin_image.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit::bench {

namespace {

constexpr const char* kMilk = "pcl-test/milk.pcd";
constexpr float kRadius = 0.02f;
constexpr int kKeyPointStride = 10;

struct Inputs {
    std::shared_ptr<PointCloud> cloud;
    std::shared_ptr<Indices> keys;
    pcl::PointCloud<pcl::PointXYZ>::Ptr xyz;
    pcl::PointCloud<pcl::Normal>::Ptr normals;
    pcl::IndicesPtr pcl_keys;
};

Inputs prepare(const Context& ctx) {
    Inputs in;
    in.cloud = std::make_shared<PointCloud>(
        with_normals(read_point_cloud(ctx.data(kMilk)), {.radius = 0.01f}));
    const PointCloud& c = *in.cloud;
    in.keys = std::make_shared<Indices>();
    for (std::size_t i = 0; i < c.size(); i += kKeyPointStride)
        in.keys->push_back(static_cast<int>(i));
    in.pcl_keys = std::make_shared<pcl::Indices>(in.keys->begin(), in.keys->end());
    in.xyz = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    in.normals = std::make_shared<pcl::PointCloud<pcl::Normal>>();
    in.xyz->resize(c.size());
    in.normals->resize(c.size());
    for (std::size_t i = 0; i < c.size(); ++i) {
        (*in.xyz)[i].x = c.positions[i].x();
        (*in.xyz)[i].y = c.positions[i].y();
        (*in.xyz)[i].z = c.positions[i].z();
        (*in.normals)[i].normal_x = c.normals[i].x();
        (*in.normals)[i].normal_y = c.normals[i].y();
        (*in.normals)[i].normal_z = c.normals[i].z();
    }
    return in;
}

std::string dataset(const Inputs& in) {
    return fmt::format("milk model {}k, {} key points", in.cloud->size() / 1000, in.keys->size());
}

template <typename Signature>
std::function<std::string()> pcl_check(std::shared_ptr<pcl::PointCloud<Signature>> out) {
    return [=] {
        std::size_t nan = 0;
        for (const auto& s : *out) nan += std::isfinite(s.descriptor[0]) ? 0 : 1;
        return fmt::format("{} rows, {} NaN", out->size(), nan);
    };
}

std::function<std::string()> pointkit_check(std::shared_ptr<DescriptorResult> out) {
    return
        [=] { return fmt::format("{} rows, {} invalid", out->descriptors.rows(), out->invalid); };
}

void add_3dsc(const Inputs& in, int threads, std::vector<Case>& cases) {
    auto out = std::make_shared<DescriptorResult>();
    auto ref = std::make_shared<pcl::PointCloud<pcl::ShapeContext1980>>();
    Impl pk{{},
            [=] {
                *out = {};
                const KdTree tree(*in.cloud);
                *out = compute_3dsc(*in.cloud, tree,
                                    {.radius = kRadius,
                                     .min_radius = kRadius / 10.0f,
                                     .point_density_radius = kRadius / 5.0f,
                                     .threads = threads},
                                    *in.keys);
            },
            pointkit_check(out)};
    Impl pcl{
        {},
        [=] {
            pcl::ShapeContext3DEstimation<pcl::PointXYZ, pcl::Normal, pcl::ShapeContext1980> est;
            est.setInputCloud(in.xyz);
            est.setInputNormals(in.normals);
            est.setIndices(in.pcl_keys);
            est.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
            est.setRadiusSearch(kRadius);
            est.setMinimalRadius(kRadius / 10.0f);
            est.setPointDensityRadius(kRadius / 5.0f);
            est.compute(*ref);
        },
        pcl_check(ref)};
    cases.push_back(
        Case{fmt::format("3DSC r={} m (incl. tree)", kRadius), dataset(in), pk, pcl, {}});
}

void add_usc(const Inputs& in, int threads, std::vector<Case>& cases) {
    auto out = std::make_shared<DescriptorResult>();
    auto ref = std::make_shared<pcl::PointCloud<pcl::UniqueShapeContext1960>>();
    Impl pk{{},
            [=] {
                *out = {};
                const KdTree tree(*in.cloud);
                *out = compute_usc(*in.cloud, tree,
                                   {.radius = kRadius,
                                    .min_radius = kRadius / 10.0f,
                                    .point_density_radius = kRadius / 5.0f,
                                    .lrf_radius = kRadius,
                                    .threads = threads},
                                   *in.keys);
            },
            pointkit_check(out)};
    Impl pcl{
        {},
        [=] {
            pcl::UniqueShapeContext<pcl::PointXYZ, pcl::UniqueShapeContext1960, pcl::ReferenceFrame>
                est;
            est.setInputCloud(in.xyz);
            est.setIndices(in.pcl_keys);
            est.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
            est.setRadiusSearch(kRadius);
            est.setMinimalRadius(kRadius / 10.0f);
            est.setPointDensityRadius(kRadius / 5.0f);
            est.setLocalRadius(kRadius);
            est.compute(*ref);
        },
        pcl_check(ref)};
    cases.push_back(
        Case{fmt::format("USC r={} m (incl. tree, LRF)", kRadius), dataset(in), pk, pcl, {}});
}

void add_spin_image(const Inputs& in, int threads, std::vector<Case>& cases) {
    auto out = std::make_shared<DescriptorResult>();
    auto ref = std::make_shared<pcl::PointCloud<pcl::Histogram<153>>>();
    Impl pk{{},
            [=] {
                *out = {};
                const KdTree tree(*in.cloud);
                *out = compute_spin_image(*in.cloud, tree, {.radius = kRadius, .threads = threads},
                                          *in.keys);
            },
            pointkit_check(out)};
    Impl pcl{{},
             [=] {
                 pcl::SpinImageEstimation<pcl::PointXYZ, pcl::Normal, pcl::Histogram<153>> est(
                     8, 0.0, 0);
                 est.setInputCloud(in.xyz);
                 est.setInputNormals(in.normals);
                 est.setIndices(in.pcl_keys);
                 est.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
                 est.setRadiusSearch(kRadius);
                 est.compute(*ref);
             },
             [=] {
                 std::size_t nan = 0;
                 for (const auto& s : *ref) nan += std::isfinite(s.histogram[0]) ? 0 : 1;
                 return fmt::format("{} rows, {} NaN", ref->size(), nan);
             }};
    cases.push_back(
        Case{fmt::format("spin image r={} m (incl. tree)", kRadius), dataset(in), pk, pcl, {}});
}

void add_cases(const Context& ctx, std::vector<Case>& cases) {
    if (!ctx.has_data(kMilk)) return;
    pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
    const Inputs in = prepare(ctx);
    add_3dsc(in, ctx.threads, cases);
    add_usc(in, ctx.threads, cases);
    add_spin_image(in, ctx.threads, cases);
}

const Registrar kRegistrar("shape-context", add_cases);

}  // namespace

}  // namespace pointkit::bench
