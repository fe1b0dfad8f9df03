// SPDX-License-Identifier: BSD-3-Clause
// The global pipeline against ground truth: real meshes (libcgal-demo) trained from rendered
// views, placed on a table at known poses and seen by a noisy Kinect v2 (tests/support/
// tabletop_scene.hpp); every object must be recognised with its pose after ICP.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "../render/cgal_meshes.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/transforms.hpp"
#include "pointkit/features/normals.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/recognition/global_pipeline.hpp"
#include "pointkit/recognition/model_library.hpp"
#include "pointkit/segmentation/sac_cylinder.hpp"
#include "tabletop_scene.hpp"
#include "test_data.hpp"

namespace pk = pointkit;

namespace {

constexpr double kPi = 3.14159265358979323846;

struct Trained {
    std::vector<pk::Mesh> meshes;
    std::vector<pk::GlobalModel> models;
};

/// Three real meshes, 20 cm, trained once for every descriptor (80 views each).
const Trained* trained() {
    static const Trained* t = [] {
        auto* out = new Trained;
        for (const char* name : {"elephant.off", "cow.off", "dino.off"}) {
            const auto path = pk::testing::cgal_mesh(name);
            if (path.empty()) return static_cast<Trained*>(nullptr);
            out->meshes.push_back(pk::testing::load_object_mesh(path, 0.2f));
        }
        pk::GlobalTrainingParams tp;
        tp.descriptors.assign(pk::all_global_descriptors().begin(),
                              pk::all_global_descriptors().end());
        for (std::size_t i = 0; i < out->meshes.size(); ++i)
            out->models.push_back(pk::train_global_models(
                out->meshes[i], std::string(1, 'm').append(std::to_string(i)), tp));
        return out;
    }();
    return t;
}

#define REQUIRE_TRAINED(t)                                                               \
    const Trained* t = trained();                                                        \
    if (t == nullptr)                                                                    \
    GTEST_SKIP() << "CGAL meshes not found in " << ::pointkit::testing::kCgalMeshTarball \
                 << " (apt-get install libcgal-demo)"

pk::testing::TabletopScene three_objects(uint64_t seed) {
    const Trained* t = trained();
    return pk::testing::render_tabletop_scene(
        t->meshes,
        {{0, {-0.25f, 0.05f, 0.4f}}, {1, {0.02f, -0.05f, 2.1f}}, {2, {0.27f, 0.08f, -1.2f}}}, seed);
}

struct Outcome {
    int found = 0;  ///< objects whose cluster's best hypothesis is the right model
    double worst_t = 0.0, worst_deg = 0.0;
};

/// Matches each ground-truth object to the detection whose translation is closest.
Outcome score(const pk::testing::TabletopScene& scene, const pk::GlobalPipelineResult& r,
              const char* label) {
    Outcome o;
    for (const auto& obj : scene.objects) {
        const Eigen::Vector3f truth = obj.T_scene_model.translation();
        const pk::GlobalDetection* best = nullptr;
        for (const auto& d : r.detections)
            if (best == nullptr || (d.T_scene_model.translation() - truth).norm() <
                                       (best->T_scene_model.translation() - truth).norm())
                best = &d;
        if (best == nullptr) continue;
        const pk::PoseDifference diff = pk::pose_difference(best->T_scene_model.cast<double>(),
                                                            obj.T_scene_model.cast<double>());
        std::printf(
            "[ info     ] %s: object m%d -> %s (score %.2f, %d inliers), %.1f mm, %.2f deg\n",
            label, obj.model, best->model_name.c_str(), best->score, best->inliers,
            diff.translation * 1000.0, diff.angle * 180.0 / kPi);
        if (best->model != obj.model) continue;
        ++o.found;
        o.worst_t = std::max(o.worst_t, diff.translation);
        o.worst_deg = std::max(o.worst_deg, diff.angle * 180.0 / kPi);
    }
    return o;
}

}  // namespace

TEST(GlobalPipeline, TrainingKeepsViewsPosesAndSignatures) {
    REQUIRE_TRAINED(t);
    for (const auto& m : t->models) {
        EXPECT_GE(m.views.size(), 70u) << m.name;  // 80 cameras, nearly all see enough
        EXPECT_GT(m.cloud.size(), 1000u);
        for (const auto& v : m.views) {
            ASSERT_EQ(v.signatures.size(), pk::all_global_descriptors().size());
            for (const auto& s : v.signatures) {
                EXPECT_EQ(s.crh.rows(), s.rows.rows());
                EXPECT_EQ(s.centroids.size(), s.rows.rows());
            }
            // The view maps into the model frame onto the fused model.
            const Eigen::Vector3f c = v.T_model_view * v.signatures[0].centroids[0];
            EXPECT_LT(c.norm(), 0.1f);
        }
    }
}

