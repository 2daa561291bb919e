# Fuzzing the geometry readers and CheckSurface (libFuzzer, clang only).
#   - In the normal build (tests/CMakeLists.txt adds this folder): replay executables built
#     with the project's compiler (gcc in CI) that run corpus/ and regressions/ through the
#     fuzz targets (label io), and fuzz.libfuzzer_bounded (label fuzz), which builds this
#     folder standalone with /usr/bin/clang++ and runs each fuzzer for 10 s (about 2 minutes with the build)
#     (run_fuzzers.sh; skipped when clang or its libFuzzer runtime is missing).
#   - Standalone (cmake -S tests/fuzz -DCMAKE_CXX_COMPILER=clang++): the libFuzzer binaries.
#   - -DHEXMESH_FUZZ=ON in a main build whose compiler is clang: the libFuzzer binaries too.
cmake_minimum_required(VERSION 3.18)
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  project(hexmesh_fuzz LANGUAGES CXX)
  set(CMAKE_CXX_STANDARD 17)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  set(CMAKE_CXX_EXTENSIONS OFF)
  find_package(Eigen3 3.3 REQUIRED NO_MODULE)
  set(standalone ON)
else()
  set(standalone OFF)
endif()
get_filename_component(root ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)

set(fuzz_targets stl obj dxf check_surface)
set(fuzz_source_stl fuzz_read_stl.cpp)
set(fuzz_source_obj fuzz_read_obj.cpp)
set(fuzz_source_dxf fuzz_read_dxf.cpp)
set(fuzz_source_check_surface fuzz_check_surface.cpp)

if(standalone OR (HEXMESH_FUZZ AND CMAKE_CXX_COMPILER_ID MATCHES "Clang"))
  set(sanitizers -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined)
  add_library(hexmesh_fuzz_geometry STATIC
    ${root}/core/check_surface.cpp
    ${root}/core/result.cpp
    ${root}/io/read_dxf.cpp
    ${root}/io/read_obj.cpp
    ${root}/io/read_stl.cpp
    ${root}/core/triangulate_polygon.cpp)
  target_include_directories(hexmesh_fuzz_geometry PUBLIC ${root})
  target_link_libraries(hexmesh_fuzz_geometry PUBLIC Eigen3::Eigen)
  target_compile_options(hexmesh_fuzz_geometry PUBLIC -g -O1 ${sanitizers})
  foreach(t ${fuzz_targets})
    add_executable(hexmesh_fuzz_${t} ${fuzz_source_${t}})
    target_link_libraries(hexmesh_fuzz_${t} PRIVATE hexmesh_fuzz_geometry)
    target_link_options(hexmesh_fuzz_${t} PRIVATE -fsanitize=fuzzer,address,undefined)
  endforeach()
endif()

if(NOT standalone)
  foreach(t ${fuzz_targets})
    add_executable(hexmesh_fuzz_replay_${t} replay_main.cpp ${fuzz_source_${t}})
    target_link_libraries(hexmesh_fuzz_replay_${t} PRIVATE hexmesh::io)
    hexmesh_warnings(hexmesh_fuzz_replay_${t})
    add_test(NAME fuzz.replay_${t}
             COMMAND hexmesh_fuzz_replay_${t} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t}
                     ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t})
    set_tests_properties(fuzz.replay_${t} PROPERTIES TIMEOUT 120 LABELS io)
  endforeach()
  add_test(NAME fuzz.libfuzzer_bounded
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzers.sh ${CMAKE_CURRENT_BINARY_DIR}/libfuzzer 10)
  set_tests_properties(fuzz.libfuzzer_bounded PROPERTIES TIMEOUT 600 LABELS fuzz SKIP_RETURN_CODE 77)
endif()
