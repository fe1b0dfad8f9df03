// SPDX-License-Identifier: BSD-3-Clause
// Global descriptor rows (issue 8): one descriptor of a whole cluster, pointkit against PCL on
// the same cluster, normals and thread count. Inputs: the milk model (pcl-test/milk.pcd, normals
// r = 10 mm) and the mug of table_scene_mug_stereo_textured.pcd (tabletop segmentation, normals
// r = 10 mm). Open3D has none of these descriptors.

#include <memory>
#include <string>
#include <vector>

#include <fmt/core.h>
#include <pcl/features/vfh.h>
#include <pcl/search/kdtree.h>

#include "bench_common.hpp"
#include "oracle_convert.hpp"
#include "pointkit/features/normals.hpp"
#include "pointkit/features/vfh.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/segmentation/tabletop.hpp"

namespace pointkit::bench {

namespace {

constexpr const char* kMilk = "pcl-test/milk.pcd";
constexpr const char* kMug = "pcl-test/table_scene_mug_stereo_textured.pcd";

/// One cluster with normals, in both libraries' types (points without a normal dropped).
struct Input {
    std::string label;
    std::shared_ptr<PointCloud> cloud = std::make_shared<PointCloud>();
    pcl::PointCloud<pcl::PointXYZ>::Ptr xyz;
    pcl::PointCloud<pcl::Normal>::Ptr normals = std::make_shared<pcl::PointCloud<pcl::Normal>>();
};

Input make_input(std::string label, const PointCloud& raw) {
    const PointCloud with = with_normals(raw, {.radius = 0.01f});
    Input in;
    in.label = std::move(label);
    for (std::size_t i = 0; i < with.size(); ++i) {
        if (!is_finite(with.positions[i]) || !is_finite(with.normals[i])) continue;
        in.cloud->positions.push_back(with.positions[i]);
        in.cloud->normals.push_back(with.normals[i]);
        in.cloud->curvatures.push_back(with.curvatures[i]);
    }
    in.cloud->width = static_cast<uint32_t>(in.cloud->size());
    in.xyz = to_pcl_xyz(*in.cloud);
    in.normals->resize(in.cloud->size());
    for (std::size_t i = 0; i < in.cloud->size(); ++i) {
        (*in.normals)[i].normal_x = in.cloud->normals[i].x();
        (*in.normals)[i].normal_y = in.cloud->normals[i].y();
        (*in.normals)[i].normal_z = in.cloud->normals[i].z();
        (*in.normals)[i].curvature = in.cloud->curvatures[i];
    }
    return in;
}

std::vector<Input> load_inputs(const Context& ctx) {
    std::vector<Input> out;
    if (ctx.has_data(kMilk))
        out.push_back(make_input("milk model", read_point_cloud(ctx.data(kMilk))));
    if (ctx.has_data(kMug)) {
        const PointCloud scene = read_point_cloud(ctx.data(kMug));
        const TabletopResult t = segment_tabletop(scene);
        if (!t.clusters.empty())
            out.push_back(make_input("mug cluster", select(scene, t.clusters[0])));
    }
    return out;
}

std::string dataset(const Input& in) { return fmt::format("{} {}", in.label, in.cloud->size()); }

void add_vfh(const Input& in, std::vector<Case>& cases) {
    Case c{"VFH (308)", dataset(in), {}, {}, {}};
    auto pk_out = std::make_shared<DescriptorResult>();
    auto pcl_out = std::make_shared<pcl::PointCloud<pcl::VFHSignature308>>();
    auto cloud = in.cloud;
    c.pointkit = Impl{{},
                      [=] { *pk_out = compute_vfh(*cloud); },
                      [=] {
                          return fmt::format("bin 180..307 sum {:.1f}", [&] {
                              double s = 0;
                              for (int b = 180; b < kVfhSize; ++b)
                                  s += pk_out->descriptors.row(0)[static_cast<std::size_t>(b)];
                              return s;
                          }());
                      }};
    auto xyz = in.xyz;
    auto normals = in.normals;
    c.pcl = Impl{{},
                 [=] {
                     pcl::VFHEstimation<pcl::PointXYZ, pcl::Normal, pcl::VFHSignature308> vfh;
                     vfh.setInputCloud(xyz);
                     vfh.setInputNormals(normals);
                     vfh.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
                     vfh.compute(*pcl_out);
                 },
                 [=] { return fmt::format("{} rows", pcl_out->size()); }};
    cases.push_back(std::move(c));
}

void add_cases(const Context& ctx, std::vector<Case>& cases) {
    for (const Input& in : load_inputs(ctx)) {
        add_vfh(in, cases);
    }
}

const Registrar kRegistrar("global", add_cases);

}  // namespace

}  // namespace pointkit::bench
