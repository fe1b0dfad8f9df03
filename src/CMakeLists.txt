# SPDX-License-Identifier: BSD-3-Clause
# Modules in dependency order; lower modules never include higher ones.
add_subdirectory(core)
add_subdirectory(io)
add_subdirectory(search)
add_subdirectory(features)
add_subdirectory(filters)
add_subdirectory(segmentation)
