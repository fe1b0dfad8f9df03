# SPDX-License-Identifier: BSD-3-Clause
# Global descriptors (VFH, CRH, CVFH, OUR-CVFH, RSD/GRSD, global PFH, GFPFH, ESF) against PCL.
pointkit_add_parity_test(parity_global SOURCES test_global_parity.cpp test_gfpfh_parity.cpp
                         LIBS pointkit::features pointkit::segmentation pointkit::io)
# Discrimination on the ISM tutorial shapes (no oracle: pointkit alone, needs the shared data).
pointkit_add_test(test_global_discrimination SOURCES test_global_discrimination.cpp
                  LIBS pointkit::features pointkit::io)
