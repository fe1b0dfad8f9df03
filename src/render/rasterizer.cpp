// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/render/rasterizer.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

#include <fmt/core.h>

#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"

namespace pointkit {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

/// A screen-space vertex with a key that identifies it across triangles: a mesh vertex
/// (key = index) or a near-plane clip point on mesh edge (i, j) (key from the ordered pair).
struct ScreenVertex {
    double x = 0.0;
    double y = 0.0;
    uint64_t key = 0;
};

/// One screen triangle ready for scan conversion. Edge e is inside when
/// a[e] x + b[e] y + c[e] > 0, or == 0 on a top-left edge.
struct Setup {
    std::array<double, 3> a{};
    std::array<double, 3> b{};
    std::array<double, 3> c{};
    std::array<bool, 3> include_zero{};         // top-left edges own the pixel centres on them
    double iz_u = 0.0, iz_v = 0.0, iz_c = 0.0;  // 1/z = iz_u u + iz_v v + iz_c
    int x0 = 0, x1 = -1, y0 = 0, y1 = -1;       // pixel bounding box (inclusive)
    int32_t triangle = -1;
};

/// Key order: mesh vertices first by index, clip points after (bit 63 set).
uint64_t vertex_key(int index) { return static_cast<uint64_t>(index); }
uint64_t clip_key(int i, int j) {
    const auto lo = static_cast<uint64_t>(std::min(i, j));
    const auto hi = static_cast<uint64_t>(std::max(i, j));
    return (uint64_t{1} << 63) | (lo << 31) | hi;
}

/// Fills edge e of `s` from p -> q, evaluated in the canonical order of the two keys so that the
/// neighbouring triangle computes the bit-identical function, negated.
void set_edge(Setup& s, int e, const ScreenVertex& p, const ScreenVertex& q, double orientation) {
    const bool swap = q.key < p.key;
    const ScreenVertex& s0 = swap ? q : p;
    const ScreenVertex& s1 = swap ? p : q;
    // E(x, y) = (s1 - s0) x ((x, y) - s0) = a x + b y + c
    const double a = -(s1.y - s0.y);
    const double b = s1.x - s0.x;
    const double c = -(a * s0.x + b * s0.y);
    // Negating all three coefficients is exact, and IEEE rounding is symmetric under negation,
    // so the neighbour's evaluation is the exact negative of this one.
    const double sg = (swap ? -1.0 : 1.0) * orientation;
    const double na = sg * a;
    const double nb = sg * b;
    s.a[static_cast<std::size_t>(e)] = na;
    s.b[static_cast<std::size_t>(e)] = nb;
    s.c[static_cast<std::size_t>(e)] = sg * c;
    // Inward normal (na, nb): a left edge (points +x) or a top edge (horizontal, points +y with
    // y down) owns the centres exactly on it.
    s.include_zero[static_cast<std::size_t>(e)] = na > 0.0 || (na == 0.0 && nb > 0.0);
}

/// Builds the screen triangle (p0, p1, p2); false when it has no area or misses the image.
bool make_setup(const ScreenVertex& p0, const ScreenVertex& p1, const ScreenVertex& p2,
                const PinholeCamera& cam, Setup& s) {
    // Pixel bounding box first: most triangles of a dense mesh cover no pixel centre.
    const double w = static_cast<double>(cam.width) - 1.0;
    const double h = static_cast<double>(cam.height) - 1.0;
    const double min_x = std::min({p0.x, p1.x, p2.x});
    const double max_x = std::max({p0.x, p1.x, p2.x});
    const double min_y = std::min({p0.y, p1.y, p2.y});
    const double max_y = std::max({p0.y, p1.y, p2.y});
    if (!(max_x >= 0.0 && min_x <= w && max_y >= 0.0 && min_y <= h)) return false;
    s.x0 = static_cast<int>(std::ceil(std::max(min_x, 0.0)));
    s.x1 = static_cast<int>(std::floor(std::min(max_x, w)));
    s.y0 = static_cast<int>(std::ceil(std::max(min_y, 0.0)));
    s.y1 = static_cast<int>(std::floor(std::min(max_y, h)));
    if (s.x0 > s.x1 || s.y0 > s.y1) return false;
    const double area = (p1.x - p0.x) * (p2.y - p0.y) - (p1.y - p0.y) * (p2.x - p0.x);
    if (!(area != 0.0) || !std::isfinite(area)) return false;
    const double orientation = area > 0.0 ? 1.0 : -1.0;
    set_edge(s, 0, p0, p1, orientation);
    set_edge(s, 1, p1, p2, orientation);
    set_edge(s, 2, p2, p0, orientation);
    return true;
}

/// Buffers reused by the calls of one thread (a view sphere renders thousands of images; fresh
/// multi-megabyte allocations cost more in page faults than the rendering itself).
struct RasterScratch {
    std::vector<Eigen::Vector3d> pc;
    std::vector<ScreenVertex> screen;
    std::vector<std::vector<Setup>> chunk_setups;
    std::vector<Setup> setups;
    std::vector<std::vector<uint32_t>> bins;
};

RasterScratch& raster_scratch() {
    thread_local RasterScratch scratch;
    return scratch;
}

void check_params(const PinholeCamera& camera, const RasterParams& params) {
    camera.validate();
    if (!(params.near_clip > 0.0f) || !std::isfinite(params.near_clip)) {
        throw InvalidArgument(
            fmt::format("render_depth: near_clip {} must be finite and > 0", params.near_clip));
    }
    if (!(params.far_clip >= params.near_clip)) {
        throw InvalidArgument(fmt::format("render_depth: far_clip {} must be >= near_clip {}",
                                          params.far_clip, params.near_clip));
    }
    if (params.tile_size < 1) {
        throw InvalidArgument(
            fmt::format("render_depth: tile_size {} must be >= 1", params.tile_size));
    }
}

}  // namespace

