# hexmesh::io — mesh file writers (.msh, .vtu, .inp) on top of the meshing core, and the
# geometry readers (STL, OBJ, DXF -> triangle surfaces, io/geometry_readers.h).
add_library(hexmesh_io
  abaqus_writer.cpp
  mesh_file.cpp
  mesh_index.cpp
  msh_writer.cpp
  out_buffer.cpp
  quad_owners.cpp
  read_dxf.cpp
  read_obj.cpp
  read_stl.cpp
  vtu_writer.cpp
)
add_library(hexmesh::io ALIAS hexmesh_io)
target_compile_features(hexmesh_io PUBLIC cxx_std_17)
# Headers are included as "io/...", like the core's "core/...".
target_include_directories(hexmesh_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(hexmesh_io PUBLIC hexmesh::core)
if(COMMAND hexmesh_warnings)
  hexmesh_warnings(hexmesh_io)
elseif(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(hexmesh_io PRIVATE -Wall -Wextra)
endif()
