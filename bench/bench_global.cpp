// SPDX-License-Identifier: BSD-3-Clause
// Global descriptor rows (issue 8): one descriptor of a whole cluster, pointkit against PCL on
// the same cluster, normals and thread count. Inputs: the milk model (pcl-test/milk.pcd, normals
// r = 10 mm) and the mug of table_scene_mug_stereo_textured.pcd (tabletop segmentation, normals
// r = 10 mm). Open3D has none of these descriptors.

#include <algorithm>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <fmt/core.h>
#undef kiss_fft_scalar  // VTK defines it as double; PCL's kiss_fft is float
#include <pcl/common/centroid.h>
#include <pcl/features/crh.h>
#include <pcl/features/cvfh.h>
#include <pcl/features/esf.h>
#include <pcl/features/gfpfh.h>
#include <pcl/features/grsd.h>
#include <pcl/features/our_cvfh.h>
#include <pcl/features/pfh.h>
#include <pcl/features/rsd.h>
#include <pcl/features/vfh.h>
#include <pcl/search/kdtree.h>
#include <pcl/features/impl/gfpfh.hpp>

#include "bench_common.hpp"
#include "oracle_convert.hpp"
#include "pointkit/features/crh.hpp"
#include "pointkit/features/cvfh.hpp"
#include "pointkit/features/esf.hpp"
#include "pointkit/features/gfpfh.hpp"
#include "pointkit/features/global_pfh.hpp"
#include "pointkit/features/grsd.hpp"
#include "pointkit/features/normals.hpp"
#include "pointkit/features/rsd.hpp"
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

using Xyz = pcl::PointXYZ;
using Nrm = pcl::Normal;
template <typename T>
using PclPtr = std::shared_ptr<pcl::PointCloud<T>>;

/// A case whose pointkit and PCL bodies are given; the check prints the row count.
void add_case(std::vector<Case>& cases, std::string name, const Input& in,
              std::function<std::size_t()> pk, std::function<std::size_t()> pcl) {
    Case c{std::move(name), dataset(in), {}, {}, {}};
    auto pk_rows = std::make_shared<std::size_t>(0);
    auto pcl_rows = std::make_shared<std::size_t>(0);
    c.pointkit =
        Impl{{}, [=] { *pk_rows = pk(); }, [=] { return fmt::format("{} rows", *pk_rows); }};
    c.pcl = Impl{{}, [=] { *pcl_rows = pcl(); }, [=] { return fmt::format("{} rows", *pcl_rows); }};
    cases.push_back(std::move(c));
}