TEST(GlobalPipeline, RecognisesRenderedTabletopObjectsWithVfh) {
    REQUIRE_TRAINED(t);
    const pk::testing::TabletopScene scene = three_objects(5);
    const pk::GlobalPipelineResult r = pk::recognize_global(scene.cloud, t->models);
    ASSERT_TRUE(r.plane_found);
    EXPECT_EQ(r.clusters.size(), 3u);
    const Outcome o = score(scene, r, "VFH");
    EXPECT_EQ(o.found, 3);
    EXPECT_LT(o.worst_t, 0.003);  // measured: 0.5 mm, 0.75 deg
    EXPECT_LT(o.worst_deg, 2.0);
}

TEST(GlobalPipeline, EveryDescriptorOnTheRenderedScene) {
    REQUIRE_TRAINED(t);
    const pk::testing::TabletopScene scene = three_objects(5);
    for (const pk::GlobalDescriptor d : pk::all_global_descriptors()) {
        const pk::GlobalPipelineResult r =
            pk::recognize_global(scene.cloud, t->models, {.descriptor = d});
        const Outcome o = score(scene, r, std::string(pk::to_string(d)).c_str());
        std::printf("[ info     ] %s: %d / 3 objects, worst %.1f mm / %.2f deg\n",
                    std::string(pk::to_string(d)).c_str(), o.found, o.worst_t * 1000.0,
                    o.worst_deg);
    }
}

TEST(GlobalPipeline, SameResultForOneAndTwoThreads) {
    REQUIRE_TRAINED(t);
    const pk::testing::TabletopScene scene = three_objects(9);
    for (const pk::GlobalDescriptor d : {pk::GlobalDescriptor::kVfh, pk::GlobalDescriptor::kCvfh}) {
        const auto a =
            pk::recognize_global(scene.cloud, t->models, {.descriptor = d, .threads = 1});
        const auto b =
            pk::recognize_global(scene.cloud, t->models, {.descriptor = d, .threads = 2});
        ASSERT_EQ(a.clusters.size(), b.clusters.size());
        for (std::size_t c = 0; c < a.clusters.size(); ++c) {
            ASSERT_EQ(a.clusters[c].hypotheses.size(), b.clusters[c].hypotheses.size());
            for (std::size_t h = 0; h < a.clusters[c].hypotheses.size(); ++h) {
                const auto& x = a.clusters[c].hypotheses[h];
                const auto& y = b.clusters[c].hypotheses[h];
                EXPECT_EQ(x.model, y.model);
                EXPECT_EQ(x.view, y.view);
                EXPECT_EQ(x.inliers, y.inliers);
                EXPECT_TRUE(x.T_scene_model.matrix() == y.T_scene_model.matrix());
            }
        }
    }
}

