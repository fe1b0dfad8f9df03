# SPDX-License-Identifier: BSD-3-Clause
# Every test_*.cpp in this folder belongs to the recognition test executable.
file(GLOB POINTKIT_RECOGNITION_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
pointkit_add_test(test_recognition SOURCES ${POINTKIT_RECOGNITION_TESTS}
                  LIBS pointkit::recognition pointkit::io)
target_include_directories(test_recognition PRIVATE ${PROJECT_SOURCE_DIR}/src)
