# SPDX-License-Identifier: BSD-3-Clause
# libFuzzer targets for the io parsers and the model library loader (-DPOINTKIT_BUILD_FUZZ=ON,
# clang only). Run them with `make fuzz` or `bash tests/fuzz/run.sh <build dir> <seconds>`.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "POINTKIT_BUILD_FUZZ needs clang (configure with CC=clang CXX=clang++)")
endif()

set(POINTKIT_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
                        -fno-omit-frame-pointer)
# The parsers themselves get coverage instrumentation and sanitizers, not only the entry points.
foreach(lib pointkit_core pointkit_io pointkit_recognition)
  target_compile_options(${lib} PRIVATE -fsanitize=fuzzer-no-link,address,undefined
                                        -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
endforeach()

foreach(name pcd ply mesh model_library)
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE pointkit::io)
  target_compile_options(fuzz_${name} PRIVATE ${POINTKIT_FUZZ_FLAGS})
  target_link_options(fuzz_${name} PRIVATE ${POINTKIT_FUZZ_FLAGS})
endforeach()
target_link_libraries(fuzz_model_library PRIVATE pointkit::recognition)
# The library loader skips its checksum comparisons in this build so the fuzzer gets past them.
target_compile_definitions(pointkit_recognition PRIVATE FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION)

# Seed corpus generator (a plain program, sanitized but without the fuzzer main).
add_executable(fuzz_make_seeds make_seeds.cpp)
target_link_libraries(fuzz_make_seeds PRIVATE pointkit::io pointkit::recognition)
target_compile_options(fuzz_make_seeds PRIVATE -fsanitize=address,undefined)
target_link_options(fuzz_make_seeds PRIVATE -fsanitize=address,undefined)
