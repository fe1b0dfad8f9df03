# SPDX-License-Identifier: BSD-3-Clause
# Every test_*.cpp in this folder belongs to the keypoints test executable.
file(GLOB POINTKIT_KEYPOINTS_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
pointkit_add_test(test_keypoints SOURCES ${POINTKIT_KEYPOINTS_TESTS} LIBS pointkit::keypoints)
