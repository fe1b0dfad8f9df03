# SPDX-License-Identifier: BSD-3-Clause
# Modules in dependency order; lower modules never include higher ones (see docs/architecture).
# A module is built once its folder exists.
set(POINTKIT_MODULES core io search features keypoints filters segmentation render registration surface
    recognition viz scanner)
foreach(module IN LISTS POINTKIT_MODULES)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
# Modules that exist in this tree, for apps, tests and benchmarks that link "everything".
set(POINTKIT_ALL_MODULES "")
foreach(module IN LISTS POINTKIT_MODULES)
  if(TARGET pointkit_${module})
    list(APPEND POINTKIT_ALL_MODULES pointkit::${module})
  endif()
endforeach()
set(POINTKIT_ALL_MODULES ${POINTKIT_ALL_MODULES} PARENT_SCOPE)
set(POINTKIT_MODULES ${POINTKIT_MODULES} PARENT_SCOPE)
