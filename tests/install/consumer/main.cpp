// SPDX-License-Identifier: BSD-3-Clause
// Writes a cloud, reads it back, estimates normals: the installed headers and libraries work.
#include <cmath>
#include <cstdio>
#include <filesystem>

#include <pointkit/features/normals.hpp>
#include <pointkit/io/point_cloud_io.hpp>
#include <pointkit/search/kdtree.hpp>

int main() {
    pointkit::PointCloud cloud;
    for (int i = 0; i < 20; ++i)
        for (int j = 0; j < 20; ++j)
            cloud.positions.emplace_back(0.01f * static_cast<float>(i),
                                         0.01f * static_cast<float>(j), 1.0f);
    cloud.width = static_cast<uint32_t>(cloud.positions.size());
    const auto path = std::filesystem::temp_directory_path() / "pointkit_consumer.pcd";
    pointkit::write_point_cloud(path, cloud);
    const auto back = pointkit::read_point_cloud(path);
    const pointkit::KdTree tree(back);
    const auto n = pointkit::compute_normals(back, tree, {.radius = 0.025f});
    // A plane at z = 1 seen from the origin: every normal is (0, 0, -1).
    for (const auto& v : n.normals)
        if (!(std::abs(v.z() + 1.0f) < 1e-5f)) return 1;
    std::printf("consumer: %zu points, normals ok\n", back.size());
    return 0;
}