std::size_t DepthImage::valid_count() const {
    std::size_t n = 0;
    for (const float z : depth) n += std::isfinite(z) ? 1 : 0;
    return n;
}

DepthImage render_depth(const Mesh& mesh, const PinholeCamera& camera,
                        const Eigen::Isometry3f& T_mesh_camera, const RasterParams& params) {
    check_params(camera, params);
    mesh.validate();
    const std::size_t pixels = static_cast<std::size_t>(camera.width) * camera.height;
    DepthImage image;
    image.width = camera.width;
    image.height = camera.height;
    image.depth.assign(pixels, std::numeric_limits<float>::infinity());
    image.triangles.assign(pixels, -1);

    const ParallelOptions popt{.threads = params.threads, .grain = 1024};
    const Eigen::Isometry3d T_camera_mesh = T_mesh_camera.cast<double>().inverse();
    const double near = params.near_clip;

    // 1. Vertices into the camera frame, projected when in front of the near plane.
    const std::size_t nv = mesh.vertices.size();
    RasterScratch& scratch = raster_scratch();
    std::vector<Eigen::Vector3d>& pc = scratch.pc;
    std::vector<ScreenVertex>& screen = scratch.screen;
    pc.resize(nv);
    screen.resize(nv);
    parallel_for(
        0, static_cast<int64_t>(nv),
        [&](int64_t i) {
            const auto k = static_cast<std::size_t>(i);
            pc[k] = T_camera_mesh * mesh.vertices[k].cast<double>();
            if (pc[k].z() >= near) {
                const Eigen::Vector2d q = camera.project(pc[k]);
                screen[k] = {q.x(), q.y(), vertex_key(static_cast<int>(i))};
            }
        },
        popt);

    // 2. Triangle setup: each triangle gives 0, 1 or 2 (near-clipped) screen triangles.
    const std::size_t nt = mesh.triangles.size();
    std::vector<Eigen::Vector3f> face_normals(params.normals ? nt : 0);
    // Triangles in fixed chunks, each chunk's setups in triangle order: concatenated, they are
    // in triangle order whatever the thread count.
    constexpr std::size_t kChunk = 2048;
    const std::size_t chunks = (nt + kChunk - 1) / kChunk;
    std::vector<std::vector<Setup>>& chunk_setups = scratch.chunk_setups;
    if (chunk_setups.size() < chunks) chunk_setups.resize(chunks);
    for (std::size_t c = 0; c < chunks; ++c) chunk_setups[c].clear();
    const double max_u = static_cast<double>(camera.width) - 1.0;
    const double max_v = static_cast<double>(camera.height) - 1.0;
    const auto setup_triangle = [&](std::size_t t, std::vector<Setup>& out) {
        const Eigen::Vector3i& tri = mesh.triangles[t];
        const std::array<int, 3> id = {tri[0], tri[1], tri[2]};
        const std::array<Eigen::Vector3d, 3> p = {pc[static_cast<std::size_t>(id[0])],
                                                  pc[static_cast<std::size_t>(id[1])],
                                                  pc[static_cast<std::size_t>(id[2])]};
        if (!p[0].allFinite() || !p[1].allFinite() || !p[2].allFinite()) return;
        if (p[0].z() >= near && p[1].z() >= near && p[2].z() >= near) {
            // Cheap reject: no pixel centre inside the projected bounding box.
            const ScreenVertex& a = screen[static_cast<std::size_t>(id[0])];
            const ScreenVertex& b = screen[static_cast<std::size_t>(id[1])];
            const ScreenVertex& c = screen[static_cast<std::size_t>(id[2])];
            const double x0 = std::ceil(std::max(std::min({a.x, b.x, c.x}), 0.0));
            const double x1 = std::floor(std::min(std::max({a.x, b.x, c.x}), max_u));
            const double y0 = std::ceil(std::max(std::min({a.y, b.y, c.y}), 0.0));
            const double y1 = std::floor(std::min(std::max({a.y, b.y, c.y}), max_v));
            if (!(x0 <= x1 && y0 <= y1)) return;
        }
        const Eigen::Vector3d n = (p[1] - p[0]).cross(p[2] - p[0]);
        const double d = n.dot(p[0]);  // plane n . x = d; camera centre at the origin
        if (!(d != 0.0) || !std::isfinite(d)) return;
        const bool front = d < 0.0;  // normal toward the camera
        if (params.culling == FaceCulling::kBack && !front) return;
        if (params.culling == FaceCulling::kFront && front) return;
        if (params.normals) face_normals[t] = n.normalized().cast<float>();
        // 1/z on the ray (ru, rv, 1): n . (ru, rv, 1) / d, affine in (u, v).
        const double iz_u = n.x() / (camera.fx * d);
        const double iz_v = n.y() / (camera.fy * d);
        const double iz_c =
            n.z() / d - n.x() * camera.cx / (camera.fx * d) - n.y() * camera.cy / (camera.fy * d);

        // Near-plane clipping (Sutherland-Hodgman against z >= near) on the polygon.
        std::array<ScreenVertex, 4> poly;
        int count = 0;
        for (int k = 0; k < 3; ++k) {
            const int k1 = (k + 1) % 3;
            const auto uk = static_cast<std::size_t>(k);
            const auto uk1 = static_cast<std::size_t>(k1);
            const bool in0 = p[uk].z() >= near;
            const bool in1 = p[uk1].z() >= near;
            if (in0)
                poly[static_cast<std::size_t>(count++)] = screen[static_cast<std::size_t>(id[uk])];
            if (in0 != in1) {
                // Intersection computed from the lower-index endpoint so both triangles of
                // the edge get the same point.
                const bool low_first = id[uk] < id[uk1];
                const Eigen::Vector3d& a = low_first ? p[uk] : p[uk1];
                const Eigen::Vector3d& b = low_first ? p[uk1] : p[uk];
                const double s = (near - a.z()) / (b.z() - a.z());
                Eigen::Vector3d x = a + s * (b - a);
                x.z() = near;
                const Eigen::Vector2d q = camera.project(x);
                poly[static_cast<std::size_t>(count++)] = {q.x(), q.y(), clip_key(id[uk], id[uk1])};
            }
        }
        if (count < 3) return;
        for (int k = 1; k + 1 < count; ++k) {
            Setup s;
            if (make_setup(poly[0], poly[static_cast<std::size_t>(k)],
                           poly[static_cast<std::size_t>(k + 1)], camera, s)) {
                s.iz_u = iz_u;
                s.iz_v = iz_v;
                s.iz_c = iz_c;
                s.triangle = static_cast<int32_t>(t);
                out.push_back(s);
            }
        }
    };
    parallel_for(0, static_cast<int64_t>(chunks),
                 [&](int64_t c) {
                     const auto ch = static_cast<std::size_t>(c);
                     const std::size_t end = std::min(nt, (ch + 1) * kChunk);
                     for (std::size_t t = ch * kChunk; t < end; ++t)
                         setup_triangle(t, chunk_setups[ch]);
                 },
                 {.threads = params.threads, .grain = 1});
    std::vector<Setup>& setups = scratch.setups;
    setups.clear();
    {
        std::size_t total = 0;
        for (std::size_t c = 0; c < chunks; ++c) total += chunk_setups[c].size();
        setups.reserve(total);
        for (std::size_t c = 0; c < chunks; ++c)
            setups.insert(setups.end(), chunk_setups[c].begin(), chunk_setups[c].end());
    }

    // 3. Bin screen triangles into tiles, in triangle order (keeps the tie rule deterministic).
    const int ts = params.tile_size;
    const int tiles_x = (static_cast<int>(camera.width) + ts - 1) / ts;
    const int tiles_y = (static_cast<int>(camera.height) + ts - 1) / ts;
    std::vector<std::vector<uint32_t>>& bins = scratch.bins;
    const std::size_t tiles = static_cast<std::size_t>(tiles_x) * static_cast<std::size_t>(tiles_y);
    if (bins.size() < tiles) bins.resize(tiles);
    for (std::size_t b = 0; b < tiles; ++b) bins[b].clear();
    for (std::size_t i = 0; i < setups.size(); ++i) {
        const Setup& s = setups[i];
        for (int ty = s.y0 / ts; ty <= s.y1 / ts; ++ty)
            for (int tx = s.x0 / ts; tx <= s.x1 / ts; ++tx)
                bins[static_cast<std::size_t>(ty) * tiles_x + tx].push_back(
                    static_cast<uint32_t>(i));
    }

    // 4. Scan conversion per tile; every pixel is owned by one tile.
    const double far = params.far_clip;
    parallel_for(
        0, static_cast<int64_t>(tiles),
        [&](int64_t b) {
            const int tx = static_cast<int>(b % tiles_x);
            const int ty = static_cast<int>(b / tiles_x);
            const int bx0 = tx * ts;
            const int by0 = ty * ts;
            const int bx1 = std::min(bx0 + ts, static_cast<int>(camera.width)) - 1;
            const int by1 = std::min(by0 + ts, static_cast<int>(camera.height)) - 1;
            for (const uint32_t si : bins[static_cast<std::size_t>(b)]) {
                const Setup& s = setups[si];
                const int x0 = std::max(s.x0, bx0);
                const int x1 = std::min(s.x1, bx1);
                const int y0 = std::max(s.y0, by0);
                const int y1 = std::min(s.y1, by1);
                for (int y = y0; y <= y1; ++y) {
                    const double fy = y;
                    for (int x = x0; x <= x1; ++x) {
                        const double fx = x;
                        bool inside = true;
                        for (std::size_t e = 0; e < 3 && inside; ++e) {
                            const double v = s.a[e] * fx + s.b[e] * fy + s.c[e];
                            inside = v > 0.0 || (v == 0.0 && s.include_zero[e]);
                        }
                        if (!inside) continue;
                        const double iz = s.iz_u * fx + s.iz_v * fy + s.iz_c;
                        if (!(iz > 0.0)) continue;
                        const double z = 1.0 / iz;
                        if (z < near || z > far) continue;
                        const std::size_t pix = static_cast<std::size_t>(y) * camera.width +
                                                static_cast<std::size_t>(x);
                        const auto zf = static_cast<float>(z);
                        if (zf < image.depth[pix]) {
                            image.depth[pix] = zf;
                            image.triangles[pix] = s.triangle;
                        }
                    }
                }
            }
        },
        {.threads = params.threads, .grain = 1, .progress = params.progress, .stage = "render"});

    for (float& z : image.depth)
        if (std::isinf(z)) z = kNaN;
    if (params.normals) {
        image.normals.assign(pixels, Eigen::Vector3f::Constant(kNaN));
        for (std::size_t i = 0; i < pixels; ++i)
            if (image.triangles[i] >= 0)
                image.normals[i] = face_normals[static_cast<std::size_t>(image.triangles[i])];
    }
    return image;
}