// A model library trained with the global descriptors (local views + add_global_signatures of
// the same view sphere), saved and memory-mapped again, gives recognize_global the same
// hypotheses, bit for bit, as the GlobalModels it was built from.
TEST(GlobalPipeline, LibraryGivesTheHypothesesOfItsModels) {
    REQUIRE_TRAINED(t);
    const pk::testing::TabletopScene scene = three_objects(9);
    pk::LocalTrainingParams lt;
    lt.views.level = 0;
    pk::GlobalTrainingParams gt;
    gt.views = lt.views;
    gt.descriptors = {pk::GlobalDescriptor::kVfh, pk::GlobalDescriptor::kCvfh};
    pk::ModelLibraryBuilder builder(lt);
    std::vector<pk::GlobalModel> models;
    for (std::size_t i = 0; i < t->meshes.size(); ++i) {
        const std::string name = "m" + std::to_string(i);
        const int model = builder.add_mesh(t->meshes[i], name, name + ".ply");
        models.push_back(pk::train_global_models(t->meshes[i], name, gt));
        ASSERT_EQ(builder.add_global_signatures(model, models.back(), gt),
                  static_cast<int>(models.back().views.size()));
    }
    const auto file = std::filesystem::temp_directory_path() / "pointkit_global_library.pkdb";
    pk::save_model_library(builder.build(), file);
    const pk::ModelLibrary lib = pk::load_model_library(file);
    std::filesystem::remove(file);
    ASSERT_TRUE(lib.has_global_models());
    EXPECT_EQ(lib.global_training().model_resolution, gt.model_resolution);
    for (std::size_t m = 0; m < models.size(); ++m) {
        const pk::PointCloud fused = lib.global_model_cloud(m);
        ASSERT_EQ(fused.size(), models[m].cloud.size());
        EXPECT_TRUE(fused.positions == models[m].cloud.positions);
        ASSERT_EQ(fused.normals.size(), models[m].cloud.normals.size());
        EXPECT_EQ(0, std::memcmp(fused.normals.data(), models[m].cloud.normals.data(),
                                 fused.normals.size() * sizeof(Eigen::Vector3f)));  // NaN too
    }
    for (const pk::GlobalDescriptor d : gt.descriptors) {
        const auto expected = pk::recognize_global(scene.cloud, models, {.descriptor = d});
        const auto got = pk::recognize_global(scene.cloud, lib, {.descriptor = d});
        ASSERT_EQ(got.clusters.size(), expected.clusters.size());
        ASSERT_EQ(got.detections.size(), expected.detections.size());
        EXPECT_GE(got.detections.size(), 3u);
        for (std::size_t c = 0; c < got.clusters.size(); ++c) {
            ASSERT_EQ(got.clusters[c].hypotheses.size(), expected.clusters[c].hypotheses.size());
            for (std::size_t h = 0; h < got.clusters[c].hypotheses.size(); ++h) {
                const auto& x = got.clusters[c].hypotheses[h];
                const auto& y = expected.clusters[c].hypotheses[h];
                EXPECT_EQ(x.model, y.model);
                EXPECT_EQ(x.inliers, y.inliers);
                EXPECT_EQ(x.descriptor_distance, y.descriptor_distance);
                EXPECT_TRUE(x.T_scene_model.matrix() == y.T_scene_model.matrix());
                // The library view is the trained view with the same camera pose.
                const auto& tv = models[static_cast<std::size_t>(y.model)]
                                     .views[static_cast<std::size_t>(y.view)];
                EXPECT_EQ(lib.view(static_cast<std::size_t>(x.view)).model, x.model);
                EXPECT_TRUE(lib.view(static_cast<std::size_t>(x.view)).T_model_view.matrix() ==
                            tv.T_model_view.matrix());
            }
        }
    }
    // What the library cannot serve: a descriptor it lacks, other description parameters, a
    // library without fused clouds (descriptor rows only).
    EXPECT_THROW(
        (void)pk::recognize_global(scene.cloud, lib, {.descriptor = pk::GlobalDescriptor::kEsf}),
        pk::IoError);
    pk::GlobalPipelineParams coarse;
    coarse.description.resolution = 0.01f;
    EXPECT_THROW((void)pk::recognize_global(scene.cloud, lib, coarse), pk::IoError);
    EXPECT_EQ(pk::with_library_params(lib, coarse).description.resolution, 0.005f);
    pk::ModelLibraryBuilder rows_only(lt);
    const int model = rows_only.add_mesh(t->meshes[0], "m0", "m0.ply");
    pk::GlobalModel no_cloud = models[0];
    no_cloud.cloud = {};
    (void)rows_only.add_global_signatures(model, no_cloud, gt);
    const pk::ModelLibrary old_style = rows_only.build();
    EXPECT_FALSE(old_style.has_global_models());
    try {
        (void)pk::recognize_global(scene.cloud, old_style);
        FAIL() << "no error for a library without fused clouds";
    } catch (const pk::IoError& e) {
        EXPECT_NE(std::string(e.what()).find("no fused model clouds"), std::string::npos)
            << e.what();
    }
    // Models trained with other global parameters cannot share a library.
    (void)rows_only.add_global_signatures(model, models[0], gt);
    EXPECT_TRUE(rows_only.build().has_global_models());
    pk::GlobalTrainingParams other = gt;
    other.model_resolution = 0.004f;
    EXPECT_THROW(rows_only.set_global_model_cloud(model, models[0].cloud, other),
                 pk::InvalidArgument);
}

