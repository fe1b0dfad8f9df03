// SPDX-License-Identifier: BSD-3-Clause
// SHOT rows: the milk scene down-sampled at 5 mm (issue 4's setting: normals 25 mm, SHOT 30 mm),
// every point a key point, search tree built inside the timed region for both (PCL's
// SHOTEstimationOMP builds its own and computes its LRFs internally, as pointkit's compute_shot).
// Both free their previous result and fill a fresh output (95 MB for SHOT) in the timed region,
// as a single call does.
// Groups: `shot` (pointkit and PCL side by side), `shot-memory-pointkit` / `shot-memory-pcl`
// (one implementation each, so that `/usr/bin/time -v` gives each one's peak memory on the same
// input preparation).

#include <cmath>
#include <memory>

#include <fmt/core.h>
#include <pcl/features/shot_omp.h>

#include "bench_common.hpp"
#include "pointkit/features/normals.hpp"
#include "pointkit/features/shot.hpp"
#include "pointkit/filters/voxel_grid.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit::bench {

namespace {

constexpr const char* kMilkScene =
    "pcl-tutorials/correspondence_grouping/milk_cartoon_all_small_clorox.pcd";
constexpr float kRadius = 0.03f;

struct Inputs {
    std::shared_ptr<PointCloud> cloud;
    pcl::PointCloud<pcl::PointXYZRGBA>::Ptr xyz;
    pcl::PointCloud<pcl::Normal>::Ptr normals;
};

Inputs prepare(const Context& ctx) {
    const PointCloud scene = read_point_cloud(ctx.data(kMilkScene));
    Inputs in;
    in.cloud = std::make_shared<PointCloud>(
        voxel_grid(scene, {.leaf_size = Eigen::Vector3f::Constant(0.005f)}));
    *in.cloud = with_normals(*in.cloud, {.radius = 0.025f});
    const PointCloud& c = *in.cloud;
    in.xyz = std::make_shared<pcl::PointCloud<pcl::PointXYZRGBA>>();
    in.normals = std::make_shared<pcl::PointCloud<pcl::Normal>>();
    in.xyz->resize(c.size());
    in.normals->resize(c.size());
    for (std::size_t i = 0; i < c.size(); ++i) {
        auto& p = (*in.xyz)[i];
        p.x = c.positions[i].x();
        p.y = c.positions[i].y();
        p.z = c.positions[i].z();
        if (c.has_colors()) {
            p.r = c.colors[i].r;
            p.g = c.colors[i].g;
            p.b = c.colors[i].b;
            p.a = c.colors[i].a;
        }
        (*in.normals)[i].normal_x = c.normals[i].x();
        (*in.normals)[i].normal_y = c.normals[i].y();
        (*in.normals)[i].normal_z = c.normals[i].z();
        (*in.normals)[i].curvature = c.curvatures[i];
    }
    return in;
}

template <bool kColor>
Impl pointkit_impl(const Inputs& in, int threads) {
    auto out = std::make_shared<DescriptorResult>();
    auto cloud = in.cloud;
    return Impl{
        {},
        [=] {
            *out = {};  // free the previous result first (PCL reuses its output)
            const KdTree tree(*cloud);
            const ShotParams p{.radius = kRadius, .threads = threads};
            *out = kColor ? compute_shot_color(*cloud, tree, p) : compute_shot(*cloud, tree, p);
        },
        [=] { return fmt::format("{} rows, {} invalid", out->descriptors.rows(), out->invalid); }};
}

template <bool kColor>
Impl pcl_impl(const Inputs& in, int threads) {
    using Out = std::conditional_t<kColor, pcl::SHOT1344, pcl::SHOT352>;
    auto out = std::make_shared<pcl::PointCloud<Out>>();
    auto xyz = in.xyz;
    auto normals = in.normals;
    return Impl{
        {},
        [=] {
            *out = {};  // a fresh output, as pointkit's (a reused one skips its page faults)
            std::conditional_t<kColor,
                               pcl::SHOTColorEstimationOMP<pcl::PointXYZRGBA, pcl::Normal, Out>,
                               pcl::SHOTEstimationOMP<pcl::PointXYZRGBA, pcl::Normal, Out>>
                est(static_cast<unsigned>(threads));
            est.setInputCloud(xyz);
            est.setInputNormals(normals);
            est.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZRGBA>>());
            est.setRadiusSearch(kRadius);
            est.compute(*out);
        },
        [=] {
            std::size_t nan = 0;
            for (const auto& s : *out) nan += std::isfinite(s.descriptor[0]) ? 0 : 1;
            return fmt::format("{} rows, {} NaN", out->size(), nan);
        }};
}

std::string dataset(const Inputs& in) {
    return fmt::format("milk scene 5 mm {}k", in.cloud->size() / 1000);
}

void add_cases(const Context& ctx, std::vector<Case>& cases) {
    if (!ctx.has_data(kMilkScene)) return;
    // PCL prints a warning per invalid point; keep the table readable.
    pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
    const Inputs in = prepare(ctx);
    cases.push_back(Case{fmt::format("SHOT r={} m (incl. tree)", kRadius),
                         dataset(in),
                         pointkit_impl<false>(in, ctx.threads),
                         pcl_impl<false>(in, ctx.threads),
                         {}});
    cases.push_back(Case{fmt::format("SHOT colour r={} m (incl. tree)", kRadius),
                         dataset(in),
                         pointkit_impl<true>(in, ctx.threads),
                         pcl_impl<true>(in, ctx.threads),
                         {}});
}

void add_memory_pointkit(const Context& ctx, std::vector<Case>& cases) {
    if (!ctx.has_data(kMilkScene)) return;
    const Inputs in = prepare(ctx);
    cases.push_back(Case{"SHOT memory (pointkit only)",
                         dataset(in),
                         with_peak_memory(pointkit_impl<false>(in, ctx.threads)),
                         {},
                         {}});
}

void add_memory_pcl(const Context& ctx, std::vector<Case>& cases) {
    if (!ctx.has_data(kMilkScene)) return;
    pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
    const Inputs in = prepare(ctx);
    cases.push_back(Case{"SHOT memory (PCL only)",
                         dataset(in),
                         {},
                         with_peak_memory(pcl_impl<false>(in, ctx.threads)),
                         {}});
}

const Registrar kRegistrar("shot", add_cases);
const Registrar kMemoryPointkit("shot-memory-pointkit", add_memory_pointkit);
const Registrar kMemoryPcl("shot-memory-pcl", add_memory_pcl);

}  // namespace

}  // namespace pointkit::bench
