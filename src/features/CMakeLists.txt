# SPDX-License-Identifier: BSD-3-Clause
pointkit_module(features SOURCES normals.cpp
                PUBLIC_DEPS pointkit::core pointkit::search)
