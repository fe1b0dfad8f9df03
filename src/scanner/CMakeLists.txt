# SPDX-License-Identifier: BSD-3-Clause
# The scanner: cameras, the turntable (serial protocol, emulator, simulation), calibration, sessions.
# May use every module but recognition; links those present in the tree.
file(GLOB POINTKIT_SCANNER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBSERIALPORT REQUIRED libserialport)
find_package(Threads REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
set(POINTKIT_SCANNER_DEPS pointkit::core)
foreach(module io search filters features segmentation render registration surface)
  if(TARGET pointkit_${module})
    list(APPEND POINTKIT_SCANNER_DEPS pointkit::${module})
  endif()
endforeach()
pointkit_module(scanner SOURCES ${POINTKIT_SCANNER_SOURCES}
                PUBLIC_DEPS ${POINTKIT_SCANNER_DEPS} Threads::Threads
                PRIVATE_DEPS ${LIBSERIALPORT_LINK_LIBRARIES} fmt::fmt nlohmann_json::nlohmann_json)
target_include_directories(pointkit_scanner SYSTEM PRIVATE ${LIBSERIALPORT_INCLUDE_DIRS})
