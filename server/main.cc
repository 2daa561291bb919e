// hexmesh-server: the meshing service (hexmesh.v1.MeshService, grpc.health.v1.Health and
// server reflection on one port). See README.md, "Service".
#include "server/server.h"

int main(int argc, char** argv) {
  // Before any thread exists, so that every thread inherits the mask.
  hexmesh::server::BlockServerSignals();
  hexmesh::server::ServerOptions options;
  if (int code = hexmesh::server::ParseServerOptions(argc, argv, &options); code >= 0) return code;
  return hexmesh::server::RunServer(options);
}
