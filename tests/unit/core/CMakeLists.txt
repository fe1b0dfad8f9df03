# SPDX-License-Identifier: BSD-3-Clause
pointkit_add_test(test_core SOURCES test_point_cloud.cpp test_parallel.cpp test_transforms.cpp
                  test_scratch_memory.cpp LIBS pointkit::core)
# test_scratch_memory.cpp tests a detail header of the module.
target_include_directories(test_core PRIVATE ${PROJECT_SOURCE_DIR}/src)