void add_cases(const Context& ctx, std::vector<Case>& cases) {
    const int threads = ctx.threads;
    for (const Input& in : load_inputs(ctx)) {
        add_vfh(in, cases);
        auto cloud = in.cloud;
        auto xyz = in.xyz;
        auto normals = in.normals;
        Eigen::Vector4f c4;
        pcl::compute3DCentroid(*xyz, c4);
        const Eigen::Vector3f c3 = c4.head<3>();
        add_case(
            cases, "CRH (90)", in, [=] { return compute_crh(*cloud, c3).descriptors.rows(); },
            [=] {
                pcl::CRHEstimation<Xyz, Nrm, pcl::Histogram<90>> crh;
                crh.setInputCloud(xyz);
                crh.setInputNormals(normals);
                crh.setSearchMethod(std::make_shared<pcl::search::KdTree<Xyz>>());
                Eigen::Vector4f c = c4;
                crh.setCentroid(c);
                pcl::PointCloud<pcl::Histogram<90>> out;
                crh.compute(out);
                return out.size();
            });
        add_case(
            cases, "CVFH", in,
            [=] { return compute_cvfh(*cloud, {.threads = threads}).descriptors.rows(); },
            [=] {
                pcl::CVFHEstimation<Xyz, Nrm, pcl::VFHSignature308> cvfh;
                cvfh.setInputCloud(xyz);
                cvfh.setInputNormals(normals);
                cvfh.setSearchMethod(std::make_shared<pcl::search::KdTree<Xyz>>());
                pcl::PointCloud<pcl::VFHSignature308> out;
                cvfh.compute(out);
                return out.size();
            });
        add_case(
            cases, "OUR-CVFH", in,
            [=] {
                OurCvfhParams p;
                p.cvfh.threads = threads;
                return compute_our_cvfh(*cloud, p).descriptors.rows();
            },
            [=] {
                pcl::OURCVFHEstimation<Xyz, Nrm, pcl::VFHSignature308> our;
                our.setInputCloud(xyz);
                our.setInputNormals(normals);
                our.setSearchMethod(std::make_shared<pcl::search::KdTree<Xyz>>());
                pcl::PointCloud<pcl::VFHSignature308> out;
                our.compute(out);
                return out.size();
            });
        add_case(
            cases, "RSD r=0.02 (incl. tree)", in,
            [=] {
                const KdTree tree(*cloud);
                return compute_rsd(*cloud, *cloud, tree, {.radius = 0.02f, .threads = threads})
                    .radii.rows();
            },
            [=] {
                pcl::RSDEstimation<Xyz, Nrm, pcl::PrincipalRadiiRSD> rsd;
                rsd.setInputCloud(xyz);
                rsd.setInputNormals(normals);
                rsd.setSearchMethod(std::make_shared<pcl::search::KdTree<Xyz>>());
                rsd.setRadiusSearch(0.02);
                pcl::PointCloud<pcl::PrincipalRadiiRSD> out;
                rsd.compute(out);
                return out.size();
            });
        add_case(
            cases, "GRSD w=0.01", in,
            [=] {
                // No k-d tree: GRSD gathers its neighbours from its voxel grid.
                return compute_grsd(*cloud, {.width = 0.01f, .threads = threads})
                    .descriptors.rows();
            },
            [=] {
                pcl::GRSDEstimation<Xyz, Nrm, pcl::GRSDSignature21> grsd;
                grsd.setInputCloud(xyz);
                grsd.setInputNormals(normals);
                grsd.setSearchMethod(std::make_shared<pcl::search::KdTree<Xyz>>());
                grsd.setRadiusSearch(0.01);
                pcl::PointCloud<pcl::GRSDSignature21> out;
                grsd.compute(out);
                return out.size();
            });
        // Global PFH is quadratic: every k-th point, about 2000.
        auto idx = std::make_shared<pcl::Indices>();
        const int step = std::max<int>(1, static_cast<int>(cloud->size() / 2000));
        for (int i = 0; i < static_cast<int>(cloud->size()); i += step) idx->push_back(i);
        add_case(
            cases, fmt::format("global PFH ({} points)", idx->size()), in,
            [=] {
                return compute_global_pfh(*cloud, {.threads = threads}, *idx).descriptors.rows();
            },
            [=] {
                pcl::PFHEstimation<Xyz, Nrm, pcl::PFHSignature125> pfh;
                Eigen::VectorXf h(125);
                pfh.computePointPFHSignature(*xyz, *normals, *idx, 5, h);
                return std::size_t{1};
            });
        add_case(
            cases, "ESF (640)", in,
            [=] { return compute_esf(*cloud, {.threads = threads}).descriptors.rows(); },
            [=] {
                pcl::ESFEstimation<Xyz, pcl::ESFSignature640> esf;
                esf.setInputCloud(xyz);
                esf.setSearchMethod(std::make_shared<pcl::search::KdTree<Xyz>>());
                pcl::PointCloud<pcl::ESFSignature640> out;
                esf.compute(out);
                return out.size();
            });
        // GFPFH on RSD surface-type labels (computed once, the same for both).
        const KdTree label_tree(*cloud);
        auto labels = std::make_shared<std::vector<uint32_t>>(
            rsd_surface_labels(*cloud, label_tree, 0.01f, threads));
        auto xyzl = std::make_shared<pcl::PointCloud<pcl::PointXYZL>>();
        for (std::size_t i = 0; i < cloud->size(); ++i) {
            pcl::PointXYZL p;
            p.x = (*xyz)[i].x;
            p.y = (*xyz)[i].y;
            p.z = (*xyz)[i].z;
            p.label = (*labels)[i];
            xyzl->push_back(p);
        }
        add_case(
            cases, "GFPFH leaf 0.01 (RSD labels)", in,
            [=] { return compute_gfpfh(*cloud, *labels, {.threads = threads}).descriptors.rows(); },
            [=] {
                pcl::GFPFHEstimation<Xyz, pcl::PointXYZL, pcl::GFPFHSignature16> gfpfh;
                gfpfh.setInputCloud(xyz);
                gfpfh.setInputLabels(xyzl);
                gfpfh.setOctreeLeafSize(0.01);
                gfpfh.setNumberOfClasses(16);
                pcl::PointCloud<pcl::GFPFHSignature16> out;
                gfpfh.compute(out);
                return out.size();
            });
    }
}

const Registrar kRegistrar("global", add_cases);

}  // namespace

}  // namespace pointkit::bench
