// The input model of a meshing request, in core types (no protobuf). Units: all lengths
// are in the model's length unit (whatever the caller uses, mm in the examples).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include "core/triangle_surface.h"

namespace hexmesh {

enum class Axis { kX = 0, kY = 1, kZ = 2 };

// Axis-aligned box, min < max on every axis (checked by ValidateModel).
struct Box {
  Eigen::Vector3d min = Eigen::Vector3d::Zero();
  Eigen::Vector3d max = Eigen::Vector3d::Zero();
};

// A closed outline in the plane normal to `axis`, extruded from `low` to `high` along it.
// (u, v) is (x, y) for Z, (y, z) for X, (z, x) for Y. The outline must be simple (not
// self-intersecting), either orientation, concave allowed. bulge[i] (empty = all 0) curves the
// edge from point i to point i + 1 into a circular arc, DXF-style: bulge = tan(theta / 4),
// theta the included angle, positive counter-clockwise in (u, v); |bulge| <= 1e3.
// A prism whose edges are all axis-parallel and straight is rectilinear (IsRectilinear): it is
// meshed exactly on the DRM planes. Any other (arcs, slanted edges) is meshed as a solid:
// tessellated (core/tessellate.h) and fitted (core/fit_boundaries.h).
struct Prism {
  Axis axis = Axis::kZ;
  double low = 0.0;
  double high = 0.0;
  std::vector<Eigen::Vector2d> outline;
  std::vector<double> bulge;  // empty, or one per outline point

  // The bulge of the edge from outline point i to the next (0, straight, when none is given).
  double bulge_at(std::size_t i) const { return i < bulge.size() ? bulge[i] : 0.0; }
};

// A circular cylinder in any orientation: base centre, axis (direction and length), radius.
struct Cylinder {
  Eigen::Vector3d base = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  // |axis| = the length, > 0
  double radius = 0.0;                              // > 0
};

// A solid bounded by a closed triangle surface (inline, or read from an STL/OBJ/DXF file by
// the conversion layer). Checked and repaired by the pipeline (CheckSurface) before use.
struct SurfaceSolid {
  TriangleSurface surface;
  std::string source;  // what it came from, for messages ("STL coil.stl", "inline surface")
};

struct Body {
  std::string name;
  int material = 0;  // >= 1
  std::variant<Box, Prism, Cylinder, SurfaceSolid> shape;
};

struct Domain {
  Box box;
  int material = 1;  // >= 1, the material where no body is
  std::string name;
};

// Every hex whose centroid lies within `radius` of `center` gets all edges <= `size`.
struct Bubble {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double radius = 0.0;
  double size = 0.0;
};

// The paper's input: a bubble of this radius and size at every vertex of every body.
struct VertexBubbles {
  double radius = 0.0;  // 0 = none
  double size = 0.0;
};

struct Density {
  double base_size = 0.0;  // target edge length outside bubbles, > 0
  std::vector<Bubble> bubbles;
  VertexBubbles vertex_bubbles;
  std::uint64_t max_elements = 0;  // 0 = the default budget (kDefaultMaxElements)
  // Curvature size: along a solid's curved faces, cells of at most this fraction of the
  // local radius of curvature (CurvatureBubbles, core/curvature_sizing.h). Dimensionless,
  // [0, 1]; 0 (default) = the bubbles alone.
  double curvature_size = 0.0;
};

inline constexpr std::uint64_t kDefaultMaxElements = 20'000'000;

struct Model {
  std::string name;
  Domain domain;
  std::vector<Body> bodies;  // later bodies override earlier ones where they overlap
  Density density;
};

}  // namespace hexmesh