// A small fragment: object m0's cluster cut by a 2 cm gap (points removed) 3 cm from its end, so
// its end becomes a cluster of its own. It fits some model surface but covers little of its
// visible side: no detection with the default min_coverage (one with 0), while the two other
// objects are detected with most of their visible side covered.
TEST(GlobalPipeline, SmallFragmentIsNoDetection) {
    REQUIRE_TRAINED(t);
    pk::testing::TabletopScene scene = three_objects(5);
    const auto intact = pk::recognize_global(scene.cloud, t->models);
    const pk::GlobalDetection* m0 = nullptr;
    for (const auto& d : intact.detections)
        if (d.model == 0) m0 = &d;
    ASSERT_NE(m0, nullptr);
    const pk::Indices& points = intact.clusters[static_cast<std::size_t>(m0->cluster)].indices;
    float end = -std::numeric_limits<float>::infinity();
    for (const int i : points)
        end = std::max(end, scene.cloud.positions[static_cast<std::size_t>(i)].x());
    pk::Indices piece;
    for (const int i : points) {
        Eigen::Vector3f& p = scene.cloud.positions[static_cast<std::size_t>(i)];
        if (p.x() > end - 0.03f) {
            piece.push_back(i);
        } else if (p.x() > end - 0.05f) {
            p.setConstant(std::numeric_limits<float>::quiet_NaN());
        }
    }
    ASSERT_GT(piece.size(), 150u);
    const auto all = pk::recognize_global(scene.cloud, t->models, {.min_coverage = 0.0f});
    const auto r = pk::recognize_global(scene.cloud, t->models);
    ASSERT_EQ(all.clusters.size(), r.clusters.size());
    // The piece's cluster: the one holding its points.
    int fragment = -1;
    for (std::size_t c = 0; c < r.clusters.size(); ++c) {
        const auto& ci = r.clusters[c].indices;
        if (std::find(ci.begin(), ci.end(), piece.front()) != ci.end())
            fragment = static_cast<int>(c);
    }
    ASSERT_GE(fragment, 0);
    const auto& f = r.clusters[static_cast<std::size_t>(fragment)];
    EXPECT_LE(f.indices.size(), piece.size());  // a cluster of its own
    ASSERT_FALSE(f.hypotheses.empty());
    const auto& best = f.hypotheses.front();
    std::printf("[ info     ] fragment of %zu points: best %s, score %.2f, coverage %.3f\n",
                f.indices.size(), best.model_name.c_str(), best.score, best.coverage);
    EXPECT_LT(best.coverage, 0.2);
    bool fragment_detected_without = false;
    for (const auto& d : all.detections) fragment_detected_without |= d.cluster == fragment;
    EXPECT_TRUE(fragment_detected_without);  // min_coverage 0: every cluster's best counts
    int others_found = 0;
    for (const auto& d : r.detections) {
        EXPECT_NE(d.cluster, fragment);
        EXPECT_GE(d.coverage, 0.2) << d.model_name;
        for (const auto& obj : scene.objects)
            if (obj.model > 0 && d.model == obj.model &&
                (d.T_scene_model.translation() - obj.T_scene_model.translation()).norm() < 0.005f) {
                ++others_found;
                EXPECT_GT(d.coverage, 0.4) << d.model_name;
            }
    }
    EXPECT_EQ(others_found, 2);
    EXPECT_THROW((void)pk::recognize_global(scene.cloud, t->models, {.min_coverage = 1.5f}),
                 pk::InvalidArgument);
}

TEST(GlobalPipeline, SensorPoseOfTheSceneIsHonoured) {
    REQUIRE_TRAINED(t);
    const pk::testing::TabletopScene scene = three_objects(5);
    // The same frame expressed in the table frame, with the sensor pose recorded in the cloud.
    const pk::PointCloud moved = pk::transform_cloud(scene.cloud, scene.T_table_camera);
    ASSERT_TRUE(moved.sensor_origin.isApprox(scene.T_table_camera.translation()));
    const auto a = pk::recognize_global(scene.cloud, t->models);
    const auto b = pk::recognize_global(moved, t->models);
    ASSERT_EQ(a.detections.size(), b.detections.size());
    for (std::size_t i = 0; i < a.detections.size(); ++i) {
        EXPECT_EQ(a.detections[i].model, b.detections[i].model);
        const pk::PoseDifference diff = pk::pose_difference(
            (scene.T_table_camera * a.detections[i].T_scene_model).cast<double>(),
            b.detections[i].T_scene_model.cast<double>());
        EXPECT_LT(diff.translation, 2e-3);
    }
    // Plane coefficients are in the scene frame: the table is z = 0 there.
    ASSERT_TRUE(b.plane_found);
    EXPECT_NEAR(std::abs(b.plane[2]), 1.0f, 1e-2f);
    EXPECT_NEAR(b.plane[3], 0.0f, 5e-3f);
}

