# SPDX-License-Identifier: BSD-3-Clause
pointkit_module(filters
  SOURCES pass_through.cpp crop_box.cpp voxel_grid.cpp approximate_voxel_grid.cpp
          uniform_sampling.cpp random_sampling.cpp statistical_outlier_removal.cpp
          radius_outlier_removal.cpp remove_nan.cpp moving_least_squares.cpp
          detail/voxel_lattice.cpp
  PUBLIC_DEPS pointkit::core pointkit::search
  PRIVATE_DEPS fmt::fmt)
