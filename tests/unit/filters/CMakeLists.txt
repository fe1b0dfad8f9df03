# SPDX-License-Identifier: BSD-3-Clause
pointkit_add_test(test_filters SOURCES test_voxel_filters.cpp test_selection_filters.cpp
                  test_outlier_removal.cpp test_moving_least_squares.cpp LIBS pointkit::filters)
