# SPDX-License-Identifier: BSD-3-Clause
pointkit_module(search SOURCES kdtree.cpp knn_graph.cpp organized_neighbors.cpp
                PUBLIC_DEPS pointkit::core PRIVATE_DEPS nanoflann::nanoflann)
