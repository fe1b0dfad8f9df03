# SPDX-License-Identifier: BSD-3-Clause
pointkit_add_parity_test(parity_narf SOURCES test_narf_parity.cpp
                         LIBS pointkit::features pointkit::keypoints pointkit::io)
