// SPDX-License-Identifier: BSD-3-Clause
// Intensity gradients and RIFT on the coloured milk model (13.7k points, normals 10 mm computed
// once and given to both; PCL's input is PointXYZI from its RGB -> intensity conversion): the
// gradient at every point (radius 10 mm), then RIFT (radius 20 mm) at every 10th point from those
// gradients, the whole model the search surface. Search trees are built inside the timed region
// for both. PCL's IntensityGradientEstimation uses OpenMP (setNumberOfThreads); its
// RIFTEstimation has no OpenMP variant, so its RIFT time does not change with --threads.

#include <cmath>
#include <memory>

#include <fmt/core.h>
#include <pcl/features/intensity_gradient.h>
#include <pcl/features/rift.h>
#include <pcl/search/kdtree.h>

#include "../tests/support/rift_input.hpp"
#include "bench_common.hpp"
#include "pointkit/features/intensity_gradient.hpp"
#include "pointkit/features/rift.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit::bench {

namespace {

constexpr const char* kMilk = "pcl-test/milk_color.pcd";
constexpr float kGradientRadius = 0.01f;
constexpr float kRiftRadius = 0.02f;
constexpr int kKeyPointStride = 10;

using PclGradients = pcl::PointCloud<pcl::IntensityGradient>;
using PclRift = pcl::PointCloud<pcl::Histogram<32>>;

struct Inputs {
    std::shared_ptr<testing::RiftInput> in;
    std::shared_ptr<IntensityGradientResult> gradients;  ///< pointkit's, input of its RIFT case
    std::shared_ptr<PclGradients> pcl_gradients;         ///< PCL's, input of its RIFT case
};

std::string dataset(const Inputs& in) {
    return fmt::format("milk colour model {}k, {} key points", in.in->cloud.size() / 1000,
                       in.in->keys.size());
}

void pcl_gradient(const testing::RiftInput& in, int threads, PclGradients& out) {
    pcl::IntensityGradientEstimation<pcl::PointXYZI, pcl::Normal, pcl::IntensityGradient> est;
    est.setInputCloud(in.xyzi);
    est.setInputNormals(in.normals);
    est.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZI>>());
    est.setRadiusSearch(kGradientRadius);
    est.setNumberOfThreads(static_cast<unsigned>(threads));
    est.compute(out);
}

void add_gradient(const Inputs& in, int threads, std::vector<Case>& cases) {
    auto out = std::make_shared<IntensityGradientResult>();
    auto ref = std::make_shared<PclGradients>();
    Impl pk{{},
            [=] {
                *out = {};
                const KdTree tree(in.in->cloud);
                *out = compute_intensity_gradient(in.in->cloud, tree,
                                                  {.radius = kGradientRadius, .threads = threads});
            },
            [=] { return fmt::format("{} rows, {} NaN", out->gradients.size(), out->invalid); }};
    Impl pcl{{},
             [=] {
                 ref->clear();
                 pcl_gradient(*in.in, threads, *ref);
             },
             [=] {
                 std::size_t nan = 0;
                 for (const auto& g : *ref) nan += std::isfinite(g.gradient[0]) ? 0 : 1;
                 return fmt::format("{} rows, {} NaN", ref->size(), nan);
             }};
    cases.push_back(
        Case{fmt::format("intensity gradient r={} m (all points, incl. tree)", kGradientRadius),
             dataset(in),
             pk,
             pcl,
             {}});
}

void add_rift(const Inputs& in, int threads, std::vector<Case>& cases) {
    auto out = std::make_shared<DescriptorResult>();
    auto ref = std::make_shared<PclRift>();
    Impl pk{
        {},
        [=] {
            *out = {};
            const KdTree tree(in.in->cloud);
            *out = compute_rift(in.in->cloud, tree, in.gradients->gradients,
                                {.radius = kRiftRadius, .threads = threads}, in.in->keys);
        },
        [=] { return fmt::format("{} rows, {} invalid", out->descriptors.rows(), out->invalid); }};
    Impl pcl{
        {},
        [=] {
            pcl::RIFTEstimation<pcl::PointXYZI, pcl::IntensityGradient, pcl::Histogram<32>> est;
            est.setInputCloud(in.in->xyzi);
            est.setInputGradient(in.pcl_gradients);
            est.setIndices(std::make_shared<pcl::Indices>(in.in->keys.begin(), in.in->keys.end()));
            est.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZI>>());
            est.setRadiusSearch(kRiftRadius);
            est.setNrDistanceBins(kRiftDistanceBins);
            est.setNrGradientBins(kRiftGradientBins);
            est.compute(*ref);
        },
        [=] {
            std::size_t nan = 0;
            for (const auto& s : *ref) nan += std::isfinite(s.histogram[0]) ? 0 : 1;
            return fmt::format("{} rows, {} NaN", ref->size(), nan);
        }};
    cases.push_back(Case{fmt::format("RIFT r={} m (from gradients, incl. tree)", kRiftRadius),
                         dataset(in),
                         pk,
                         pcl,
                         {}});
}

void add_cases(const Context& ctx, std::vector<Case>& cases) {
    if (!ctx.has_data(kMilk)) return;
    pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
    Inputs in;
    in.in = std::make_shared<testing::RiftInput>(
        testing::make_rift_input(ctx.data(kMilk), 0.01f, kKeyPointStride));
    const KdTree tree(in.in->cloud);
    in.gradients = std::make_shared<IntensityGradientResult>(compute_intensity_gradient(
        in.in->cloud, tree, {.radius = kGradientRadius, .threads = ctx.threads}));
    in.pcl_gradients = std::make_shared<PclGradients>();
    pcl_gradient(*in.in, ctx.threads, *in.pcl_gradients);
    add_gradient(in, ctx.threads, cases);
    add_rift(in, ctx.threads, cases);
}

const Registrar kRegistrar("rift", add_cases);

}  // namespace

}  // namespace pointkit::bench
