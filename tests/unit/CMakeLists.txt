# SPDX-License-Identifier: BSD-3-Clause
add_subdirectory(core)
add_subdirectory(io)
add_subdirectory(search)
add_subdirectory(features)
add_subdirectory(filters)
add_subdirectory(segmentation)