PointCloud depth_to_cloud(const DepthImage& image, const PinholeCamera& camera,
                          const DepthCloudOptions& options) {
    if (image.width != camera.width || image.height != camera.height ||
        image.depth.size() != static_cast<std::size_t>(image.width) * image.height) {
        throw InvalidArgument(fmt::format(
            "depth_to_cloud: image {} x {} ({} depths) does not match camera {} x {}", image.width,
            image.height, image.depth.size(), camera.width, camera.height));
    }
    const bool normals = options.normals && image.normals.size() == image.depth.size();
    const bool labels = options.triangle_labels && image.triangles.size() == image.depth.size();
    const Eigen::Isometry3d T = options.T_frame_camera.cast<double>();
    const Eigen::Matrix3f R = options.T_frame_camera.linear();
    PointCloud cloud;
    const std::size_t n = options.organized ? image.depth.size() : image.valid_count();
    cloud.positions.reserve(n);
    if (normals) cloud.normals.reserve(n);
    if (labels) cloud.labels.reserve(n);
    for (uint32_t v = 0; v < image.height; ++v) {
        for (uint32_t u = 0; u < image.width; ++u) {
            const std::size_t i = static_cast<std::size_t>(v) * image.width + u;
            const float z = image.depth[i];
            const bool hit = std::isfinite(z);
            if (!hit && !options.organized) continue;
            if (hit) {
                const Eigen::Vector3d p = static_cast<double>(z) * camera.ray(u, v);
                cloud.positions.push_back((T * p).cast<float>());
            } else {
                cloud.positions.push_back(Eigen::Vector3f::Constant(kNaN));
            }
            if (normals) {
                cloud.normals.push_back(hit ? Eigen::Vector3f(R * image.normals[i])
                                            : Eigen::Vector3f::Constant(kNaN));
            }
            if (labels) {
                const int32_t t = image.triangles[i];
                cloud.labels.push_back(hit && t >= 0 ? static_cast<uint32_t>(t) : 0xFFFFFFFFu);
            }
        }
    }
    cloud.width = static_cast<uint32_t>(cloud.positions.size());
    cloud.height = 1;
    if (options.organized) cloud.set_organized(image.width, image.height);
    cloud.sensor_origin = options.T_frame_camera.translation();
    cloud.sensor_orientation = Eigen::Quaternionf(options.T_frame_camera.linear());
    return cloud;
}

}  // namespace pointkit
