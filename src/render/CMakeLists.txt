# SPDX-License-Identifier: BSD-3-Clause
# Depth rasteriser, virtual cameras, sensor noise models, view spheres. Depends on core only.
file(GLOB POINTKIT_RENDER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
pointkit_module(render SOURCES ${POINTKIT_RENDER_SOURCES} PUBLIC_DEPS pointkit::core PRIVATE_DEPS fmt::fmt)
