// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Range images: a cloud seen from one sensor pose as an image of ranges, by spherical projection
/// (a laser scanner's view) or planar projection (a depth camera's). Basis of the NARF family
/// (B. Steder, R. B. Rusu, K. Konolige, W. Burgard, "Point Feature Extraction on 3D Range Scans
/// Taking into Account Object Boundaries", ICRA 2011). Matches pcl::RangeImage and
/// pcl::RangeImagePlanar, including PCL's table look-ups for the projection angles, so that every
/// point lands in the same pixel as in PCL.

#include <cstdint>
#include <limits>
#include <numbers>
#include <span>
#include <vector>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/types.hpp"

namespace pointkit {

/// Orientation of the image axes relative to the sensor pose (PCL's CoordinateFrame).
enum class RangeImageFrame : uint8_t {
    /// x right, y down, z forward (the image looks along the pose's z axis).
    kCamera,
    /// x forward, y left, z up (the image looks along the pose's x axis).
    kLaser,
};

/// pcl::deg2rad(float): degrees to radians with PCL's float factor, so that angles given in degrees
/// give PCL's image sizes.
[[nodiscard]] constexpr float range_image_deg2rad(float degrees) { return degrees * 0.017453293f; }

/// Parameters of create_range_image() (pcl::RangeImage::createFromPointCloud). Defaults are PCL's.
struct RangeImageParams {
    /// Angle between neighbouring columns [rad/pixel]; finite and > 0.
    float angular_resolution_x = range_image_deg2rad(0.5f);
    /// Angle between neighbouring rows [rad/pixel]; finite and > 0.
    float angular_resolution_y = range_image_deg2rad(0.5f);
    /// Horizontal field of view [rad], centred on the viewing direction; in (0, 2 pi].
    float max_angle_width = range_image_deg2rad(360.0f);
    /// Vertical field of view [rad], centred on the viewing direction; in (0, pi].
    float max_angle_height = range_image_deg2rad(180.0f);
    RangeImageFrame frame = RangeImageFrame::kCamera;
    /// Points of one pixel whose ranges differ by at most this [m] are averaged instead of the
    /// z-buffer keeping the nearest; 0 = a plain z-buffer. >= 0.
    float noise_level = 0.0f;
    /// Points closer than this to the sensor [m] are ignored; >= 0.
    float min_range = 0.0f;
    /// Pixels of unobserved margin kept around the observed part after cropping; >= 0.
    int border_size = 0;
    /// Crop the image to the observed pixels (plus `border_size`) and recompute every pixel's
    /// 3D point from its range and pixel centre, as PCL does unless border_size is INT_MIN.
    /// Without cropping, pixels keep the full field of view and only a range (3D points NaN),
    /// as PCL's uncropped images.
    bool crop = true;
    int threads = 0;  ///< 0 = default (see set_default_threads); never changes the result
};

/// Parameters of create_planar_range_image() (pcl::RangeImagePlanar::
/// createFromPointCloudWithFixedSize): a pinhole camera looking along the pose's z axis (x right,
/// y down, with kCamera).
struct PlanarRangeImageParams {
    int width = 640;             ///< [pixels]; > 0
    int height = 480;            ///< [pixels]; > 0
    float center_x = 319.5f;     ///< principal point column [pixels]; finite
    float center_y = 239.5f;     ///< principal point row [pixels]; finite
    float focal_length_x = 525;  ///< [pixels]; finite and > 0
    float focal_length_y = 525;  ///< [pixels]; finite and > 0
    RangeImageFrame frame = RangeImageFrame::kCamera;
    float noise_level = 0.0f;  ///< as RangeImageParams::noise_level [m]; >= 0
    float min_range = 0.0f;    ///< as RangeImageParams::min_range [m]; >= 0
    int threads = 0;           ///< 0 = default; never changes the result
};

/// A range image: per pixel a range [m] and the 3D point it stands for, plus the projection that
/// maps between the two. A value type: copy it freely.
///
/// Pixel states (PCL's conventions): a finite range is a measurement; -inf is unobserved (no
/// point fell there, the 3D point is NaN); +inf is a far range (the sensor looked there and saw
/// nothing within its range). Pixels are row-major, (x, y) = (column, row).
class RangeImage {
  public:
    enum class Projection : uint8_t { kSpherical, kPlanar };

    static constexpr float kUnobserved = -std::numeric_limits<float>::infinity();
    static constexpr float kFarRange = std::numeric_limits<float>::infinity();

    RangeImage() = default;

