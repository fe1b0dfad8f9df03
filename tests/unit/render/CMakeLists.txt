# SPDX-License-Identifier: BSD-3-Clause
# Every test_*.cpp in this folder belongs to the render test executable.
file(GLOB POINTKIT_RENDER_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
pointkit_add_test(test_render SOURCES ${POINTKIT_RENDER_TESTS}
                  LIBS pointkit::render pointkit::io pointkit::search)
