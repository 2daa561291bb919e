// libFuzzer target: CheckSurface on surfaces decoded from bytes. Mode 1 (byte 0 < 128):
// byte 0: vertex count
// (4..67) and coordinate mode; then 3 coordinates per vertex, one byte each on a coarse
// grid (many coincident, collinear and coplanar points: the exact predicates' hard cases)
// or two bytes each in fine mode; then triangle index triples (mod the vertex count) from
// the remaining bytes. Special byte values give NaN, infinity and huge coordinates.
#include <cmath>
#include <cstring>
#include <limits>

#include "tests/fuzz/fuzz_targets.h"

namespace {

// Mode 2 (byte 0 >= 128): always closed and manifold: 1 to 4 cubes (12 triangles each)
// whose 8 corners are moved on a 1/8 grid by the following bytes, so that the orientation,
// volume and above all the self-intersection tests see folded, touching, coplanar and
// crossing shells.
void MovedCubes(const std::uint8_t* data, std::size_t size, hexmesh::TriangleSurface& s) {
  static const std::uint32_t kCube[12][3] = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                                             {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  const unsigned cubes = 1 + (data[0] & 3);
  std::size_t pos = 1;
  const auto next = [&]() -> double {
    if (pos >= size) return 0;
    return static_cast<std::int8_t>(data[pos++]) / 8.0;
  };
  for (unsigned c = 0; c < cubes; ++c) {
    const std::uint32_t base = static_cast<std::uint32_t>(s.vertex_count());
    const double ox = next() * 4, oy = next() * 4, oz = next() * 4;
    for (int v = 0; v < 8; ++v) {
      const double dx = next(), dy = next(), dz = next();
      s.add_vertex(ox + (v & 1) * 2 + dx, oy + ((v >> 1) & 1) * 2 + dy, oz + ((v >> 2) & 1) * 2 + dz);
    }
    for (const auto& t : kCube) s.add_triangle(base + t[0], base + t[1], base + t[2]);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  hexmesh::TriangleSurface moved;
  if (data[0] & 128) {
    MovedCubes(data, size, moved);
    // Differential: the same surface with its triangles in reverse order, each one's
    // vertices rotated, and every coordinate doubled (exact) must get the same verdict.
    hexmesh::TriangleSurface other = moved;
    const std::size_t nt = other.triangle_count();
    for (std::size_t t = 0; t < nt; ++t)
      for (int k = 0; k < 3; ++k) other.triangles[3 * t + k] = moved.triangles[3 * (nt - 1 - t) + (k + 1) % 3];
    for (double& v : other.vertices) v *= 2;
    auto r = hexmesh::CheckSurface(moved, hexmesh::SurfaceCheckOptions{}, hexmesh::RunContext{});
    auto ro = hexmesh::CheckSurface(other, hexmesh::SurfaceCheckOptions{}, hexmesh::RunContext{});
    if (r.ok() != ro.ok()) __builtin_trap();
    if (r.ok()) {
      hexmesh::TriangleSurface again = moved;
      auto r2 = hexmesh::CheckSurface(again, hexmesh::SurfaceCheckOptions{}, hexmesh::RunContext{});
      if (!r2.ok() || r2->flipped || again.triangles != moved.triangles || !(r->signed_volume > 0)) __builtin_trap();
    }
    return 0;
  }
  const unsigned nv = 4 + (data[0] & 63);
  const bool fine = data[0] & 64;
  std::size_t pos = 1;
  hexmesh::TriangleSurface s;
  const auto coord = [&]() -> double {
    if (fine) {
      if (pos + 2 > size) return 0;
      const std::int16_t v = static_cast<std::int16_t>(data[pos] | (data[pos + 1] << 8));
      pos += 2;
      return v / 1000.0 + 1e-7 * (v & 7);
    }
    if (pos >= size) return 0;
    const std::int8_t b = static_cast<std::int8_t>(data[pos++]);
    if (b == -128) return std::numeric_limits<double>::quiet_NaN();
    if (b == 127) return 1e12;
    if (b == -127) return -HUGE_VAL;
    return b / 4.0;
  };
  for (unsigned v = 0; v < nv; ++v) {
    const double x = coord(), y = coord(), z = coord();
    s.add_vertex(x, y, z);
  }
  while (pos + 3 <= size && s.triangle_count() < 4000) {
    s.add_triangle(data[pos] % nv, data[pos + 1] % nv, data[pos + 2] % nv);
    pos += 3;
  }
  if (pos < size && data[pos] == 0xFF) s.triangles.push_back(nv + 5);  // a broken array
  auto r = hexmesh::CheckSurface(s, hexmesh::SurfaceCheckOptions{}, hexmesh::RunContext{});
  if (r.ok()) {
    // A surface that passed must pass again unchanged and stay outward.
    hexmesh::TriangleSurface again = s;
    auto r2 = hexmesh::CheckSurface(again, hexmesh::SurfaceCheckOptions{}, hexmesh::RunContext{});
    if (!r2.ok() || r2->flipped || again.triangles != s.triangles || !(r->signed_volume > 0)) __builtin_trap();
  }
  return 0;
}
