# SPDX-License-Identifier: BSD-3-Clause
find_package(CLI11 REQUIRED)
add_executable(pointkit_cli main.cpp cli_common.cpp cmd_info.cpp cmd_convert.cpp cmd_normals.cpp cmd_generate.cpp)
set_target_properties(pointkit_cli PROPERTIES OUTPUT_NAME pointkit)
target_link_libraries(pointkit_cli PRIVATE pointkit::io pointkit::features CLI11::CLI11 fmt::fmt)
target_compile_definitions(pointkit_cli PRIVATE POINTKIT_VERSION="${PROJECT_VERSION}")
pointkit_warnings(pointkit_cli)
install(TARGETS pointkit_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