TEST(GlobalPipeline, InvalidInputsGiveClearErrors) {
    REQUIRE_TRAINED(t);
    pk::PointCloud empty;
    EXPECT_THROW((void)pk::recognize_global(empty, t->models), pk::InvalidArgument);
    pk::PointCloud nan;
    nan.positions.assign(10, Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN()));
    nan.width = 10;
    try {
        (void)pk::recognize_global(nan, t->models);
        FAIL() << "no error for an all-NaN scene";
    } catch (const pk::InvalidArgument& e) {
        EXPECT_NE(std::string(e.what()).find("no finite point"), std::string::npos) << e.what();
    }
    const pk::testing::TabletopScene scene = three_objects(5);
    EXPECT_THROW((void)pk::recognize_global(scene.cloud, std::vector<pk::GlobalModel>{}),
                 pk::InvalidArgument);
    EXPECT_THROW((void)pk::recognize_global(scene.cloud, t->models, {.nn = 0}),
                 pk::InvalidArgument);
    EXPECT_THROW((void)pk::recognize_global(scene.cloud, t->models, {.inlier_threshold = 0.0f}),
                 pk::InvalidArgument);
    EXPECT_THROW((void)pk::recognize_global(scene.cloud, t->models, {.min_score = 2.0f}),
                 pk::InvalidArgument);
    // A model trained without the descriptor asked for.
    const pk::GlobalModel vfh_only =
        pk::train_global_models(t->meshes[0], "v", {.views = {.level = 0}});
    const std::vector<pk::GlobalModel> one{vfh_only};
    EXPECT_THROW(
        (void)pk::recognize_global(scene.cloud, one, {.descriptor = pk::GlobalDescriptor::kEsf}),
        pk::InvalidArgument);
    // A model too small to leave 50 points per view after the 5 mm voxel grid (a 1 cm
    // triangle, e.g. a mesh in the wrong unit) is an error naming the model.
    pk::Mesh flat;
    flat.vertices = {{0, 0, 0}, {0.01f, 0, 0}, {0, 0.01f, 0}};
    flat.triangles = {{0, 1, 2}};
    EXPECT_THROW((void)pk::train_global_models(flat, "flat"), pk::InvalidArgument);
    EXPECT_THROW((void)pk::train_global_models(t->meshes[0], "x", {.descriptors = {}}),
                 pk::InvalidArgument);
    EXPECT_THROW((void)pk::global_descriptor_from_string("shot"), pk::InvalidArgument);
    EXPECT_EQ(pk::global_descriptor_from_string("ourcvfh"), pk::GlobalDescriptor::kOurCvfh);
}

TEST(GlobalPipeline, EmptyTableGivesNoDetection) {
    REQUIRE_TRAINED(t);
    const pk::testing::TabletopScene scene = pk::testing::render_tabletop_scene(t->meshes, {}, 3);
    const auto r = pk::recognize_global(scene.cloud, t->models);
    EXPECT_TRUE(r.plane_found);
    EXPECT_TRUE(r.clusters.empty());
    EXPECT_TRUE(r.detections.empty());
}

namespace {

/// A cup: a cylinder of radius r and height h about the model's y axis with a bottom (at
/// y = -h/2) and an open top (its inside is seen from above, as the mug's).
pk::Mesh cylinder_mesh(float r, float h) {
    pk::Mesh m;
    constexpr int kSides = 72;
    for (int i = 0; i < kSides; ++i) {
        const float a = static_cast<float>(2.0 * kPi * i / kSides);
        m.vertices.emplace_back(r * std::cos(a), -h / 2, r * std::sin(a));
        m.vertices.emplace_back(r * std::cos(a), h / 2, r * std::sin(a));
    }
    const int bottom = static_cast<int>(m.vertices.size());
    m.vertices.emplace_back(0.0f, -h / 2, 0.0f);
    for (int i = 0; i < kSides; ++i) {
        const int a = 2 * i, b = 2 * ((i + 1) % kSides);
        m.triangles.emplace_back(a, a + 1, b + 1);
        m.triangles.emplace_back(a, b + 1, b);
        m.triangles.emplace_back(bottom, a, b);
    }
    return m;
}

/// A closed box of half extents (a, b, c).
pk::Mesh box_mesh(float a, float b, float c) {
    pk::Mesh m;
    for (int i = 0; i < 8; ++i)
        m.vertices.emplace_back((i & 1) ? a : -a, (i & 2) ? b : -b, (i & 4) ? c : -c);
    const int faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                             {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& f : faces) {
        m.triangles.emplace_back(f[0], f[1], f[2]);
        m.triangles.emplace_back(f[0], f[2], f[3]);
    }
    return m;
}

}  // namespace

