# SPDX-License-Identifier: BSD-3-Clause
pointkit_add_parity_test(parity_spin_image SOURCES test_spin_image_parity.cpp
                         LIBS pointkit::features pointkit::io)
