# SPDX-License-Identifier: BSD-3-Clause
# One source file per algorithm; every .cpp in this folder belongs to the module.
file(GLOB POINTKIT_RECOGNITION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
pointkit_module(recognition SOURCES ${POINTKIT_RECOGNITION_SOURCES}
                PUBLIC_DEPS pointkit::core pointkit::search pointkit::features pointkit::keypoints
                            pointkit::filters pointkit::segmentation pointkit::render
                            pointkit::registration)
