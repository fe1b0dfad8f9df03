# SPDX-License-Identifier: BSD-3-Clause
# Surface reconstruction against Open3D's Poisson on the fused Stanford bunny scans, and mesh
# files read back by Open3D.
if(Open3D_FOUND)
  pointkit_add_parity_test(parity_surface SOURCES test_surface_parity.cpp
                           LIBS pointkit::surface pointkit::io)
endif()
