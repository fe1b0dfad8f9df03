# SPDX-License-Identifier: BSD-3-Clause
# Side-by-side benchmarks against PCL 1.13 and Open3D 0.16 (built only when both are found).
find_package(PCL 1.13 QUIET COMPONENTS common io kdtree search features filters segmentation
             registration surface keypoints recognition)
find_package(Open3D QUIET)
find_package(CLI11 QUIET)
if(NOT PCL_FOUND OR NOT Open3D_FOUND OR NOT CLI11_FOUND)
  message(STATUS "pointkit: PCL, Open3D or CLI11 not found, benchmarks disabled")
  return()
endif()
if(NOT DEFINED POINTKIT_DATA_DIR)
  set(POINTKIT_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data")
endif()

# One bench_<group>.cpp per group of cases (each registers itself with the harness in bench_main.cpp).
file(GLOB POINTKIT_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
add_executable(pointkit_bench ${POINTKIT_BENCH_SOURCES})
target_include_directories(pointkit_bench SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(pointkit_bench PRIVATE ${PCL_DEFINITIONS})
# The data folder is compiled into bench_main.cpp only, so the other objects do not depend on where
# the clone is (ccache shares them between clones).
set_source_files_properties(bench_main.cpp PROPERTIES
  COMPILE_DEFINITIONS POINTKIT_DATA_DIR="${POINTKIT_DATA_DIR}")
target_link_libraries(pointkit_bench PRIVATE ${POINTKIT_ALL_MODULES} ${PCL_LIBRARIES} Open3D::Open3D CLI11::CLI11 fmt::fmt)
pointkit_warnings(pointkit_bench)
target_compile_options(pointkit_bench PRIVATE -Wno-shadow -Wno-null-dereference -Wno-pedantic
                                              -Wno-deprecated-declarations -Wno-cast-align)
