# SPDX-License-Identifier: BSD-3-Clause
# One source file per algorithm; every .cpp in this folder belongs to the module.
file(GLOB POINTKIT_RECOGNITION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
find_package(nlohmann_json 3 REQUIRED)  # the model library's header (JSON)
pointkit_module(recognition SOURCES ${POINTKIT_RECOGNITION_SOURCES}
                PUBLIC_DEPS pointkit::core pointkit::search pointkit::features pointkit::keypoints
                            pointkit::filters pointkit::segmentation pointkit::render
                            pointkit::registration pointkit::io
                PRIVATE_DEPS nlohmann_json::nlohmann_json)
