# SPDX-License-Identifier: BSD-3-Clause
pointkit_add_test(test_core SOURCES test_point_cloud.cpp test_parallel.cpp test_transforms.cpp
                  LIBS pointkit::core)
