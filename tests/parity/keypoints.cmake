# SPDX-License-Identifier: BSD-3-Clause
pointkit_add_parity_test(parity_keypoints SOURCES test_keypoints_parity.cpp
                         LIBS pointkit::keypoints pointkit::io)
