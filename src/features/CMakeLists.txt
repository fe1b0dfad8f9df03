# SPDX-License-Identifier: BSD-3-Clause
pointkit_module(features SOURCES normals.cpp integral_image_normals.cpp pair_features.cpp fpfh.cpp pfh.cpp
                PUBLIC_DEPS pointkit::core pointkit::search)
