// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// k-NN classification of segmented objects by global descriptors, with the protocol of Aldoma
/// et al., "Point Cloud Library: Three-Dimensional Object Recognition and 6 DoF Pose
/// Estimation", IEEE RAM 2012 (section "Classification"): statistical outlier removal (50
/// neighbours, 3 sigma), a 5 mm voxel grid, normals within 2 cm, then the nearest training
/// views by L1 distance (for CVFH / OUR-CVFH, the smallest distance between any row of the
/// query and any row of a training view), evaluated with leave-one-object-out partitions.

#include <span>
#include <string>
#include <vector>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/recognition/global_pipeline.hpp"

namespace pointkit {

/// Parameters of the classifier (the paper's protocol by default).
struct ClassificationParams {
    GlobalDescriptor descriptor = GlobalDescriptor::kVfh;
    int k = 1;  ///< nearest training views that vote (majority; ties: the nearest wins)
    bool remove_outliers = true;  ///< statistical outlier removal first
    int outlier_k = 50;           ///< its neighbours (the paper's 50)
    double outlier_stddev = 3.0;  ///< its threshold in standard deviations (the paper's 3)
    /// Voxel grid (5 mm) and normal radius (2 cm) of the paper, and each descriptor's parameters.
    GlobalDescriptionParams description = {};
    int threads = 0;  ///< 0 = default; results never depend on it
};

/// One labelled view of an object.
struct ClassificationSample {
    std::string label;   ///< the class (e.g. "mug")
    std::string object;  ///< the object instance (leave-one-object-out holds out all its views)
    PointCloud cloud;    ///< the segmented object, sensor at cloud.sensor_origin
};

/// The signature of one view under the protocol: outlier removal (skipped when the view has
/// outlier_k points or fewer), then describe_global in the sensor's frame.
/// @throws InvalidArgument for a bad parameter or a view without finite points.
[[nodiscard]] GlobalSignature describe_for_classification(const PointCloud& cloud,
                                                          const ClassificationParams& params = {});

/// Distance between two signatures: the smallest L1 distance over pairs of valid rows
/// (+infinity when either has none).
[[nodiscard]] double signature_distance(const GlobalSignature& a, const GlobalSignature& b);

/// The training set: one signature per sample.
struct GlobalClassifier {
    GlobalDescriptor descriptor = GlobalDescriptor::kVfh;
    std::vector<std::string> labels;   ///< per training view
    std::vector<std::string> objects;  ///< per training view
    std::vector<GlobalSignature> signatures;
};

/// Describes every sample (in parallel; identical for any thread count).
/// @throws InvalidArgument as describe_for_classification, naming the sample.
[[nodiscard]] GlobalClassifier train_classifier(std::span<const ClassificationSample> samples,
                                                const ClassificationParams& params = {});

/// A query's class.
struct Classification {
    std::string label;      ///< empty when no training view is usable
    int nearest = -1;       ///< index of the nearest training view
    double distance = 0.0;  ///< its distance
    int votes = 0;          ///< votes for `label` among the k nearest
};

/// Classifies `query` (a signature from describe_for_classification) by its params.k nearest
/// training views, ignoring the views of `exclude_object` (non-empty: leave-one-object-out).
[[nodiscard]] Classification classify(const GlobalSignature& query,
                                      const GlobalClassifier& classifier,
                                      const ClassificationParams& params = {},
                                      const std::string& exclude_object = {});

/// Accuracy of a classification experiment.
struct ClassificationEvaluation {
    std::size_t correct = 0;
    std::size_t total = 0;
    [[nodiscard]] double accuracy() const {
        return total > 0 ? static_cast<double>(correct) / static_cast<double>(total) : 0.0;
    }
    std::vector<Classification> predictions;  ///< per test sample
};

/// Leave-one-object-out: each sample is classified by the views of every other object.
/// (Needs at least two objects per class to be meaningful: a class with one object has no
/// training view left when it is held out.)
[[nodiscard]] ClassificationEvaluation evaluate_leave_one_object_out(
    std::span<const ClassificationSample> samples, const ClassificationParams& params = {});

/// A fixed split: `test` classified by `train`.
[[nodiscard]] ClassificationEvaluation evaluate_split(std::span<const ClassificationSample> train,
                                                      std::span<const ClassificationSample> test,
                                                      const ClassificationParams& params = {});

}  // namespace pointkit
