// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Depth rasteriser of triangle meshes: a z-buffer that samples each pixel's centre ray.
///
/// Depth is exact per pixel (not interpolated across a screen triangle): the hit depth of the
/// centre ray of pixel (u, v) on the triangle's plane n . x = d is z = d / (n . ray(u, v)),
/// i.e. 1/z is affine in (u, v), the perspective-correct interpolation of Heckbert & Moreton,
/// "Interpolation for Polygon Texture Mapping and Shading" (1991), evaluated in double.
/// Coverage follows the top-left fill rule (Pineda, "A Parallel Algorithm for Polygon
/// Rasterization", SIGGRAPH 1988; Direct3D's rule): a pixel centre exactly on an edge shared by
/// two triangles belongs to exactly one of them, so closed meshes have no cracks and no double
/// hits. Edge functions of a shared edge are evaluated in one canonical vertex order and negated,
/// so this holds bit for bit in floating point. Triangles crossing the near plane are clipped.

#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "pointkit/core/mesh.hpp"
#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/progress.hpp"
#include "pointkit/render/camera.hpp"

namespace pointkit {

/// Which triangles are not drawn. A triangle is front-facing when its counter-clockwise
/// normal (right-hand rule, outward for Mesh) points toward the camera.
enum class FaceCulling : uint8_t {
    kNone,   ///< draw both sides (default)
    kBack,   ///< skip triangles facing away from the camera
    kFront,  ///< skip triangles facing the camera
};

/// Parameters of render_depth().
struct RasterParams {
    float near_clip = 1e-3f;  ///< nearest depth drawn [m] (z along the optical axis); > 0
    float far_clip = std::numeric_limits<float>::infinity();  ///< farthest depth drawn [m]
    FaceCulling culling = FaceCulling::kNone;
    bool normals = false;  ///< also fill DepthImage::normals (the hit triangle's unit normal)
    int tile_size = 32;    ///< square tiles [pixels] rendered in parallel; any value gives the
                           ///< same image
    int threads = 0;       ///< 0 = default (see set_default_threads)
    const ProgressCallback* progress = nullptr;  ///< optional; may cancel (throws Cancelled)
};

/// A rendered depth image, row-major (index = row * width + column).
struct DepthImage {
    uint32_t width = 0;
    uint32_t height = 0;
    std::vector<float> depth;        ///< z along the optical axis [m]; NaN where no return
    std::vector<int32_t> triangles;  ///< index of the hit triangle; -1 where no return
    /// Unit normal of the hit triangle in the camera frame, oriented as the mesh's triangle
    /// (outward for a closed, counter-clockwise mesh; pointing away from the camera when a back
    /// face is hit); NaN where no return. Empty unless RasterParams::normals.
    std::vector<Eigen::Vector3f> normals;

    [[nodiscard]] std::size_t size() const { return depth.size(); }
    [[nodiscard]] float at(uint32_t row, uint32_t col) const {
        return depth[static_cast<std::size_t>(row) * width + col];
    }
    /// Number of pixels with a return.
    [[nodiscard]] std::size_t valid_count() const;
};

/// Renders the depth of `mesh` seen by `camera` posed at `T_mesh_camera` (the camera's pose
/// in the mesh frame; camera frame as in camera.hpp).
///
/// Each pixel keeps the nearest hit with near_clip <= z <= far_clip; on an exact depth tie the
/// lower triangle index wins. Triangles with a non-finite vertex, zero area on screen or whose
/// plane passes through the camera centre are skipped. The image is identical for any thread
/// count and tile size. An empty mesh gives an all-NaN image.
/// @throws InvalidArgument for an invalid camera (PinholeCamera::validate), near_clip not > 0,
///         far_clip < near_clip, tile_size < 1, or a mesh that fails Mesh::validate().
[[nodiscard]] DepthImage render_depth(const Mesh& mesh, const PinholeCamera& camera,
                                      const Eigen::Isometry3f& T_mesh_camera,
                                      const RasterParams& params = {});

/// Options of depth_to_cloud().
struct DepthCloudOptions {
    /// Keep the image layout (width x height, NaN where no return, as PCL's organized clouds);
    /// when false only the returns are kept, in row-major order.
    bool organized = true;
    /// Frame the points are expressed in: points are T_frame_camera * p_camera, and the cloud's
    /// sensor_origin / sensor_orientation are T_frame_camera (identity = camera frame).
    Eigen::Isometry3f T_frame_camera = Eigen::Isometry3f::Identity();
    bool normals = true;           ///< copy the image's normals (rotated) when it has them
    bool triangle_labels = false;  ///< store the hit triangle index in `labels` (organized:
                                   ///< 0xFFFFFFFF where no return)
};

/// Back-projects a depth image: pixel (u, v) with depth z gives z * camera.ray(u, v).
/// @throws InvalidArgument when the image size differs from the camera's.
[[nodiscard]] PointCloud depth_to_cloud(const DepthImage& image, const PinholeCamera& camera,
                                        const DepthCloudOptions& options = {});

}  // namespace pointkit
