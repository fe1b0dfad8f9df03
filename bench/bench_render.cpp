// SPDX-License-Identifier: BSD-3-Clause
// Rendering rows: 80 training views of 150 x 150 (view sphere level 1, PCL's defaults) of CGAL
// meshes. pointkit's render_view_sphere (z-buffer rasteriser, views in parallel at ctx.threads)
// against Open3D's Embree ray caster (t::geometry::RaycastingScene::CastRays at ctx.threads) on the
// same 80 cameras; the Embree BVH is built once, untimed. PCL's RenderViewsTesselatedSphere needs
// a VTK OpenGL window (none on this headless machine), so there is no PCL column. The meshes come
// from Debian's libcgal-demo tarball (rows are skipped without it).

#include <cstdlib>
#include <filesystem>
#include <memory>

#include <fmt/core.h>
#include <open3d/core/Tensor.h>
#include <open3d/t/geometry/RaycastingScene.h>

#include "bench_common.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/render/view_sphere.hpp"

namespace pointkit::bench {

namespace {

constexpr const char* kTarball = "/usr/share/doc/libcgal-dev/data.tar.gz";

std::filesystem::path extract(const std::string& name) {
    const auto dir = std::filesystem::temp_directory_path() / "pointkit-bench-cgal";
    const auto out = dir / "data" / "meshes" / name;
    if (std::filesystem::exists(out)) return out;
    std::filesystem::create_directories(dir);
    const std::string cmd = fmt::format("tar -xzf '{}' -C '{}' 'data/meshes/{}' 2>/dev/null",
                                        kTarball, dir.string(), name);
    if (std::system(cmd.c_str()) != 0) return {};
    return out;
}

void add_cases(const Context& ctx, std::vector<Case>& cases) {
    if (!std::filesystem::exists(kTarball)) return;
    for (const char* name : {"elephant.off", "ChineseDragon-10kv.off", "man.off"}) {
        const auto path = extract(name);
        if (path.empty() || !std::filesystem::exists(path)) continue;
        auto mesh = std::make_shared<Mesh>(read_mesh(path));
        const std::string dataset = fmt::format("{} ({} triangles)", name, mesh->triangles.size());
        Case c{"80 views 150x150", dataset, {}, {}, {}};
        const ViewSphereParams params{.threads = ctx.threads};
        auto pk_out = std::make_shared<ViewSphereResult>();
        c.pointkit = Impl{{},
                          [=] { *pk_out = render_view_sphere(*mesh, params); },
                          [=] {
                              std::size_t n = 0;
                              for (const auto& v : pk_out->views) n += v.cloud.size();
                              return fmt::format("{} points", n);
                          }};
        // The same cameras for Open3D.
        const ViewSphereResult layout = render_view_sphere(*mesh, {.resolution = 1});
        namespace o3c = open3d::core;
        auto scene = std::make_shared<open3d::t::geometry::RaycastingScene>();
        {
            std::vector<float> v;
            std::vector<uint32_t> t;
            for (const auto& p : mesh->vertices) v.insert(v.end(), {p.x(), p.y(), p.z()});
            for (const auto& f : mesh->triangles)
                t.insert(t.end(), {static_cast<uint32_t>(f[0]), static_cast<uint32_t>(f[1]),
                                   static_cast<uint32_t>(f[2])});
            scene->AddTriangles(
                o3c::Tensor(v, {static_cast<int64_t>(mesh->vertices.size()), 3}, o3c::Float32),
                o3c::Tensor(t, {static_cast<int64_t>(mesh->triangles.size()), 3}, o3c::UInt32));
            // Build the BVH now (untimed) with one throwaway ray.
            (void)scene->CastRays(
                o3c::Tensor(std::vector<float>{0, 0, 0, 1, 0, 0}, {1, 6}, o3c::Float32));
        }
        const PinholeCamera cam = PinholeCamera::from_vertical_fov(150, 150, params.view_angle);
        auto K = std::make_shared<o3c::Tensor>(
            std::vector<double>{cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1},
            o3c::SizeVector{3, 3}, o3c::Float64);
        auto extrinsics = std::make_shared<std::vector<o3c::Tensor>>();
        for (const auto& view : layout.views) {
            const Eigen::Matrix4d E = view.T_model_view.inverse().matrix().cast<double>();
            std::vector<double> e(16);
            for (int r = 0; r < 4; ++r)
                for (int k = 0; k < 4; ++k) e[static_cast<std::size_t>(4 * r + k)] = E(r, k);
            extrinsics->emplace_back(e, o3c::SizeVector{4, 4}, o3c::Float64);
        }
        auto o3d_hits = std::make_shared<std::size_t>(0);
        const int threads = ctx.threads;
        c.open3d = Impl{{},
                        [=] {
                            std::size_t hits = 0;
                            for (const auto& E : *extrinsics) {
                                const auto rays =
                                    open3d::t::geometry::RaycastingScene::CreateRaysPinhole(
                                        *K, E, 150, 150);
                                const auto result = scene->CastRays(rays, threads);
                                const o3c::Tensor t_hit = result.at("t_hit").Contiguous();
                                const float* th = t_hit.GetDataPtr<float>();
                                for (int64_t i = 0; i < t_hit.NumElements(); ++i)
                                    hits += std::isfinite(th[i]) ? 1 : 0;
                            }
                            *o3d_hits = hits;
                        },
                        [=] { return fmt::format("{} points", *o3d_hits); }};
        cases.push_back(std::move(c));
    }
}

}  // namespace

static const Registrar reg("render", add_cases);

}  // namespace pointkit::bench