    [[nodiscard]] int width() const { return width_; }
    [[nodiscard]] int height() const { return height_; }
    [[nodiscard]] std::size_t size() const { return ranges_.size(); }
    [[nodiscard]] bool empty() const { return ranges_.empty(); }
    [[nodiscard]] Projection projection() const { return projection_; }

    /// Ranges [m], row-major (see the class comment for -inf and +inf).
    [[nodiscard]] const std::vector<float>& ranges() const { return ranges_; }
    /// 3D points [m] in the cloud's (world) frame, row-major; NaN where the range is not finite.
    [[nodiscard]] const std::vector<Eigen::Vector3f>& points() const { return points_; }

    [[nodiscard]] bool in_image(int x, int y) const {
        return x >= 0 && x < width_ && y >= 0 && y < height_;
    }
    /// Range at (x, y); -inf outside the image.
    [[nodiscard]] float range(int x, int y) const {
        return in_image(x, y) ? ranges_[index(x, y)] : kUnobserved;
    }
    [[nodiscard]] const Eigen::Vector3f& point(int x, int y) const { return points_[index(x, y)]; }
    [[nodiscard]] std::size_t index(int x, int y) const {
        return static_cast<std::size_t>(y) * static_cast<std::size_t>(width_) +
               static_cast<std::size_t>(x);
    }
    /// In the image with a finite range.
    [[nodiscard]] bool is_valid(int x, int y) const {
        return in_image(x, y) && std::isfinite(ranges_[index(x, y)]);
    }
    /// In the image and not unobserved (a finite or a far range).
    [[nodiscard]] bool is_observed(int x, int y) const {
        return in_image(x, y) && ranges_[index(x, y)] != kUnobserved;
    }
    /// A far range (+inf).
    [[nodiscard]] bool is_max_range(int x, int y) const {
        return in_image(x, y) && ranges_[index(x, y)] == kFarRange;
    }

    /// Columns / rows per radian.
    [[nodiscard]] float angular_resolution_x() const { return angular_resolution_x_; }
    [[nodiscard]] float angular_resolution_y() const { return angular_resolution_y_; }
    /// Offset of pixel (0, 0) in the full (uncropped) image [pixels].
    [[nodiscard]] int offset_x() const { return offset_x_; }
    [[nodiscard]] int offset_y() const { return offset_y_; }
    /// T_world_image: maps the image frame (see RangeImageFrame) into the cloud's frame.
    [[nodiscard]] const Eigen::Affine3f& to_world() const { return to_world_; }
    /// T_image_world.
    [[nodiscard]] const Eigen::Affine3f& to_image() const { return to_image_; }
    /// Sensor position in the cloud's frame [m].
    [[nodiscard]] Eigen::Vector3f sensor_position() const { return to_world_.translation(); }
    /// Planar projection only: focal lengths and principal point [pixels].
    [[nodiscard]] float focal_length_x() const { return focal_length_x_; }
    [[nodiscard]] float focal_length_y() const { return focal_length_y_; }
    [[nodiscard]] float center_x() const { return center_x_; }
    [[nodiscard]] float center_y() const { return center_y_; }

    /// Projects a world point: continuous image coordinates and its range [m]. A point behind a
    /// planar camera gives (-1, -1) and range -1; a point at the sensor gives (0, 0).
    void project(const Eigen::Vector3f& p, float& image_x, float& image_y, float& range) const;
    /// Nearest pixel of a world point (round half to even, as PCL).
    void project(const Eigen::Vector3f& p, int& x, int& y, float& range) const;
    /// The world point at continuous image position (x, y) and `range` [m] (PCL's
    /// calculate3DPoint).
    [[nodiscard]] Eigen::Vector3f unproject(float image_x, float image_y, float range) const;

    /// Image range minus the range of `p` at p's pixel: +inf / -inf for far / unobserved pixels,
    /// -inf outside the image (pcl::RangeImage::getRangeDifference).
    [[nodiscard]] float range_difference(const Eigen::Vector3f& p) const;

    /// Sets every unobserved pixel to a far range (pcl::RangeImage::setUnseenToMaxRange).
    void set_unseen_to_max_range();

    /// The pixels as an organized cloud (width x height, NaN for non-finite ranges) with an extra
    /// float field `range` (PCL's PointWithRange layout: x y z range).
    [[nodiscard]] PointCloud to_point_cloud() const;

    /// Smallest and largest finite range [m]; (+inf, -inf) when there is none.
    void min_max_range(float& min_range, float& max_range) const;

