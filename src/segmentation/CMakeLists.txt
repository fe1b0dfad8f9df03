# SPDX-License-Identifier: BSD-3-Clause
pointkit_module(segmentation
                SOURCES sample_consensus.cpp sac_plane.cpp sac_sphere.cpp sac_cylinder.cpp
                        sac_line.cpp euclidean_cluster_extraction.cpp tabletop.cpp
                        region_growing.cpp
                PUBLIC_DEPS pointkit::core pointkit::search pointkit::features)
