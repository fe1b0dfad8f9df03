// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Training views of a mesh from cameras on a tessellated sphere around it (Aldoma et al.,
/// "Point Cloud Library: Three-Dimensional Object Recognition and 6 DoF Pose Estimation",
/// IEEE RAM 2012; PCL's pcl::apps::RenderViewsTesselatedSphere).

#include <cstdint>
#include <numbers>
#include <vector>

#include "pointkit/core/mesh.hpp"
#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/progress.hpp"
#include "pointkit/render/camera.hpp"
#include "pointkit/render/rasterizer.hpp"
#include "pointkit/render/sensor.hpp"

namespace pointkit {

/// Parameters of render_view_sphere(). Defaults are PCL's RenderViewsTesselatedSphere's.
struct ViewSphereParams {
    int level = 1;              ///< icosahedron subdivisions: 20 * 4^level faces (1 -> 80 views)
    bool use_vertices = false;  ///< cameras at the vertices (10 * 4^level + 2) instead of faces
    uint32_t resolution = 150;  ///< square image side [pixels]
    double view_angle = 57.0 * std::numbers::pi / 180.0;  ///< field of view [rad] (both axes)
    /// Camera distance from the model's centre [m]; 0 = the distance at which the bounding
    /// sphere (about the centre) just fits the field of view, times `fit_margin`.
    float distance = 0.0f;
    float fit_margin = 1.05f;  ///< with distance == 0; >= 1
    bool organized = false;    ///< keep the image layout with NaN (PCL's setGenOrganized)
    FaceCulling culling = FaceCulling::kNone;
    bool normals = false;          ///< per-point normals (view frame, the mesh's orientation)
    bool triangle_labels = false;  ///< per-point hit triangle index in `labels`
    /// Optional sensor noise (its noise process only: the camera is the view camera above).
    /// View i uses seed + i.
    const SensorModel* sensor = nullptr;
    uint64_t seed = 0;
    int threads = 0;  ///< views are rendered in parallel; results identical for any count
    const ProgressCallback* progress = nullptr;  ///< optional; may cancel (throws Cancelled)
};

/// One rendered view.
struct RenderedView {
    PointCloud cloud;  ///< in the view's camera frame (x right, y down, z forward); sensor at 0
    /// The camera's pose in the model (mesh) frame: p_model = T_model_view * p_view.
    Eigen::Isometry3f T_model_view = Eigen::Isometry3f::Identity();
    float visible_fraction = 0.0f;  ///< area of the hit triangles / mesh area (PCL's entropy)
};

/// All views, in the order of view_sphere_directions().
struct ViewSphereResult {
    std::vector<RenderedView> views;
    PinholeCamera camera;                              ///< intrinsics of every view
    Eigen::Vector3f center = Eigen::Vector3f::Zero();  ///< area-weighted centroid [m]
    float bounding_radius = 0.0f;  ///< largest vertex distance from the centre [m]
    float distance = 0.0f;         ///< camera distance from the centre [m]
};

/// Unit directions of the cameras: the normalised face centres (or vertices) of
/// make_icosphere(level).
[[nodiscard]] std::vector<Eigen::Vector3f> view_sphere_directions(int level, bool use_vertices);

/// Renders the mesh from every direction d of view_sphere_directions(): a camera at
/// center + distance * d looking at the centre, image up along the model's +y where possible
/// (PCL's view-up rule). The centre is the area-weighted centroid of the triangles, as PCL.
///
/// Deviations from PCL: the views keep the model's own scale and frame (PCL scales the model to
/// a unit sphere and back, and centres it); cameras sit exactly on the sphere (PCL uses the
/// face centres of a Loop-subdivided icosahedron, slightly inside it); the pose returned is
/// T_model_view, the inverse of PCL's (object to camera) pose composed with the centring.
/// @throws InvalidArgument for an empty mesh (or one with zero area), a level outside [0, 6],
///         resolution 0, view_angle outside (0, pi), distance < 0 or a distance at which the
///         camera would be inside the bounding sphere, fit_margin < 1.
[[nodiscard]] ViewSphereResult render_view_sphere(const Mesh& mesh,
                                                  const ViewSphereParams& params = {});

}  // namespace pointkit
