// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Shared by the 3DSC / USC / spin image / RIFT parity tests: the two inputs (bun0.pcd with its
// stored normals; the milk model with pointkit normals copied to PCL) and the row comparison
// (relative L1 <= 1e-3 for >= 99% of rows, NaN in the same rows).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include "pointkit/features/descriptor_result.hpp"
#include "pointkit/features/normals.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "test_data.hpp"

namespace pointkit::parity {

inline constexpr double kMaxRelativeL1 = 1e-3;
inline constexpr double kMinAgreeing = 0.99;

struct Input {
    pcl::PointCloud<pcl::PointXYZ>::Ptr xyz{new pcl::PointCloud<pcl::PointXYZ>};
    pcl::PointCloud<pcl::Normal>::Ptr normals{new pcl::PointCloud<pcl::Normal>};
    PointCloud cloud;
};

/// bun0.pcd: 397 points with PCL-computed normals, read by PCL and copied to pointkit.
inline Input load_bunny() {
    pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
    Input in;
    const std::string path = testing::data_path("pcl-test/bun0.pcd").string();
    EXPECT_EQ(pcl::io::loadPCDFile(path, *in.xyz), 0);
    EXPECT_EQ(pcl::io::loadPCDFile(path, *in.normals), 0);
    for (std::size_t i = 0; i < in.xyz->size(); ++i) {
        const auto& p = (*in.xyz)[i];
        const auto& n = (*in.normals)[i];
        in.cloud.positions.emplace_back(p.x, p.y, p.z);
        in.cloud.normals.emplace_back(n.normal_x, n.normal_y, n.normal_z);
    }
    in.cloud.width = static_cast<uint32_t>(in.cloud.positions.size());
    return in;
}

/// The milk model (13,704 points); normals (radius 10 mm) by pointkit, copied to PCL.
inline Input load_milk() {
    pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
    Input in;
    in.cloud =
        with_normals(read_point_cloud(testing::data_path("pcl-test/milk.pcd")), {.radius = 0.01f});
    for (std::size_t i = 0; i < in.cloud.size(); ++i) {
        in.xyz->push_back(pcl::PointXYZ(in.cloud.positions[i].x(), in.cloud.positions[i].y(),
                                        in.cloud.positions[i].z()));
        pcl::Normal n;
        n.normal_x = in.cloud.normals[i].x();
        n.normal_y = in.cloud.normals[i].y();
        n.normal_z = in.cloud.normals[i].z();
        in.normals->push_back(n);
    }
    return in;
}

struct Comparison {
    std::size_t rows = 0, compared = 0, agreeing = 0, nan_mismatch = 0;
    double worst_agreeing = 0.0;  ///< largest relative L1 among agreeing rows
    double worst = 0.0;           ///< largest relative L1 of all compared rows
    std::vector<std::size_t> disagreeing;
};

/// Compares row i of `got` with values(i) (dim floats of PCL's output); prints one summary line
/// and checks NaN rows and the 99% / 1e-3 criterion.
template <typename Values>
Comparison compare_rows(std::size_t rows, Values values, const DescriptorResult& got, int dim,
                        const std::string& label, bool expect = true) {
    Comparison c;
    c.rows = rows;
    EXPECT_EQ(rows, got.descriptors.rows()) << label;
    EXPECT_EQ(got.descriptors.dim, dim) << label;
    for (std::size_t i = 0; i < rows && i < got.descriptors.rows(); ++i) {
        const float* h = values(i);
        const bool ref_nan = !std::isfinite(h[0]);
        const bool got_nan = !got.descriptors.is_valid(i);
        if (ref_nan != got_nan) {
            ++c.nan_mismatch;
            continue;
        }
        if (ref_nan) continue;
        const auto row = got.descriptors.row(i);
        double diff = 0.0;
        double norm = 0.0;
        for (int d = 0; d < dim; ++d) {
            diff += std::fabs(static_cast<double>(row[static_cast<std::size_t>(d)]) - h[d]);
            norm += std::fabs(static_cast<double>(h[d]));
        }
        const double rel = norm > 0.0 ? diff / norm : diff;
        ++c.compared;
        c.worst = std::max(c.worst, rel);
        if (rel <= kMaxRelativeL1) {
            ++c.agreeing;
            c.worst_agreeing = std::max(c.worst_agreeing, rel);
        } else {
            c.disagreeing.push_back(i);
        }
    }
    std::printf(
        "%s: %zu rows, %zu compared, %zu within 1e-3 (%.4f), worst agreeing rel L1 %.3g, worst "
        "%.3g, %zu NaN mismatches\n",
        label.c_str(), rows, c.compared, c.agreeing,
        c.compared ? static_cast<double>(c.agreeing) / static_cast<double>(c.compared) : 1.0,
        c.worst_agreeing, c.worst, c.nan_mismatch);
    if (expect) {
        EXPECT_EQ(c.nan_mismatch, 0u) << label;
        EXPECT_GE(static_cast<double>(c.agreeing), kMinAgreeing * static_cast<double>(c.compared))
            << label;
    }
    return c;
}

}  // namespace pointkit::parity
