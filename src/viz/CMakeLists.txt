# SPDX-License-Identifier: BSD-3-Clause
# Plots and offscreen images (PNG, SVG) without a window; depends on core only.
file(GLOB POINTKIT_VIZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
pointkit_module(viz SOURCES ${POINTKIT_VIZ_SOURCES} PUBLIC_DEPS pointkit::core)
