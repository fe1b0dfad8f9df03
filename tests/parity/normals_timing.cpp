// SPDX-License-Identifier: BSD-3-Clause
// Hand-run timing sanity check (not a test, not the benchmark harness): pointkit normals vs
// pcl::NormalEstimationOMP and Open3D EstimateNormals at the same radius and thread count.
// Usage: normals_timing [pcd] [radius] [threads]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <pcl/features/normal_3d_omp.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#ifdef POINTKIT_HAVE_OPEN3D
#include <omp.h>
#include <open3d/geometry/KDTreeSearchParam.h>
#include <open3d/geometry/PointCloud.h>
#endif

#include "pointkit/features/normals.hpp"

namespace {
double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

int main(int argc, char** argv) {
    const std::string path =
        argc > 1 ? argv[1]
                 : std::string(POINTKIT_DATA_DIR) +
                       "/pcl-tutorials/correspondence_grouping/milk_cartoon_all_small_clorox.pcd";
    const float radius = argc > 2 ? std::strtof(argv[2], nullptr) : 0.03f;
    const int threads = argc > 3 ? std::atoi(argv[3]) : 2;
    constexpr int kRepeats = 3;

    pcl::PointCloud<pcl::PointXYZ>::Ptr pc(new pcl::PointCloud<pcl::PointXYZ>);
    if (pcl::io::loadPCDFile(path, *pc) != 0) return 1;
    pointkit::PointCloud cloud;
    for (const auto& p : *pc) cloud.positions.emplace_back(p.x, p.y, p.z);
    cloud.width = pc->width;
    cloud.height = pc->height;

    double best_pk = 1e30, best_pk_tree = 1e30, best_pcl = 1e30, best_o3d = 1e30;
    std::size_t invalid = 0;
    for (int rep = 0; rep < kRepeats; ++rep) {
        auto t0 = std::chrono::steady_clock::now();
        const pointkit::KdTree tree(cloud);
        const double t_tree = seconds_since(t0);
        const auto r =
            pointkit::compute_normals(cloud, tree, {.radius = radius, .threads = threads});
        const double t_all = seconds_since(t0);
        best_pk = std::min(best_pk, t_all);
        best_pk_tree = std::min(best_pk_tree, t_tree);
        invalid = r.invalid;

        t0 = std::chrono::steady_clock::now();
        pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne(static_cast<unsigned>(threads));
        ne.setInputCloud(pc);
        ne.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
        ne.setRadiusSearch(radius);
        pcl::PointCloud<pcl::Normal> out;
        ne.compute(out);
        best_pcl = std::min(best_pcl, seconds_since(t0));

#ifdef POINTKIT_HAVE_OPEN3D
        omp_set_num_threads(threads);  // Open3D 0.16 sizes its OpenMP loops from this
        open3d::geometry::PointCloud o3;
        for (const auto& p : cloud.positions)
            if (pointkit::is_finite(p)) o3.points_.push_back(p.cast<double>());
        t0 = std::chrono::steady_clock::now();
        o3.EstimateNormals(open3d::geometry::KDTreeSearchParamRadius(radius), false);
        best_o3d = std::min(best_o3d, seconds_since(t0));
#endif
    }
    std::printf("%s: %zu points, radius %.3f m, %d threads (best of %d)\n", path.c_str(),
                cloud.size(), static_cast<double>(radius), threads, kRepeats);
    std::printf("  pointkit  %.3f s (tree %.3f s), %zu invalid\n", best_pk, best_pk_tree, invalid);
    std::printf("  PCL OMP   %.3f s  -> ratio %.2fx\n", best_pcl, best_pcl / best_pk);
#ifdef POINTKIT_HAVE_OPEN3D
    std::printf("  Open3D    %.3f s  -> ratio %.2fx (tree included, no orientation)\n", best_o3d,
                best_o3d / best_pk);
#endif
    return 0;
}
