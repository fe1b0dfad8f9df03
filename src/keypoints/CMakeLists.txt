# SPDX-License-Identifier: BSD-3-Clause
# One source file per detector; every .cpp in this folder belongs to the module.
file(GLOB POINTKIT_KEYPOINTS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
pointkit_module(keypoints SOURCES ${POINTKIT_KEYPOINTS_SOURCES}
                PUBLIC_DEPS pointkit::core pointkit::search pointkit::features)
