# SPDX-License-Identifier: BSD-3-Clause
# The pointkit command-line tool: one cmd_<name>.cpp per command (new commands register themselves,
# see CommandRegistration in cli_common.hpp), linked against every library module in the tree.
find_package(CLI11 REQUIRED)
file(GLOB POINTKIT_CLI_COMMANDS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
add_executable(pointkit_cli main.cpp cli_common.cpp ${POINTKIT_CLI_COMMANDS})
set_target_properties(pointkit_cli PROPERTIES OUTPUT_NAME pointkit)
target_link_libraries(pointkit_cli PRIVATE ${POINTKIT_ALL_MODULES} CLI11::CLI11 fmt::fmt)
target_compile_definitions(pointkit_cli PRIVATE POINTKIT_VERSION="${PROJECT_VERSION}")
pointkit_warnings(pointkit_cli)
install(TARGETS pointkit_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
