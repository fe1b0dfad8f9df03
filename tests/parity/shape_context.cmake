# SPDX-License-Identifier: BSD-3-Clause
pointkit_add_parity_test(parity_shape_context SOURCES test_shape_context_parity.cpp
                         LIBS pointkit::features pointkit::io)
