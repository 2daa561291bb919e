# hexmesh::convert: the one conversion layer between hexmesh/v1 messages (file and wire) and
# the core's types, JSON reading/writing, and core errors -> gRPC statuses.
add_library(hexmesh_convert STATIC
  model_from_proto.cc
  model_from_proto.h
  quality_to_proto.cc
  quality_to_proto.h
  json.cc
  json.h
  grpc_status.cc
  grpc_status.h)
add_library(hexmesh::convert ALIAS hexmesh_convert)
target_include_directories(hexmesh_convert PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(hexmesh_convert PUBLIC hexmesh::core hexmesh::proto gRPC::grpc++)
# The CAD readers (GeometryFile bodies); not in the public headers.
target_link_libraries(hexmesh_convert PRIVATE hexmesh::io)
target_compile_features(hexmesh_convert PUBLIC cxx_std_17)
hexmesh_warnings(hexmesh_convert)
