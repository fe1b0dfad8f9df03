// SPDX-License-Identifier: BSD-3-Clause
// pointkit classify: PCL's ISM tutorial views (five classes, one training and one test view
// each, millimetres), accuracy on the test views and leave-one-object-out; bad inputs.

#include <gtest/gtest.h>

#include <string>

#include <nlohmann/json.hpp>

#include "cli_run.hpp"
#include "test_data.hpp"

namespace pointkit {
namespace {

using testing::run_cli;
using testing::scratch;

std::string ism(const std::string& kind, const std::string& name) {
    return pointkit::testing::data_path("pcl-tutorials/ism/ism_" + kind + "_" + name + ".pcd")
        .string();
}

TEST(CliClassify, IsmTestViewsAndLeaveOneObjectOut) {
    const std::vector<std::string> classes{"cat", "horse", "lioness", "michael", "wolf"};
    for (const auto& c : classes) {
        POINTKIT_REQUIRE_DATA("pcl-tutorials/ism/ism_train_" + c + ".pcd");
        POINTKIT_REQUIRE_DATA("pcl-tutorials/ism/ism_test_" + c + ".pcd");
    }
    std::string args;
    for (const auto& c : classes)
        args += " --train '" + c + "=" + ism("train", c) + "' --test '" + c + "=" + ism("test", c) +
                "'";
    const auto out = scratch() / "classify.json";
    const auto r =
        run_cli("classify --scale 0.001 --descriptor esf" + args + " '" + ism("test", "horse") +
                "' --leave-one-object-out -o '" + out.string() + "'");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("esf: test accuracy"), std::string::npos) << r.out;
    const auto j = nlohmann::json::parse(testing::slurp(out));
    ASSERT_EQ(j["runs"].size(), 1u);
    const auto& run = j["runs"][0];
    EXPECT_EQ(run["descriptor"], "esf");
    EXPECT_GE(run["test_accuracy"].get<double>(), 0.6);  // chance: 0.2
    ASSERT_EQ(run["queries"].size(), 1u);
    EXPECT_EQ(run["queries"][0]["predicted"], "horse");
    // One object per class: holding it out leaves its class without training views.
    EXPECT_EQ(run["leave_one_object_out_accuracy"].get<double>(), 0.0);
}

TEST(CliClassify, BadInputsExitTwo) {
    const auto no_train = run_cli("classify /nonexistent.pcd");
    EXPECT_EQ(no_train.code, 2);
    const auto bad_spec = run_cli("classify --train nolabel.pcd --leave-one-object-out");
    EXPECT_EQ(bad_spec.code, 2);
    EXPECT_NE(bad_spec.err.find("LABEL=FILE"), std::string::npos) << bad_spec.err;
    POINTKIT_REQUIRE_DATA("pcl-tutorials/ism/ism_train_cat.pcd");
    const auto nothing = run_cli("classify --train 'cat=" + ism("train", "cat") + "'");
    EXPECT_EQ(nothing.code, 2);
    EXPECT_NE(nothing.err.find("nothing to classify"), std::string::npos) << nothing.err;
}

}  // namespace
}  // namespace pointkit
