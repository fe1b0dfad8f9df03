# SPDX-License-Identifier: BSD-3-Clause
pointkit_module(io
  SOURCES point_cloud_io.cpp pcd.cpp ply.cpp off.cpp obj.cpp stl.cpp atomic_file.cpp
          detail/common.cpp detail/cloud_fields.cpp
  PUBLIC_DEPS pointkit::core
  PRIVATE_DEPS ${LZF_LIBRARY})
target_include_directories(pointkit_io PRIVATE ${LZF_INCLUDE_DIR})
