# SPDX-License-Identifier: BSD-3-Clause
# Every test_*.cpp in this folder belongs to the surface test executable.
file(GLOB POINTKIT_SURFACE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
pointkit_add_test(test_surface SOURCES ${POINTKIT_SURFACE_TESTS} LIBS pointkit::surface pointkit::io)
