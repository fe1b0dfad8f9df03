# SPDX-License-Identifier: BSD-3-Clause
find_package(GTest REQUIRED)
include(GoogleTest)

# Real data lives next to the project (../shared/data); tests that need it skip when it is absent.
set(POINTKIT_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "Shared real data folder")

# Paths configured per build (data folder, CLI binary) live in one source file each, never in a
# compile definition of every test: the objects then stay identical between clones and worktrees,
# and ccache shares them.
add_library(pointkit_test_support STATIC support/test_data.cpp)
target_include_directories(pointkit_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
set_source_files_properties(support/test_data.cpp PROPERTIES
  COMPILE_DEFINITIONS POINTKIT_DATA_DIR="${POINTKIT_DATA_DIR}")
target_link_libraries(pointkit_test_support PUBLIC GTest::gtest GTest::gtest_main)
pointkit_warnings(pointkit_test_support)
if(TARGET pointkit_cli)
  # pointkit::testing::cli_binary() for the CLI tests and the parity tests that run the tool.
  add_library(pointkit_cli_locator STATIC cli/cli_binary.cpp)
  target_include_directories(pointkit_cli_locator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cli)
  target_compile_definitions(pointkit_cli_locator PRIVATE POINTKIT_CLI="$<TARGET_FILE:pointkit_cli>")
  target_link_libraries(pointkit_cli_locator PUBLIC pointkit_test_support)
  pointkit_warnings(pointkit_cli_locator)
  add_dependencies(pointkit_cli_locator pointkit_cli)
endif()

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
