# SPDX-License-Identifier: BSD-3-Clause
cmake_minimum_required(VERSION 3.22)
# C is enabled because Debian's PCL config pulls in VTK's MPI target, which needs it.
project(pointkit VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(POINTKIT_BUILD_TESTS "Build unit tests" ON)
option(POINTKIT_BUILD_PARITY "Build the parity suite against PCL/Open3D when they are found" ON)
option(POINTKIT_BUILD_BENCH "Build the side-by-side benchmarks when PCL/Open3D are found" ON)
option(POINTKIT_BUILD_APPS "Build the pointkit command-line tool" ON)
option(POINTKIT_BUILD_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(POINTKIT_WERROR "Treat warnings as errors" OFF)
option(POINTKIT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  # Paths under the source tree are hashed relative to it, so every clone and worktree of pointkit
  # shares one cache (unless the user's own CCACHE_BASEDIR already says otherwise).
  if(DEFINED ENV{CCACHE_BASEDIR})
    set(POINTKIT_CCACHE ${CCACHE_PROGRAM})
  else()
    set(POINTKIT_CCACHE ${CMAKE_COMMAND} -E env CCACHE_BASEDIR=${PROJECT_SOURCE_DIR} ${CCACHE_PROGRAM})
  endif()
  set(CMAKE_C_COMPILER_LAUNCHER ${POINTKIT_CCACHE})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${POINTKIT_CCACHE})
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)
include(PointkitWarnings)

if(POINTKIT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(nanoflann REQUIRED)
find_package(fmt REQUIRED)
find_path(LZF_INCLUDE_DIR NAMES lzf.h PATH_SUFFIXES liblzf REQUIRED)
find_library(LZF_LIBRARY NAMES lzf REQUIRED)

add_subdirectory(src)

if(POINTKIT_BUILD_APPS)
  add_subdirectory(apps)
endif()

if(POINTKIT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(POINTKIT_BUILD_BENCH)
  add_subdirectory(bench)
endif()

if(POINTKIT_BUILD_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# Installable CMake package: find_package(pointkit) gives pointkit::<module> targets.
include(CMakePackageConfigHelpers)
install(DIRECTORY include/pointkit DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT pointkitTargets NAMESPACE pointkit:: FILE pointkitTargets.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pointkit)
configure_package_config_file(cmake/pointkitConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/pointkitConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pointkit)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/pointkitConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/pointkitConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/pointkitConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pointkit)
