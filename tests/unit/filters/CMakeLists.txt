# SPDX-License-Identifier: BSD-3-Clause
pointkit_add_test(test_filters SOURCES test_voxel_filters.cpp test_selection_filters.cpp
                  test_outlier_removal.cpp LIBS pointkit::filters)
