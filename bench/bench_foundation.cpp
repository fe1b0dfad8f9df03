// SPDX-License-Identifier: BSD-3-Clause
// Foundation rows: PCD load, k-d tree build, radius search, normals, on the organized milk scene
// (307,200 Kinect points) and a synthetic 1-million-point surface.

#include <cmath>
#include <filesystem>
#include <memory>
#include <random>

#include <fmt/core.h>
#include <open3d/geometry/KDTreeFlann.h>
#include <open3d/io/PointCloudIO.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/io/pcd_io.h>
#include <pcl/kdtree/kdtree_flann.h>

#include "bench_common.hpp"
#include "oracle_convert.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/features/normals.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit::bench {

namespace {

constexpr const char* kMilkScene =
    "pcl-tutorials/correspondence_grouping/milk_cartoon_all_small_clorox.pcd";

/// A deterministic wavy 1 m x 1 m height field sampled at 1 mm with a little noise: 1,000,000
/// points, dense enough that a 5 mm radius holds about 80 neighbours.
PointCloud synthetic_surface() {
    constexpr int kSide = 1000;
    PointCloud c;
    c.positions.reserve(kSide * kSide);
    std::mt19937 rng(42);
    std::normal_distribution<float> noise(0.0f, 0.0002f);
    for (int i = 0; i < kSide; ++i) {
        for (int j = 0; j < kSide; ++j) {
            const float x = static_cast<float>(i) * 0.001f;
            const float y = static_cast<float>(j) * 0.001f;
            const float z = 0.05f * std::sin(6.0f * x) * std::cos(4.0f * y) + noise(rng);
            c.positions.emplace_back(x, y, z);
        }
    }
    c.width = static_cast<uint32_t>(c.positions.size());
    c.height = 1;
    return c;
}

struct Dataset {
    std::string label;
    std::filesystem::path file;  // PCD file all three libraries load
    std::shared_ptr<PointCloud> cloud;
    float radius;  // neighbourhood radius for search and normals [m]
};

std::vector<Dataset> datasets(const Context& ctx) {
    std::vector<Dataset> out;
    if (ctx.has_data(kMilkScene)) {
        auto c = std::make_shared<PointCloud>(read_point_cloud(ctx.data(kMilkScene)));
        out.push_back({"milk scene 307k (organized)", ctx.data(kMilkScene), c, 0.01f});
    }
    auto s = std::make_shared<PointCloud>(synthetic_surface());
    const auto file = std::filesystem::temp_directory_path() / "pointkit_bench_synthetic_1m.pcd";
    write_point_cloud(file, *s, {.pcd_encoding = PcdEncoding::kBinary});
    out.push_back({"synthetic 1M", file, s, 0.005f});
    return out;
}

void add_cases(const Context& ctx, std::vector<Case>& cases) {
    for (const auto& d : datasets(ctx)) {
        const int threads = ctx.threads;
        // --- PCD load -------------------------------------------------------------------
        {
            Case c{"PCD load", d.label, {}, {}, {}};
            auto pk_out = std::make_shared<PointCloud>();
            auto pcl_out = std::make_shared<pcl::PointCloud<pcl::PointXYZRGBA>>();
            auto o3_out = std::make_shared<open3d::geometry::PointCloud>();
            c.pointkit = Impl{{},
                              [=] { *pk_out = read_point_cloud(d.file); },
                              [=] { return fmt::format("{} pts", pk_out->size()); }};
            c.pcl = Impl{{},
                         [=] { pcl::io::loadPCDFile(d.file.string(), *pcl_out); },
                         [=] { return fmt::format("{} pts", pcl_out->size()); }};
            c.open3d = Impl{{},
                            [=] { open3d::io::ReadPointCloud(d.file.string(), *o3_out); },
                            [=] { return fmt::format("{} pts", o3_out->points_.size()); }};
            cases.push_back(std::move(c));
        }
        auto pcl_cloud = to_pcl_xyz(*d.cloud);
        auto o3_cloud = to_open3d(*d.cloud);
        // --- k-d tree build -------------------------------------------------------------
        {
            Case c{"k-d tree build", d.label, {}, {}, {}};
            auto pk_tree = std::make_shared<std::unique_ptr<KdTree>>();
            auto pcl_tree = std::make_shared<pcl::KdTreeFLANN<pcl::PointXYZ>>();
            auto o3_tree = std::make_shared<open3d::geometry::KDTreeFlann>();
            c.pointkit = Impl{{},
                              [=] {
                                  // The index is built by the first query (KdTree is lazy):
                                  // one nearest-neighbour query times the whole build.
                                  *pk_tree = std::make_unique<KdTree>(*d.cloud);
                                  Indices idx;
                                  std::vector<float> d2;
                                  (void)(*pk_tree)->knn(Eigen::Vector3f::Zero(), 1, idx, d2);
                              },
                              [=] { return fmt::format("{} pts", (*pk_tree)->size()); }};
            c.pcl = Impl{{}, [=] { pcl_tree->setInputCloud(pcl_cloud); }, {}};
            c.open3d = Impl{{}, [=] { o3_tree->SetGeometry(*o3_cloud); }, {}};
            cases.push_back(std::move(c));
        }
        // --- radius search from every finite point ---------------------------------------
        {
            Case c{fmt::format("radius search r={} m", d.radius), d.label, {}, {}, {}};
            auto pk_tree = std::make_shared<KdTree>(*d.cloud);
            auto pcl_tree = std::make_shared<pcl::KdTreeFLANN<pcl::PointXYZ>>();
            pcl_tree->setInputCloud(pcl_cloud);
            auto o3_tree = std::make_shared<open3d::geometry::KDTreeFlann>(*o3_cloud);
            auto queries = std::make_shared<std::vector<Eigen::Vector3f>>();
            for (const auto& p : d.cloud->positions)
                if (is_finite(p)) queries->push_back(p);
            const float r = d.radius;
            auto pk_total = std::make_shared<long long>(0);
            auto pcl_total = std::make_shared<long long>(0);
            auto o3_total = std::make_shared<long long>(0);
            // Same work in all three: one sorted radius query per point, neighbours counted and
            // discarded (PCL's and Open3D's loops are OpenMP; pointkit's is parallel_for).
            c.pointkit = Impl{
                {},
                [=] {
                    const auto n = static_cast<int64_t>(queries->size());
                    std::vector<long long> per(static_cast<std::size_t>(n));
                    parallel_for(0, n,
                                 [&](int64_t i) {
                                     thread_local Indices idx;
                                     thread_local std::vector<float> dist;
                                     per[static_cast<std::size_t>(i)] = pk_tree->radius(
                                         (*queries)[static_cast<std::size_t>(i)], r, idx, dist);
                                 },
                                 {.threads = threads, .grain = 256});
                    long long total = 0;
                    for (long long v : per) total += v;
                    *pk_total = total;
                },
                [=] { return fmt::format("{} nbrs", *pk_total); }};
            c.pcl = Impl{{},
                         [=] {
                             long long total = 0;
                             const auto n = static_cast<int>(queries->size());
#pragma omp parallel num_threads(threads) reduction(+ : total)
                             {
                                 pcl::Indices idx;  // reused per thread, as pointkit's
                                 std::vector<float> dist;
#pragma omp for schedule(dynamic, 256)
                                 for (int i = 0; i < n; ++i) {
                                     const auto& q = (*queries)[static_cast<std::size_t>(i)];
                                     total += pcl_tree->radiusSearch(
                                         pcl::PointXYZ(q.x(), q.y(), q.z()), r, idx, dist);
                                 }
                             }
                             *pcl_total = total;
                         },
                         [=] { return fmt::format("{} nbrs", *pcl_total); }};
            c.open3d =
                Impl{{},
                     [=] {
                         long long total = 0;
                         const auto n = static_cast<int>(queries->size());
#pragma omp parallel num_threads(threads) reduction(+ : total)
                         {
                             std::vector<int> idx;  // reused per thread, as pointkit's
                             std::vector<double> dist;
#pragma omp for schedule(dynamic, 256)
                             for (int i = 0; i < n; ++i) {
                                 total += o3_tree->SearchRadius(
                                     (*queries)[static_cast<std::size_t>(i)].cast<double>().eval(),
                                     static_cast<double>(r), idx, dist);
                             }
                         }
                         *o3_total = total;
                     },
                     [=] { return fmt::format("{} nbrs", *o3_total); }};
            cases.push_back(std::move(c));
        }
        // --- normals --------------------------------------------------------------------
        {
            // All three build their search tree inside the timed region, as a user's call does.
            Case c{fmt::format("normals r={} m (incl. tree)", d.radius), d.label, {}, {}, {}};
            const float r = d.radius;
            auto pk_out = std::make_shared<NormalResult>();
            auto pcl_out = std::make_shared<pcl::PointCloud<pcl::Normal>>();
            auto o3_work = std::make_shared<open3d::geometry::PointCloud>();
            c.pointkit =
                Impl{{},
                     [=] {
                         NormalParams p;
                         p.radius = r;
                         p.threads = threads;
                         const KdTree tree(*d.cloud);
                         *pk_out = compute_normals(*d.cloud, tree, p);
                     },
                     [=] { return fmt::format("{} valid", d.cloud->size() - pk_out->invalid); }};
            c.pcl = Impl{{},
                         [=] {
                             pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne(
                                 static_cast<unsigned>(threads));
                             ne.setInputCloud(pcl_cloud);
                             ne.setRadiusSearch(r);
                             auto tree = std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>();
                             ne.setSearchMethod(tree);
                             ne.compute(*pcl_out);
                         },
                         [=] {
                             std::size_t valid = 0;
                             for (const auto& n : *pcl_out)
                                 valid += std::isfinite(n.normal_x) ? 1 : 0;
                             return fmt::format("{} valid", valid);
                         }};
            c.open3d = Impl{
                [=] { *o3_work = *o3_cloud; },
                [=] { o3_work->EstimateNormals(open3d::geometry::KDTreeSearchParamRadius(r)); },
                [=] { return fmt::format("{} normals", o3_work->normals_.size()); }};
            cases.push_back(std::move(c));
        }
    }
}

const Registrar kRegistrar("foundation", add_cases);

}  // namespace

}  // namespace pointkit::bench
