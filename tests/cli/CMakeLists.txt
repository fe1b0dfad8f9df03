# SPDX-License-Identifier: BSD-3-Clause
# End-to-end tests of the pointkit command-line tool: exit codes, one-line errors, atomic outputs,
# convert round trips of the real data. One test_cli*.cpp per command family (cli_run.hpp runs the
# binary).
file(GLOB POINTKIT_CLI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_cli*.cpp)
pointkit_add_test(test_cli SOURCES ${POINTKIT_CLI_TESTS} LIBS ${POINTKIT_ALL_MODULES} pointkit_cli_locator)
target_include_directories(test_cli PRIVATE ${PROJECT_SOURCE_DIR}/tests/unit/io)
