# SPDX-License-Identifier: BSD-3-Clause
pointkit_add_parity_test(parity_registration SOURCES test_registration_parity.cpp
                         LIBS pointkit::registration pointkit::io)
