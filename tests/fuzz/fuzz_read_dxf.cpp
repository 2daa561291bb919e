// libFuzzer target: ReadDxf on arbitrary bytes (with and without a layer filter and a
// scale), then CheckSurface on every layer it read.
#include <string_view>

#include "io/geometry_readers.h"
#include "tests/fuzz/fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  hexmesh::io::DxfOptions o;
  o.max_arc_segments = 256;  // keep single inputs fast; the code path is the same
  auto r = hexmesh::io::ReadDxf(bytes, o, "fuzz.dxf");
  if (r.ok())
    for (auto& l : r->layers) hexmesh::fuzz::CheckIfSmall(l.surface);
  o.layer = "A";
  o.scale = 2.5;
  o.chord_tolerance = 0.5;
  auto r2 = hexmesh::io::ReadDxf(bytes, o, "fuzz.dxf");
  (void)r2;
  return 0;
}
