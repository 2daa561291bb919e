// Geometric queries on input bodies, shared by validation, shape recognition and the vertex
// bubbles. They are exact for the rectilinear bodies (boxes and prisms whose edges are all
// straight and axis-parallel: IsRectilinear in core/solids.h), which are meshed on the DRM
// planes. Cylinders, prisms with arcs or slanted edges and triangle surfaces are meshed as
// solids (core/solids.h); for them only BodyBounds is exact, the other queries return what
// the shape's own description gives (see each).
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>

#include "core/model.h"

namespace hexmesh {

// Axis-aligned bounds of the body's true shape: a box itself; a prism's outline with the
// extreme points of its arcs (not only of the outline points) between low and high; a
// cylinder's exact bounding box (base and top discs); a surface's vertex bounds. An empty
// surface gives an inverted box (min = +inf, max = -inf).
Box BodyBounds(const Body& body);

// Coordinates of the body's planar faces normal to `axis` (each face plane once, unsorted).
// Rectilinear bodies: all their faces. Other bodies: only the faces known from the shape's
// description — a prism's caps (along its axis) and its straight axis-parallel edges; a
// cylinder's two caps when its axis is parallel to `axis`; nothing for a surface (its planar
// faces are found by PrepareSolids, PreparedSolid::face_planes).
std::vector<double> BodyFaceCoordinates(const Body& body, int axis);

// The body's vertices (box corners; prism outline points at low and high, arc end points
// included). A cylinder has none; a surface gives none either (its vertices are tessellation
// points, not the corners the vertex bubbles are meant for).
std::vector<Eigen::Vector3d> BodyVertices(const Body& body);

// Whether p lies in the body, half-open: min <= p < max on the axis, and for prisms the
// even-odd rule in the outline plane with the same half-open convention. Exact for the points
// it is used on (block centres strictly between face planes).
// Precondition: the body is rectilinear. (For other bodies it is an approximation, never the
// inside test of meshing — that is BodyOrSolidContains in core/solids.h: a prism's chord
// polygon, arcs ignored; a cylinder's exact test; false for surfaces.)
bool BodyContains(const Body& body, const Eigen::Vector3d& p);

// Volume of the body inside the blocks of the tensor grid `planes` whose centres it contains.
// With planes that include all of the body's own face coordinates this is its exact volume
// clipped to the grid's span. Precondition: the body is rectilinear (it uses BodyContains).
double BodyVolumeOnPlanes(const Body& body, const std::array<std::vector<double>, 3>& planes);

// The (u, v) axes of a prism's outline plane: Z -> (x, y), X -> (y, z), Y -> (z, x).
inline int PrismUAxis(Axis axis) { return (static_cast<int>(axis) + 1) % 3; }
inline int PrismVAxis(Axis axis) { return (static_cast<int>(axis) + 2) % 3; }

}  // namespace hexmesh
