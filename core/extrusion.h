// Extruded solids: a solid whose surface is a prism along one coordinate axis (two caps on
// planes of that axis, walls parallel to it). Boundary fitting meshes them in 2.5D
// (core/fit_extruded.cpp); PrepareSolids finds the extrusion once (PreparedSolid::extrusion),
// and the refinement keeps the lattice along their walls free of
// transitions at a cap on a domain side (core/plan_refinement.cpp, CapsOnSides).
#pragma once

#include <optional>

#include <vector>

#include "core/solid_index.h"

namespace hexmesh {

// Walls within this angle of the axis still make an extrusion (degrees).
inline constexpr double kExtrusionToleranceDeg = 0.5;

// The solid's extrusion axis and the coordinates of its two caps along it (low < high).
struct Extrusion {
  int axis = 2;
  double low = 0.0, high = 0.0;
};

// The first axis (x, then y, then z) along which every triangle of the surface either lies in
// one of the bounds' two planes or has a normal within tolerance_deg of perpendicular to the
// axis; nullopt when there is none.
std::optional<Extrusion> DetectExtrusion(const SolidIndex& index, double tolerance_deg = kExtrusionToleranceDeg);

// True when every triangle of the surface lies in one of the exact planes of face_planes (of
// SolidIndex::AxisFacePlanes): the solid is rectilinear after all (a box from an STL file)
// and labelling alone meshes it exactly.
bool AllFacesOnExactPlanes(const SolidIndex& index, const std::vector<AxisFacePlane>& face_planes);

}  // namespace hexmesh
