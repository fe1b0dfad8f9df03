// SPDX-License-Identifier: BSD-3-Clause
// NARF family rows on the full milk scene (640 x 480 Kinect frame, 307k points with NaNs), camera
// pose a half turn about x (the scene lies along -z): range image creation at 0.1 deg per pixel,
// over the full sphere (PCL's default field of view: PCL allocates the 3600 x 1800 image and
// crops it) and over a 70 x 60 deg field of view. PCL's range image code is single-threaded.

#include <cmath>
#include <memory>
#include <vector>

#include <fmt/core.h>
#include <pcl/features/narf_descriptor.h>
#include <pcl/features/range_image_border_extractor.h>
#include <pcl/keypoints/narf_keypoint.h>
#include <pcl/range_image/range_image.h>

#include "bench_common.hpp"
#include "oracle_convert.hpp"
#include "pointkit/features/narf_descriptor.hpp"
#include "pointkit/features/range_image.hpp"
#include "pointkit/features/range_image_borders.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/keypoints/narf_keypoint.hpp"

namespace pointkit::bench {

namespace {

constexpr const char* kMilkScene =
    "pcl-tutorials/correspondence_grouping/milk_cartoon_all_small_clorox.pcd";

Isometry3f scene_pose() {
    Isometry3f pose = Isometry3f::Identity();
    pose.linear() =
        Eigen::AngleAxisf(static_cast<float>(M_PI), Eigen::Vector3f::UnitX()).toRotationMatrix();
    return pose;
}

void add_cases(const Context& ctx, std::vector<Case>& cases) {
    if (!ctx.has_data(kMilkScene)) return;
    auto cloud = std::make_shared<PointCloud>(read_point_cloud(ctx.data(kMilkScene)));
    const int threads = ctx.threads;
    const std::string dataset = fmt::format("milk scene {}k", cloud->size() / 1000);
    auto pcl_xyz = to_pcl_xyz(*cloud);
    const Isometry3f pose = scene_pose();
    Eigen::Affine3f pcl_pose;
    pcl_pose.matrix() = pose.matrix();

    struct Fov {
        const char* name;
        float width_deg;
        float height_deg;
    };
    for (const Fov fov : {Fov{"360x180", 360.0f, 180.0f}, Fov{"70x60", 70.0f, 60.0f}}) {
        constexpr float kResDeg = 0.1f;
        Case c{fmt::format("range image {} deg/px fov {}", kResDeg, fov.name), dataset, {}, {}, {}};
        const RangeImageParams params{.angular_resolution_x = range_image_deg2rad(kResDeg),
                                      .angular_resolution_y = range_image_deg2rad(kResDeg),
                                      .max_angle_width = range_image_deg2rad(fov.width_deg),
                                      .max_angle_height = range_image_deg2rad(fov.height_deg),
                                      .border_size = 1,
                                      .threads = threads};
        auto pk_out = std::make_shared<RangeImage>();
        auto pcl_out = std::make_shared<pcl::RangeImage>();
        c.pointkit =
            Impl{{},
                 [=] { *pk_out = create_range_image(*cloud, pose, params); },
                 [=] { return fmt::format("{} x {}", pk_out->width(), pk_out->height()); }};
        c.pcl = Impl{{},
                     [=] {
                         pcl_out->createFromPointCloud(
                             *pcl_xyz, pcl::deg2rad(kResDeg), pcl::deg2rad(fov.width_deg),
                             pcl::deg2rad(fov.height_deg), pcl_pose, pcl::RangeImage::CAMERA_FRAME,
                             0.0f, 0.0f, 1);
                     },
                     [=] { return fmt::format("{} x {}", pcl_out->width, pcl_out->height); }};
        cases.push_back(std::move(c));
    }

    {  // --- borders + surface changes on the 0.1 deg image -----------------------------------
        const float res = range_image_deg2rad(0.1f);
        auto pk_image = std::make_shared<RangeImage>(create_range_image(
            *cloud, pose,
            {.angular_resolution_x = res, .angular_resolution_y = res, .border_size = 1}));
        auto pcl_image = std::make_shared<pcl::RangeImage>();
        pcl_image->createFromPointCloud(*pcl_xyz, pcl::deg2rad(0.1f), pcl::deg2rad(360.0f),
                                        pcl::deg2rad(180.0f), pcl_pose,
                                        pcl::RangeImage::CAMERA_FRAME, 0.0f, 0.0f, 1);
        Case c{"range image borders + surface changes", "milk scene 0.1 deg 588 x 460", {}, {}, {}};
        auto pk_out = std::make_shared<RangeImageBorders>();
        auto pcl_count = std::make_shared<std::size_t>(0);
        c.pointkit =
            Impl{{},
                 [=] { *pk_out = extract_range_image_borders(*pk_image, {.threads = threads}); },
                 [=] { return fmt::format("{} obstacle", pk_out->obstacle_borders); }};
        c.pcl = Impl{{},
                     [=] {
                         pcl::RangeImageBorderExtractor extractor(pcl_image.get());
                         extractor.getParameters().max_no_of_threads = threads;
                         pcl::PointCloud<pcl::BorderDescription> borders;
                         extractor.compute(borders);
                         do_not_optimize(extractor.getSurfaceChangeScores());
                         *pcl_count = 0;
                         for (const auto& b : borders)
                             *pcl_count += b.traits[pcl::BORDER_TRAIT__OBSTACLE_BORDER] ? 1 : 0;
                     },
                     [=] { return fmt::format("{} obstacle", *pcl_count); }};
        cases.push_back(std::move(c));

        // --- NARF key points (borders included), support 5 cm, sparse and complete ----------
        for (const bool sparse : {true, false}) {
            constexpr float kSupport = 0.05f;
            Case k{fmt::format("NARF key points s={} {} (incl. borders)", kSupport,
                               sparse ? "sparse" : "complete"),
                   "milk scene 0.1 deg 588 x 460",
                   {},
                   {},
                   {}};
            auto pk_keys = std::make_shared<NarfKeypointResult>();
            auto pcl_keys = std::make_shared<pcl::PointCloud<int>>();
            k.pointkit = Impl{
                {},
                [=] {
                    *pk_keys = detect_narf_keypoints(*pk_image, {.support_size = kSupport,
                                                                 .sparse_interest_image = sparse,
                                                                 .threads = threads});
                },
                [=] { return fmt::format("{} key points", pk_keys->indices.size()); }};
            k.pcl = Impl{{},
                         [=] {
                             pcl::RangeImageBorderExtractor extractor;
                             extractor.getParameters().max_no_of_threads = threads;
                             pcl::NarfKeypoint detector(&extractor);
                             detector.setRangeImage(pcl_image.get());
                             detector.getParameters().support_size = kSupport;
                             detector.getParameters().calculate_sparse_interest_image = sparse;
                             detector.getParameters().max_no_of_threads = threads;
                             detector.compute(*pcl_keys);
                         },
                         [=] { return fmt::format("{} key points", pcl_keys->size()); }};
            cases.push_back(std::move(k));
        }

        // --- NARF descriptors (rotation invariant, all rotations as PCL) at every 10th valid
        // pixel, support 5 cm ---------------------------------------------------------------
        auto queries = std::make_shared<std::vector<int>>();
        for (std::size_t i = 0, valid = 0; i < pk_image->size(); ++i)
            if (std::isfinite(pk_image->ranges()[i]) && valid++ % 10 == 0)
                queries->push_back(static_cast<int>(i));
        Case d{"NARF descriptors s=0.05 rotation-invariant",
               fmt::format("milk scene 0.1 deg, {} pixels", queries->size()),
               {},
               {},
               {}};
        auto pk_desc = std::make_shared<NarfDescriptorResult>();
        auto pcl_desc = std::make_shared<pcl::PointCloud<pcl::Narf36>>();
        d.pointkit = Impl{
            {},
            [=] {
                *pk_desc = compute_narf_descriptors(
                    *pk_image, {.support_size = 0.05f, .all_rotations = true, .threads = threads},
                    *queries);
            },
            [=] { return fmt::format("{} rows", pk_desc->descriptors.rows()); }};
        d.pcl = Impl{{},
                     [=] {
                         // pcl::NarfDescriptor has no thread setting (pcl::Narf::max_no_of_threads
                         // is used only by extractForInterestPoints).
                         pcl::NarfDescriptor narf(pcl_image.get(), queries.get());
                         narf.getParameters().support_size = 0.05f;
                         narf.compute(*pcl_desc);
                     },
                     [=] { return fmt::format("{} rows", pcl_desc->size()); }};
        cases.push_back(std::move(d));
    }
}

const Registrar kRegistrar("narf", add_cases);

}  // namespace

}  // namespace pointkit::bench
