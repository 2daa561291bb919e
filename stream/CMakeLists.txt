# hexmesh::stream: a HexMesh <-> the header and chunk messages of MeshService.Generate
# (the server's MeshChunker, the CLI client's MeshAssembler).
# secret_file.h: TLS and token files read by both.
add_library(hexmesh_stream STATIC
  mesh_stream.cc
  mesh_stream.h
  secret_file.h
  status_name.h)
add_library(hexmesh::stream ALIAS hexmesh_stream)
target_include_directories(hexmesh_stream PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(hexmesh_stream PUBLIC hexmesh::core hexmesh::proto)
target_compile_features(hexmesh_stream PUBLIC cxx_std_17)
hexmesh_warnings(hexmesh_stream)
