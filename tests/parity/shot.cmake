# SPDX-License-Identifier: BSD-3-Clause
pointkit_add_parity_test(parity_shot SOURCES test_shot_parity.cpp
                         LIBS pointkit::features pointkit::io)
