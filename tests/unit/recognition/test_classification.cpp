// SPDX-License-Identifier: BSD-3-Clause
// k-NN classification by global descriptors with the paper's protocol: leave-one-object-out on
// rendered views of two classes with two objects each, the votes, and PCL's ISM tutorial views
// (the accuracy table of docs/recognition.md).
#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/recognition/classification.hpp"
#include "pointkit/render/icosphere.hpp"
#include "pointkit/render/view_sphere.hpp"
#include "test_data.hpp"

namespace pk = pointkit;

namespace {

pk::Mesh ellipsoid(float a, float b, float c) {
    pk::Mesh m = pk::make_icosphere(3, 1.0f, Eigen::Vector3f::Zero());
    for (auto& v : m.vertices) v = v.cwiseProduct(Eigen::Vector3f(a, b, c));
    return m;
}

pk::Mesh box(float a, float b, float c) {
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

/// Every fourth view of the 20 of a level-0 view sphere, in the view camera's frame.
void add_views(std::vector<pk::ClassificationSample>& out, const pk::Mesh& mesh,
               const std::string& label, const std::string& object) {
    const pk::ViewSphereResult r = pk::render_view_sphere(mesh, {.level = 0});
    for (std::size_t i = 0; i < r.views.size(); i += 4)
        out.push_back({label, object, r.views[i].cloud});
}

std::vector<pk::ClassificationSample> two_classes() {
    std::vector<pk::ClassificationSample> s;
    add_views(s, ellipsoid(0.10f, 0.07f, 0.05f), "ellipsoid", "e1");
    add_views(s, ellipsoid(0.08f, 0.06f, 0.06f), "ellipsoid", "e2");
    add_views(s, box(0.10f, 0.06f, 0.05f), "box", "b1");
    add_views(s, box(0.08f, 0.07f, 0.05f), "box", "b2");
    return s;
}

}  // namespace

TEST(Classification, LeaveOneObjectOutSeparatesBoxesFromEllipsoids) {
    const std::vector<pk::ClassificationSample> s = two_classes();
    for (const pk::GlobalDescriptor d : {pk::GlobalDescriptor::kVfh, pk::GlobalDescriptor::kEsf}) {
        const pk::ClassificationEvaluation e =
            pk::evaluate_leave_one_object_out(s, {.descriptor = d});
        EXPECT_EQ(e.total, s.size());
        std::printf("[ info     ] %s: %zu / %zu\n", std::string(pk::to_string(d)).c_str(),
                    e.correct, e.total);
        EXPECT_GE(e.accuracy(), 0.9) << pk::to_string(d);
        // The nearest view never belongs to the held-out object.
        for (std::size_t i = 0; i < s.size(); ++i) {
            ASSERT_GE(e.predictions[i].nearest, 0);
            EXPECT_NE(s[static_cast<std::size_t>(e.predictions[i].nearest)].object, s[i].object);
        }
    }
}

TEST(Classification, VotesAndThreads) {
    const std::vector<pk::ClassificationSample> s = two_classes();
    const pk::GlobalClassifier a = pk::train_classifier(s, {.threads = 1});
    const pk::GlobalClassifier b = pk::train_classifier(s, {.threads = 2});
    ASSERT_EQ(a.signatures.size(), b.signatures.size());
    for (std::size_t i = 0; i < a.signatures.size(); ++i)
        EXPECT_EQ(a.signatures[i].rows.data, b.signatures[i].rows.data);
    // A training view classifies as itself (distance 0) with k = 1, and with k = 3 the majority
    // of its 3 nearest views of its own object decide.
    const pk::Classification self = pk::classify(a.signatures[0], a);
    EXPECT_EQ(self.nearest, 0);
    EXPECT_EQ(self.distance, 0.0);
    EXPECT_EQ(self.label, "ellipsoid");
    const pk::Classification three = pk::classify(a.signatures[0], a, {.k = 3});
    EXPECT_EQ(three.label, "ellipsoid");
    EXPECT_GE(three.votes, 2);
    // Mismatched descriptors and bad parameters are errors.
    const pk::GlobalClassifier esf =
        pk::train_classifier(s, {.descriptor = pk::GlobalDescriptor::kEsf});
    EXPECT_THROW((void)pk::classify(a.signatures[0], esf), pk::InvalidArgument);
    EXPECT_THROW((void)pk::classify(a.signatures[0], a, {.k = 0}), pk::InvalidArgument);
    pk::PointCloud empty;
    EXPECT_THROW((void)pk::describe_for_classification(empty), pk::InvalidArgument);
}

TEST(Classification, IsmTutorialViews) {
    const std::vector<std::string> classes{"cat", "horse", "lioness", "michael", "wolf"};
    for (const auto& c : classes) {
        POINTKIT_REQUIRE_DATA("pcl-tutorials/ism/ism_train_" + c + ".pcd");
        POINTKIT_REQUIRE_DATA("pcl-tutorials/ism/ism_test_" + c + ".pcd");
    }
    std::vector<pk::ClassificationSample> train, test;
    for (const auto& c : classes) {
        for (const char* kind : {"train", "test"}) {
            pk::PointCloud cloud = pk::read_point_cloud(pk::testing::data_path(
                "pcl-tutorials/ism/ism_" + std::string(kind) + "_" + c + ".pcd"));
            for (auto& p : cloud.positions) p *= 0.001f;  // millimetres
            cloud.normals.clear();
            (std::string(kind) == "train" ? train : test).push_back({c, c, std::move(cloud)});
        }
    }
    std::printf(
        "| descriptor | correct (of 5) | predicted for cat, horse, lioness, michael, wolf |\n");
    int best = 0;
    for (const pk::GlobalDescriptor d : pk::all_global_descriptors()) {
        const pk::ClassificationEvaluation e = pk::evaluate_split(train, test, {.descriptor = d});
        std::string predicted;
        for (const auto& p : e.predictions) predicted += (predicted.empty() ? "" : ", ") + p.label;
        std::printf("| %s | %zu | %s |\n", std::string(pk::to_string(d)).c_str(), e.correct,
                    predicted.c_str());
        best = std::max(best, static_cast<int>(e.correct));
    }
    EXPECT_GE(best, 3);  // chance is 1 in 5
}
