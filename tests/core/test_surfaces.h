// Closed triangle surfaces and prisms the core tests build their solids from.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "core/model.h"
#include "core/triangle_surface.h"

namespace hexmesh::testing {

// Appends the 12 triangles of the axis-aligned box [lo, hi], outward (inward: a cavity);
// vertex v of the box is corner x + 2y + 4z.
inline void AddBox(TriangleSurface& s, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, bool inward = false) {
  const auto base = static_cast<std::uint32_t>(s.vertex_count());
  for (int v = 0; v < 8; ++v) s.add_vertex(v & 1 ? hi.x() : lo.x(), v & 2 ? hi.y() : lo.y(), v & 4 ? hi.z() : lo.z());
  const std::uint32_t f[12][3] = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                                  {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  for (const auto& t : f) {
    if (inward)
      s.add_triangle(base + t[0], base + t[2], base + t[1]);
    else
      s.add_triangle(base + t[0], base + t[1], base + t[2]);
  }
}

// The outward surface of the box [lo, hi].
inline TriangleSurface BoxSurface(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  TriangleSurface s;
  AddBox(s, lo, hi);
  return s;
}

// A racetrack prism along z (TEAM 7's coil shape): the rectangle [x0, x1] x [y0, y1] with
// quarter-circle corners of radius rad as bulge arcs, 8 points counter-clockwise from
// (x0 + rad, y0), between z0 and z1.
inline Prism Racetrack(double x0, double x1, double y0, double y1, double rad, double z0, double z1) {
  Prism p;
  p.axis = Axis::kZ;
  p.low = z0;
  p.high = z1;
  const double b = std::tan(3.14159265358979323846 / 8);  // a quarter circle
  p.outline = {{x0 + rad, y0}, {x1 - rad, y0}, {x1, y0 + rad}, {x1, y1 - rad},
               {x1 - rad, y1}, {x0 + rad, y1}, {x0, y1 - rad}, {x0, y0 + rad}};
  p.bulge = {0, b, 0, b, 0, b, 0, b};
  return p;
}

// A sphere-like closed surface: an icosahedron subdivided `levels` times, vertices on the
// sphere (centre, radius). Outward unless `inward`.
inline SurfaceSolid Icosphere(const Eigen::Vector3d& centre, double radius, int levels, bool inward) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                                    {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<std::array<int, 3>> f = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                                       {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
                                       {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
  for (auto& p : v) p.normalize();
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<int, int>, int> mid;
    auto middle = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      return mid[key] = static_cast<int>(v.size()) - 1;
    };
    std::vector<std::array<int, 3>> g;
    for (const auto& tri : f) {
      const int a = middle(tri[0], tri[1]), b = middle(tri[1], tri[2]), c = middle(tri[2], tri[0]);
      g.push_back({tri[0], a, c});
      g.push_back({tri[1], b, a});
      g.push_back({tri[2], c, b});
      g.push_back({a, b, c});
    }
    f = std::move(g);
  }
  SurfaceSolid s;
  s.source = "inline icosphere";
  for (const auto& p : v) s.surface.add_vertex(centre + radius * p);
  for (const auto& tri : f)
    if (inward) s.surface.add_triangle(tri[0], tri[2], tri[1]);
    else s.surface.add_triangle(tri[0], tri[1], tri[2]);
  return s;
}

}  // namespace hexmesh::testing