  private:
    friend RangeImage create_range_image(const PointCloud&, const Isometry3f&,
                                         const RangeImageParams&);
    friend RangeImage create_planar_range_image(const PointCloud&, const Isometry3f&,
                                                const PlanarRangeImageParams&);
    friend RangeImage range_image_from_depth(std::span<const float>, int, int, float, float, float,
                                             float, float);
    friend struct RangeImageAccess;

    void set_pose(const Isometry3f& T_world_sensor, RangeImageFrame frame);
    void allocate(int width, int height);

    Projection projection_ = Projection::kSpherical;
    int width_ = 0;
    int height_ = 0;
    std::vector<float> ranges_;
    std::vector<Eigen::Vector3f> points_;
    Eigen::Affine3f to_world_ = Eigen::Affine3f::Identity();
    Eigen::Affine3f to_image_ = Eigen::Affine3f::Identity();
    float angular_resolution_x_ = 0.0f;
    float angular_resolution_y_ = 0.0f;
    float angular_resolution_x_reciprocal_ = 0.0f;
    float angular_resolution_y_reciprocal_ = 0.0f;
    int offset_x_ = 0;
    int offset_y_ = 0;
    float focal_length_x_ = 0.0f;
    float focal_length_y_ = 0.0f;
    float focal_length_x_reciprocal_ = 0.0f;
    float focal_length_y_reciprocal_ = 0.0f;
    float center_x_ = 0.0f;
    float center_y_ = 0.0f;
};

/// The sensor pose stored with a cloud (PCD VIEWPOINT) as T_world_sensor.
[[nodiscard]] Isometry3f cloud_sensor_pose(const PointCloud& cloud);

/// Spherical range image of `cloud` seen from `T_world_sensor` (pcl::RangeImage::
/// createFromPointCloud).
///
/// As PCL: a point p at sensor-frame coordinates (x, y, z) has range r = |p|, azimuth
/// a = atan2(x, z) and elevation e = asin(y / r) (both through PCL's 20001-entry look-up tables,
/// so pixel assignment is bit-identical), and lands at image_x = (a cos(e) + pi) / res_x -
/// offset_x, image_y = (e + pi/2) / res_y - offset_y, rounded to the nearest pixel. The z-buffer
/// keeps the nearest point per pixel (or averages those within `noise_level`); a point also fills
/// the up to three other pixels around its continuous position that no point has hit yet with
/// its range (the smaller one wins). Non-finite points and points nearer than `min_range` are
/// skipped. With `crop`, the image is cut to the observed pixels plus `border_size` and every
/// pixel's 3D point is recomputed from its range (so 3D points are on the pixel's ray).
/// An empty or all-NaN cloud gives an empty (0 x 0) image when cropping.
/// @throws InvalidArgument naming the parameter for a non-finite or non-positive resolution, a
///         field of view outside (0, 2 pi] x (0, pi], a negative noise level, minimum range or
///         border size, or a non-finite pose.
[[nodiscard]] RangeImage create_range_image(const PointCloud& cloud,
                                            const Isometry3f& T_world_sensor,
                                            const RangeImageParams& params = {});

/// Planar (pinhole) range image of `cloud` (pcl::RangeImagePlanar::
/// createFromPointCloudWithFixedSize): image_x = cx + fx x / z, image_y = cy + fy y / z in the
/// sensor frame, same z-buffer as create_range_image(), never cropped, points behind the camera
/// (z <= 0) skipped. 3D points are recomputed from the ranges.
/// @throws InvalidArgument naming the parameter for a non-positive size or focal length, a
///         non-finite centre, a negative noise level or minimum range, or a non-finite pose.
[[nodiscard]] RangeImage create_planar_range_image(const PointCloud& cloud,
                                                   const Isometry3f& T_world_sensor,
                                                   const PlanarRangeImageParams& params);

/// Planar range image of a depth image (z [m] per pixel, row-major; <= 0 or non-finite = no
/// measurement), sensor at the origin in kCamera orientation (pcl::RangeImagePlanar::
/// setDepthImage). With `desired_angular_resolution` [rad] at least twice the image's own
/// (asin(width / 2 / fx) / (width / 2)), every k-th pixel in x and y is kept, k =
/// floor(desired / own), and focal lengths and centre are divided by k, as PCL.
/// @throws InvalidArgument when depth.size() != width * height, for a non-positive size or
///         focal length or a non-finite centre.
[[nodiscard]] RangeImage range_image_from_depth(std::span<const float> depth, int width, int height,
                                                float center_x, float center_y,
                                                float focal_length_x, float focal_length_y,
                                                float desired_angular_resolution = 0.0f);

}  // namespace pointkit
