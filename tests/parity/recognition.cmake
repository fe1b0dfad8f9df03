# SPDX-License-Identifier: BSD-3-Clause
pointkit_add_parity_test(parity_recognition SOURCES test_recognition_parity.cpp
                         LIBS pointkit::recognition pointkit::io)
# pcl::Hough3DGrouping's HoughSpace3D lives in libpcl_recognition (not in the shared component
# list of the parity suite).
find_package(PCL 1.13 QUIET COMPONENTS recognition)
target_link_libraries(parity_recognition PRIVATE ${PCL_RECOGNITION_LIBRARIES})
target_compile_options(parity_recognition PRIVATE -Wno-array-bounds -Wno-maybe-uninitialized
                       -Wno-use-after-free)
