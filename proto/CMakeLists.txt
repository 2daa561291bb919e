# hexmesh::proto: C++ message classes for hexmesh/v1/*.proto and the gRPC C++ service stubs,
# generated with Debian's protoc and grpc_cpp_plugin into the build tree
# (#include "hexmesh/v1/mesh.pb.h", "hexmesh/v1/mesh_service.grpc.pb.h").
find_program(HEXMESH_GRPC_CPP_PLUGIN grpc_cpp_plugin REQUIRED)

set(proto_dir ${CMAKE_CURRENT_SOURCE_DIR})
set(gen_dir ${CMAKE_CURRENT_BINARY_DIR})
set(messages_proto hexmesh/v1/mesh.proto)
set(service_proto hexmesh/v1/mesh_service.proto)

set(messages_srcs ${gen_dir}/hexmesh/v1/mesh.pb.cc ${gen_dir}/hexmesh/v1/mesh.pb.h)
set(service_srcs
    ${gen_dir}/hexmesh/v1/mesh_service.pb.cc ${gen_dir}/hexmesh/v1/mesh_service.pb.h
    ${gen_dir}/hexmesh/v1/mesh_service.grpc.pb.cc ${gen_dir}/hexmesh/v1/mesh_service.grpc.pb.h)

add_custom_command(
  OUTPUT ${messages_srcs}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${gen_dir}
  COMMAND protobuf::protoc -I ${proto_dir} --cpp_out=${gen_dir} ${messages_proto}
  DEPENDS ${proto_dir}/${messages_proto} protobuf::protoc
  COMMENT "protoc ${messages_proto}"
  VERBATIM)

add_custom_command(
  OUTPUT ${service_srcs}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${gen_dir}
  COMMAND protobuf::protoc -I ${proto_dir} --cpp_out=${gen_dir} --grpc_out=${gen_dir}
          --plugin=protoc-gen-grpc=${HEXMESH_GRPC_CPP_PLUGIN} ${service_proto}
  DEPENDS ${proto_dir}/${service_proto} ${proto_dir}/${messages_proto} protobuf::protoc
  COMMENT "protoc + grpc_cpp_plugin ${service_proto}"
  VERBATIM)

add_library(hexmesh_proto STATIC ${messages_srcs} ${service_srcs})
add_library(hexmesh::proto ALIAS hexmesh_proto)
# Generated code: include it as a system directory so its warnings never fail a -Werror build.
target_include_directories(hexmesh_proto SYSTEM PUBLIC ${gen_dir})
target_link_libraries(hexmesh_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
set_target_properties(hexmesh_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)
