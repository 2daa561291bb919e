// hexmesh-server: the meshing service (hexmesh.v1.MeshService, grpc.health.v1.Health and
// server reflection on one port). See README.md, "Service".
#include <malloc.h>

#include "server/server.h"

int main(int argc, char** argv) {
  // A mesh's arrays (tens of MB) are mmapped and unmapped when freed: glibc's dynamic
  // threshold would otherwise move them onto the heap after the first call, where they
  // fragment and raise the peak of later calls. Smaller blocks stay on the heap.
  mallopt(M_MMAP_THRESHOLD, 1 << 20);
  // Before any thread exists, so that every thread inherits the mask.
  hexmesh::server::BlockServerSignals();
  hexmesh::server::ServerOptions options;
  if (int code = hexmesh::server::ParseServerOptions(argc, argv, &options); code >= 0) return code;
  return hexmesh::server::RunServer(options);
}
