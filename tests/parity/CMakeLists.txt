# SPDX-License-Identifier: BSD-3-Clause
# Parity suite: pointkit against PCL 1.13 (and Open3D 0.16) on the same input. Built only when the
# oracles are found; the library itself never includes or links them.
find_package(PCL 1.13 QUIET COMPONENTS common io kdtree search features filters segmentation
             registration surface keypoints)
find_package(Open3D QUIET)
if(NOT PCL_FOUND)
  message(STATUS "pointkit: PCL not found, parity suite disabled")
  return()
endif()
message(STATUS "pointkit: parity suite against PCL ${PCL_VERSION}"
        " and Open3D ${Open3D_VERSION}")

add_library(pointkit_oracles INTERFACE)
target_include_directories(pointkit_oracles SYSTEM INTERFACE ${PCL_INCLUDE_DIRS})
target_link_libraries(pointkit_oracles INTERFACE ${PCL_LIBRARIES})
target_compile_definitions(pointkit_oracles INTERFACE ${PCL_DEFINITIONS})
if(Open3D_FOUND)
  target_link_libraries(pointkit_oracles INTERFACE Open3D::Open3D)
  target_compile_definitions(pointkit_oracles INTERFACE POINTKIT_HAVE_OPEN3D=1)
endif()

# pointkit_add_parity_test(<name> SOURCES ... LIBS ...)
function(pointkit_add_parity_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  pointkit_add_test(${name} SOURCES ${ARG_SOURCES} LIBS ${ARG_LIBS} pointkit_oracles LABELS parity)
  # PCL and Open3D headers trigger warnings we do not own.
  target_compile_options(${name} PRIVATE -Wno-shadow -Wno-null-dereference -Wno-pedantic
                                         -Wno-deprecated-declarations -Wno-cast-align)
endfunction()

pointkit_add_parity_test(parity_smoke SOURCES test_oracles_link.cpp LIBS pointkit::core)
pointkit_add_parity_test(parity_filters SOURCES test_filters_parity.cpp LIBS pointkit::filters pointkit::io)
pointkit_add_parity_test(parity_io SOURCES test_io_parity.cpp LIBS pointkit::io)
pointkit_add_parity_test(parity_normals SOURCES test_normals_parity.cpp LIBS pointkit::features)
pointkit_add_parity_test(parity_segmentation SOURCES test_segmentation_parity.cpp LIBS pointkit::segmentation pointkit::io)
pointkit_add_parity_test(parity_integral_normals SOURCES test_integral_image_normals_parity.cpp LIBS pointkit::features pointkit::io)
pointkit_add_parity_test(parity_mls SOURCES test_mls_parity.cpp LIBS pointkit::filters pointkit::io)
pointkit_add_parity_test(parity_fpfh SOURCES test_fpfh_parity.cpp LIBS pointkit::features pointkit::io)

# Further parity tests live in <area>.cmake fragments next to this file (one per capability), so
# adding one does not touch this list.
file(GLOB POINTKIT_PARITY_FRAGMENTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(fragment IN LISTS POINTKIT_PARITY_FRAGMENTS)
  include(${fragment})
endforeach()