TEST(GlobalPipeline, RealStereoMugSceneWithACadCylinder) {
    // PCL's stereo scan of a mug on a table. There is no mesh of that mug, so its "CAD model" is
    // a cylinder with the radius and height of a cylinder fitted to the mug's cluster (the handle
    // left out), next to a distractor box of the same size. The pipeline must pick the cylinder
    // for the mug and place it on the fitted cylinder.
    POINTKIT_REQUIRE_DATA("pcl-test/table_scene_mug_stereo_textured.pcd");
    const pk::PointCloud scene = pk::read_point_cloud(
        pk::testing::data_path("pcl-test/table_scene_mug_stereo_textured.pcd"));
    const pk::TabletopResult seg = pk::segment_tabletop(scene);
    ASSERT_TRUE(seg.success);
    ASSERT_FALSE(seg.clusters.empty());
    const pk::PointCloud mug =
        pk::with_normals(pk::select(scene, seg.clusters[0]),
                         {.radius = 0.01f, .viewpoint = Eigen::Vector3f::Zero()});
    const pk::SacResult cyl =
        pk::fit_cylinder(mug, {.distance_threshold = 0.005f, .radius_max = 0.1f});
    ASSERT_TRUE(cyl.success);
    const Eigen::Vector3f p0 = cyl.coefficients.segment<3>(0);
    const Eigen::Vector3f axis = cyl.coefficients.segment<3>(3).normalized();
    const float radius = cyl.coefficients[6];
    float lo = 1e9f, hi = -1e9f;
    for (const int i : cyl.inliers) {
        const float s = (mug.positions[static_cast<std::size_t>(i)] - p0).dot(axis);
        lo = std::min(lo, s);
        hi = std::max(hi, s);
    }
    const float height = hi - lo;
    std::printf("[ info     ] mug: %zu points, fitted cylinder r %.1f mm, h %.1f mm\n",
                seg.clusters[0].size(), radius * 1000.0f, height * 1000.0f);
    ASSERT_GT(radius, 0.02f);
    ASSERT_LT(radius, 0.08f);
    std::vector<pk::GlobalModel> models;
    models.push_back(pk::train_global_models(cylinder_mesh(radius, height), "cylinder"));
    models.push_back(pk::train_global_models(box_mesh(radius, height / 2, radius), "box"));
    const pk::GlobalPipelineResult r = pk::recognize_global(scene, models, {.min_score = 0.0f});
    ASSERT_FALSE(r.clusters.empty());
    ASSERT_FALSE(r.clusters[0].hypotheses.empty());
    for (std::size_t k = 0; k < std::min<std::size_t>(6, r.clusters[0].hypotheses.size()); ++k) {
        const auto& h = r.clusters[0].hypotheses[k];
        std::printf("[ info     ] mug rank %zu: %s view %d, %d inliers, L1 %.1f\n", k,
                    h.model_name.c_str(), h.view, h.inliers, h.descriptor_distance);
    }
    const pk::GlobalDetection& d = r.clusters[0].hypotheses[0];
    const Eigen::Vector3f model_axis = d.T_scene_model.linear() * Eigen::Vector3f::UnitY();
    const double axis_deg = std::acos(std::min(1.0f, std::abs(model_axis.dot(axis)))) * 180.0 / kPi;
    const Eigen::Vector3f centre = d.T_scene_model.translation();
    const float off_axis = ((centre - p0) - (centre - p0).dot(axis) * axis).norm();
    std::printf(
        "[ info     ] mug: best %s, score %.2f (%d inliers), axis %.2f deg, centre %.1f mm "
        "off the fitted axis\n",
        d.model_name.c_str(), d.score, d.inliers, axis_deg, off_axis * 1000.0f);
    EXPECT_EQ(d.model_name, "cylinder");
    EXPECT_LT(axis_deg, 5.0);
    EXPECT_LT(off_axis, 0.005f);
}
