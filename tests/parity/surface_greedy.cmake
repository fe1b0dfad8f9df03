# SPDX-License-Identifier: BSD-3-Clause
# Greedy projection triangulation and grid projection against pcl::GreedyProjectionTriangulation
# and pcl::GridProjection on the fused Stanford bunny scans.
pointkit_add_parity_test(parity_surface_greedy SOURCES test_surface_greedy_parity.cpp
                         LIBS pointkit::surface pointkit::io)
