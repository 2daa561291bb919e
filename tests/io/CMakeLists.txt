# Unit tests of hexmesh::io (gtest) and a load test of the written files in Gmsh and meshio.
if(NOT TARGET GTest::gtest_main)
  find_package(GTest REQUIRED)
endif()
include(GoogleTest)

add_executable(hexmesh_io_tests
  abaqus_writer_test.cpp
  geometry_readers_test.cpp
  mesh_file_test.cpp
  msh_writer_test.cpp
  vtu_writer_test.cpp
)
target_include_directories(hexmesh_io_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../..)
target_link_libraries(hexmesh_io_tests PRIVATE hexmesh::io GTest::gtest_main)
gtest_discover_tests(hexmesh_io_tests TEST_PREFIX "io." DISCOVERY_TIMEOUT 30 PROPERTIES LABELS io)

# Writes sample meshes in every format; check_samples.py loads them with Gmsh and meshio.
add_executable(hexmesh_io_write_samples write_samples.cpp)
target_include_directories(hexmesh_io_write_samples PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../..)
target_link_libraries(hexmesh_io_write_samples PRIVATE hexmesh::io)

add_test(NAME io.samples_load_in_gmsh_and_meshio
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_samples.py
          --writer $<TARGET_FILE:hexmesh_io_write_samples>
          --verify ${CMAKE_CURRENT_SOURCE_DIR}/../tools/verify_mesh.py
          --out ${CMAKE_CURRENT_BINARY_DIR}/samples)
set_tests_properties(io.samples_load_in_gmsh_and_meshio PROPERTIES TIMEOUT 300 LABELS io)

# Geometry readers on files made by ezdxf (DXF, ASCII and binary) and gmsh (STL): the
# tool prints each body's figures as JSON, the script compares them with exact volumes.
add_executable(hexmesh_read_geometry_tool read_geometry_tool.cpp)
target_include_directories(hexmesh_read_geometry_tool PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../..)
target_link_libraries(hexmesh_read_geometry_tool PRIVATE hexmesh::io)
add_test(NAME io.geometry_readers_on_ezdxf_and_gmsh_files
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_geometry_readers.py
          --tool $<TARGET_FILE:hexmesh_read_geometry_tool>
          --out ${CMAKE_CURRENT_BINARY_DIR}/geometry_samples)
set_tests_properties(io.geometry_readers_on_ezdxf_and_gmsh_files PROPERTIES TIMEOUT 300 LABELS io)
