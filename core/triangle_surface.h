// A triangle surface in flat arrays: the input form of CAD bodies (STL, OBJ, DXF readers in
// io/geometry_readers.h) and the shape that core/check_surface.h checks and repairs.
//
// vertices:  x0, y0, z0, x1, y1, z1, ...   (3 doubles per vertex, in the model's length unit)
// triangles: i0, j0, k0, i1, j1, k1, ...   (3 vertex indices per triangle, 0-based)
//
// A valid body surface is closed (every edge used by exactly two triangles), consistently
// oriented with the normals (right-hand rule on i, j, k) pointing out of the solid, and free
// of self-intersections; several shells (a body with a cavity, or disjoint parts) are allowed.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace hexmesh {

struct TriangleSurface {
  std::string name;  // free text (a layer, a file name); used in messages only
  std::vector<double> vertices;
  std::vector<std::uint32_t> triangles;

  std::size_t vertex_count() const { return vertices.size() / 3; }
  std::size_t triangle_count() const { return triangles.size() / 3; }
  Eigen::Vector3d vertex(std::size_t i) const {
    return {vertices[3 * i], vertices[3 * i + 1], vertices[3 * i + 2]};
  }
  // Appends a vertex and returns its index.
  std::uint32_t add_vertex(double x, double y, double z) {
    vertices.push_back(x);
    vertices.push_back(y);
    vertices.push_back(z);
    return static_cast<std::uint32_t>(vertices.size() / 3 - 1);
  }
  std::uint32_t add_vertex(const Eigen::Vector3d& p) { return add_vertex(p.x(), p.y(), p.z()); }
  void add_triangle(std::uint32_t a, std::uint32_t b, std::uint32_t c) {
    triangles.push_back(a);
    triangles.push_back(b);
    triangles.push_back(c);
  }
  // Appends another surface's vertices and triangles (indices shifted).
  void append(const TriangleSurface& other) {
    const auto base = static_cast<std::uint32_t>(vertex_count());
    vertices.insert(vertices.end(), other.vertices.begin(), other.vertices.end());
    triangles.reserve(triangles.size() + other.triangles.size());
    for (std::uint32_t t : other.triangles) triangles.push_back(t + base);
  }
};

}  // namespace hexmesh
