// Geometric queries on input bodies (boxes and rectilinear prisms), shared by validation,
// shape recognition and the vertex bubbles.
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>

#include "core/model.h"

namespace hexmesh {

// Axis-aligned bounds of the body's shape.
Box BodyBounds(const Body& body);

// Coordinates of the body's faces normal to `axis` (each face plane once, unsorted).
std::vector<double> BodyFaceCoordinates(const Body& body, int axis);

// The body's vertices (box corners; prism outline points at low and high).
std::vector<Eigen::Vector3d> BodyVertices(const Body& body);

// Whether p lies in the body, half-open: min <= p < max on the axis, and for prisms the
// even-odd rule in the outline plane with the same half-open convention. Exact for the points
// it is used on (block centres strictly between face planes).
bool BodyContains(const Body& body, const Eigen::Vector3d& p);

// Volume of the body inside the blocks of the tensor grid `planes` whose centres it contains.
// With planes that include all of the body's own face coordinates this is its exact volume
// clipped to the grid's span.
double BodyVolumeOnPlanes(const Body& body, const std::array<std::vector<double>, 3>& planes);

// The (u, v) axes of a prism's outline plane: Z -> (x, y), X -> (y, z), Y -> (z, x).
inline int PrismUAxis(Axis axis) { return (static_cast<int>(axis) + 1) % 3; }
inline int PrismVAxis(Axis axis) { return (static_cast<int>(axis) + 2) % 3; }

}  // namespace hexmesh
