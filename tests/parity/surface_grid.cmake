# SPDX-License-Identifier: BSD-3-Clause
# Grid projection against pcl::GridProjection on the fused Stanford bunny scans.
pointkit_add_parity_test(parity_surface_grid SOURCES test_surface_grid_parity.cpp
                         LIBS pointkit::surface pointkit::io)
