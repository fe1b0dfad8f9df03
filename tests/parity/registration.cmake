# SPDX-License-Identifier: BSD-3-Clause
pointkit_add_parity_test(parity_registration SOURCES test_registration_parity.cpp test_pairwise_parity.cpp
                         test_prerejective_parity.cpp
                         LIBS pointkit::registration pointkit::io)
# PCL's registration templates (Umeyama, symmetric point-to-plane) trip GCC 12's SSE bounds analysis.
target_compile_options(parity_registration PRIVATE -Wno-array-bounds -Wno-maybe-uninitialized
                       -Wno-use-after-free)
