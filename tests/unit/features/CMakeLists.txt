# SPDX-License-Identifier: BSD-3-Clause
pointkit_add_test(test_features SOURCES test_normals.cpp test_integral_image_normals.cpp test_fpfh.cpp LIBS pointkit::features)
