# SPDX-License-Identifier: BSD-3-Clause
# pointkit_warnings(<target>): the project's warning set, errors when POINTKIT_WERROR is on.
function(pointkit_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
                                           -Wcast-align -Woverloaded-virtual -Wnull-dereference)
  if(POINTKIT_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# pointkit_module(<name> SOURCES ... DEPS ...): one library per module, exported as pointkit::<name>.
function(pointkit_module name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(pointkit_${name} ${ARG_SOURCES})
  add_library(pointkit::${name} ALIAS pointkit_${name})
  set_target_properties(pointkit_${name} PROPERTIES EXPORT_NAME ${name} OUTPUT_NAME pointkit_${name})
  target_include_directories(pointkit_${name} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
    PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(pointkit_${name} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  target_compile_features(pointkit_${name} PUBLIC cxx_std_20)
  pointkit_warnings(pointkit_${name})
  install(TARGETS pointkit_${name} EXPORT pointkitTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
endfunction()
