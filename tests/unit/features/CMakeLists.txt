# SPDX-License-Identifier: BSD-3-Clause
# Every test_*.cpp in this folder belongs to the features test executable.
file(GLOB POINTKIT_FEATURES_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
pointkit_add_test(test_features SOURCES ${POINTKIT_FEATURES_TESTS} LIBS pointkit::features)
