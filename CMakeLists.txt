cmake_minimum_required(VERSION 3.18)  # find_program(... REQUIRED)
project(hexmesh VERSION 0.1.0 LANGUAGES CXX)

# Every dependency is a Debian package (scripts/install-deps.sh installs them); nothing is
# downloaded at configure or build time.
option(HEXMESH_WERROR "Treat compiler warnings as errors" OFF)
option(HEXMESH_BUILD_TESTS "Build the unit and integration tests" ON)
# libFuzzer targets of the geometry readers in this build (tests/fuzz; needs clang). Off by
# default: the ctest fuzz.libfuzzer_bounded builds them with clang in a separate directory.
option(HEXMESH_FUZZ "Build the libFuzzer targets (clang only)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
if(HEXMESH_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()

# hexmesh_warnings(<target>): the project's warning flags (-Wall -Wextra, -Werror with
# HEXMESH_WERROR=ON) on one target's own sources.
function(hexmesh_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra
                         $<$<BOOL:${HEXMESH_WERROR}>:-Werror>)
endfunction()

# One target per folder, each with a hexmesh:: alias. The repository root is the include root
# ("core/model.h"); generated protobuf headers are "hexmesh/v1/mesh.pb.h".
foreach(dir core io proto convert client stream server)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

if(HEXMESH_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
