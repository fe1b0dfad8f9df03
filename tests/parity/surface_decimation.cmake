# SPDX-License-Identifier: BSD-3-Clause
# Quadric decimation against Open3D's SimplifyQuadricDecimation on its Poisson bunny.
if(Open3D_FOUND)
  pointkit_add_parity_test(parity_surface_decimation SOURCES test_surface_decimation_parity.cpp
                           LIBS pointkit::surface pointkit::io)
endif()
