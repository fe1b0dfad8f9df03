# SPDX-License-Identifier: BSD-3-Clause
# One folder per library module; each is built once it exists.
foreach(module IN LISTS POINTKIT_MODULES)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
