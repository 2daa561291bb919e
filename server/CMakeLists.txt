# hexmesh::server: the gRPC meshing service (hexmesh_server_lib) and the hexmesh-server
# executable. Debian packages only: libgrpc++ (+ grpc++_reflection), spdlog, prometheus-cpp,
# libssl (OpenSSL's libcrypto, for checking the TLS files).
find_package(spdlog CONFIG REQUIRED)
find_package(prometheus-cpp CONFIG REQUIRED)
find_package(OpenSSL REQUIRED)  # libssl-dev: the TLS flags' files are checked before binding

add_library(hexmesh_server_lib STATIC
  logging.cc
  logging.h
  mesh_service.cc
  mesh_service.h
  metrics.cc
  metrics.h
  security.cc
  security.h
  server.cc
  server.h
  worker_pool.cc
  worker_pool.h)
add_library(hexmesh::server ALIAS hexmesh_server_lib)
target_include_directories(hexmesh_server_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(hexmesh_server_lib
  PUBLIC hexmesh::convert hexmesh::stream hexmesh::core hexmesh::proto gRPC::grpc++ Threads::Threads
  PRIVATE gRPC::grpc++_reflection spdlog::spdlog prometheus-cpp::pull prometheus-cpp::core CLI11::CLI11
          OpenSSL::Crypto)
target_compile_features(hexmesh_server_lib PUBLIC cxx_std_17)
hexmesh_warnings(hexmesh_server_lib)

add_executable(hexmesh_server main.cc)
set_target_properties(hexmesh_server PROPERTIES OUTPUT_NAME hexmesh-server)
target_link_libraries(hexmesh_server PRIVATE hexmesh::server)
hexmesh_warnings(hexmesh_server)
