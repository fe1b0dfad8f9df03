# SPDX-License-Identifier: BSD-3-Clause
pointkit_add_test(test_segmentation
                  SOURCES test_sample_consensus.cpp test_euclidean_clusters.cpp
                  LIBS pointkit::segmentation)
