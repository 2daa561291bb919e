# hexmesh_cli: the `hexmesh` executable (build/client/hexmesh).
add_executable(hexmesh_cli
  main.cc
  commands.cc
  commands.h
  connection.cc
  connection.h
  exit_codes.h
  files.cc
  files.h
  remote.cc
  remote.h
  report.cc
  report.h
  watcher.h)
set_target_properties(hexmesh_cli PROPERTIES OUTPUT_NAME hexmesh)
target_include_directories(hexmesh_cli PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(hexmesh_cli PRIVATE hexmesh::convert hexmesh::io hexmesh::core hexmesh::stream hexmesh::proto
                      gRPC::grpc++ CLI11::CLI11 Threads::Threads)
hexmesh_warnings(hexmesh_cli)
