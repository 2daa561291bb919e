// Shared by the fuzz targets (fuzz_*.cpp): runs CheckSurface on a reader's output when it is
// small enough to keep the fuzzer fast. Any crash, sanitizer report or exception is a bug;
// errors (Result) are expected.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/check_surface.h"

namespace hexmesh::fuzz {

inline void CheckIfSmall(TriangleSurface& s) {
  if (s.triangle_count() > 20000) return;
  SurfaceCheckOptions o;
  auto r = CheckSurface(s, o, RunContext{});
  (void)r;
}

}  // namespace hexmesh::fuzz

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);
