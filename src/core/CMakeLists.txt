# SPDX-License-Identifier: BSD-3-Clause
pointkit_module(core
  SOURCES point_cloud.cpp mesh.cpp descriptors.cpp transforms.cpp parallel.cpp log.cpp progress.cpp
          scratch_memory.cpp
  PUBLIC_DEPS Eigen3::Eigen OpenMP::OpenMP_CXX)
