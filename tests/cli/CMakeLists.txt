# SPDX-License-Identifier: BSD-3-Clause
# End-to-end tests of the pointkit command-line tool: exit codes, one-line errors, atomic outputs,
# convert round trips of the real data.
pointkit_add_test(test_cli SOURCES test_cli.cpp LIBS pointkit::io pointkit::features)
target_include_directories(test_cli PRIVATE ${PROJECT_SOURCE_DIR}/tests/unit/io)
target_compile_definitions(test_cli PRIVATE POINTKIT_CLI="$<TARGET_FILE:pointkit_cli>")
add_dependencies(test_cli pointkit_cli)
