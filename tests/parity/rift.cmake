# SPDX-License-Identifier: BSD-3-Clause
pointkit_add_parity_test(parity_rift SOURCES test_rift_parity.cpp
                         LIBS pointkit::features pointkit::io)
