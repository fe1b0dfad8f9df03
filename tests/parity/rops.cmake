# SPDX-License-Identifier: BSD-3-Clause
# RoPS against pcl::ROPSEstimation on the tutorial's triangulated scan.
pointkit_add_parity_test(parity_rops SOURCES test_rops_parity.cpp LIBS pointkit::features pointkit::io)
