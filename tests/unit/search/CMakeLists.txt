# SPDX-License-Identifier: BSD-3-Clause
pointkit_add_test(test_search SOURCES test_kdtree.cpp test_knn_graph.cpp test_organized_neighbors.cpp
                  LIBS pointkit::search)
