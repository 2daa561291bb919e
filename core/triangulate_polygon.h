// Polygon triangulation (ear clipping) for the geometry readers (io/) and the tessellation of
// prism caps (core/tessellate.h). Pure computation.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

#include "core/triangle_surface.h"

namespace hexmesh {

// Ear clipping of a simple polygon (either orientation; consecutive duplicate points are
// the caller's business) with exact orientation predicates. Appends triangles as indices
// into `poly`, in the polygon's own orientation (counterclockwise input gives
// counterclockwise triangles). Returns false (and appends a fan instead) when no ear can be
// found: the polygon is not simple, or has no area.
bool TriangulatePolygon(const std::vector<Eigen::Vector2d>& poly, std::vector<std::array<std::uint32_t, 3>>& out);

// Triangulates a 3D polygon given by vertex ids of `s` (ear clipping in the plane of its
// Newell normal, triangles in the polygon's orientation) and appends the triangles to `s`.
// Returns false when it fell back to a fan (a non-simple or flat polygon).
bool AddPolygon(TriangleSurface& s, const std::vector<std::uint32_t>& ids);

// Signed area (> 0 counterclockwise).
double PolygonSignedArea(const std::vector<Eigen::Vector2d>& poly);

}  // namespace hexmesh
