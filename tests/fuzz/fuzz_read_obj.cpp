// libFuzzer target: ReadObj on arbitrary bytes, then CheckSurface on what it read.
#include <string_view>

#include "io/geometry_readers.h"
#include "tests/fuzz/fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  auto r = hexmesh::io::ReadObj(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.obj");
  if (r.ok()) hexmesh::fuzz::CheckIfSmall(r->surface);
  return 0;
}
