# SPDX-License-Identifier: BSD-3-Clause
pointkit_add_parity_test(parity_descriptor_layouts SOURCES test_descriptor_layouts_parity.cpp
                         LIBS pointkit::io)
