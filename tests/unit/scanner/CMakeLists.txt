# SPDX-License-Identifier: BSD-3-Clause
file(GLOB POINTKIT_SCANNER_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
pointkit_add_test(test_scanner SOURCES ${POINTKIT_SCANNER_TESTS} LIBS pointkit::scanner)
