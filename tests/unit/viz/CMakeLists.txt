# SPDX-License-Identifier: BSD-3-Clause
file(GLOB POINTKIT_VIZ_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
pointkit_add_test(test_viz SOURCES ${POINTKIT_VIZ_TESTS} LIBS pointkit::viz)
