# SPDX-License-Identifier: BSD-3-Clause
pointkit_add_parity_test(parity_keypoints SOURCES test_keypoints_parity.cpp
                         LIBS pointkit::keypoints pointkit::io)
# The CLI's outputs are loaded with pcl::io::loadPCDFile (tests/cli/cli_run.hpp runs the binary).
if(TARGET pointkit_cli)
  target_compile_definitions(parity_keypoints PRIVATE POINTKIT_HAVE_CLI=1)
  target_link_libraries(parity_keypoints PRIVATE pointkit_cli_locator)
endif()
