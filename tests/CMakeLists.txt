# SPDX-License-Identifier: BSD-3-Clause
find_package(GTest REQUIRED)
include(GoogleTest)

# Real data lives next to the project (../shared/data); tests that need it skip when it is absent.
set(POINTKIT_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "Shared real data folder")

add_library(pointkit_test_support INTERFACE)
target_include_directories(pointkit_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_compile_definitions(pointkit_test_support INTERFACE
  POINTKIT_DATA_DIR="${POINTKIT_DATA_DIR}")
target_link_libraries(pointkit_test_support INTERFACE GTest::gtest GTest::gtest_main)

# pointkit_add_test(<name> SOURCES ... LIBS ...): one GoogleTest executable, tests discovered by ctest.
function(pointkit_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} pointkit_test_support)
  pointkit_warnings(${name})
  if(NOT ARG_LABELS)
    set(ARG_LABELS unit)
  endif()
  # NO_PRETTY_VALUES: a parameterised case is named by its index or its INSTANTIATE_TEST_SUITE_P
  # name generator (tests/support/param_names.hpp), never by the bytes gtest prints for it.
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 NO_PRETTY_VALUES PROPERTIES LABELS "${ARG_LABELS}")
endfunction()

add_subdirectory(unit)
if(POINTKIT_BUILD_PARITY)
  add_subdirectory(parity)
endif()
if(POINTKIT_BUILD_APPS)
  add_subdirectory(cli)
endif()

# find_package(pointkit) works for a downstream project after `cmake --install`.
add_test(NAME install_find_package
         COMMAND ${CMAKE_COMMAND} -DBINARY_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/install/run_install_test.cmake)
set_tests_properties(install_find_package PROPERTIES LABELS "install" TIMEOUT 600)
