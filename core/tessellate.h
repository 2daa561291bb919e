// Closed triangle surfaces of the analytic body shapes, for boundary fitting: cylinders and
// prisms with arcs or slanted edges. Arcs are replaced by chords no farther than
// `chord_tolerance` from the true arc (model length units), each full circle getting between
// 16 and max_segments chords. The surfaces are closed, outward, free of self-intersection for
// valid input, and have exactly planar axis-aligned faces where the shape has them (a prism's
// caps and its axis-parallel straight edges, a cylinder's caps when its axis is a coordinate
// axis), so shape recognition can keep those faces exact. Pure computation.
#pragma once

#include "core/model.h"
#include "core/result.h"
#include "core/triangle_surface.h"

namespace hexmesh {

struct TessellateOptions {
  double chord_tolerance = 1e-3;  // model length units; > 0
  int max_segments = 4096;        // per full circle
};

struct Tessellation {
  TriangleSurface surface;
  double exact_volume = 0.0;  // of the true shape (arcs exact), > 0
  double max_deviation = 0.0; // largest distance of the true surface from the triangles (<= chord tolerance)
};

// The prism's outline points with the arcs replaced by chords (in (u, v)), counter-clockwise.
// Error when an outline edge of zero length or a self-intersecting outline is met.
Result<std::vector<Eigen::Vector2d>> OutlinePolygon(const Prism& prism, const TessellateOptions& options);

// Area enclosed by the outline with its arcs (exact: polygon of the points plus the circular
// segments of the bulges), >= 0 whatever the orientation.
double OutlineArea(const Prism& prism);

Result<Tessellation> TessellatePrism(const Prism& prism, const TessellateOptions& options);
Result<Tessellation> TessellateCylinder(const Cylinder& cylinder, const TessellateOptions& options);

}  // namespace hexmesh
