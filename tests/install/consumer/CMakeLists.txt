# SPDX-License-Identifier: BSD-3-Clause
# A downstream project using an installed pointkit through find_package.
cmake_minimum_required(VERSION 3.22)
project(pointkit_consumer LANGUAGES CXX)
find_package(pointkit REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE pointkit::io pointkit::features)
