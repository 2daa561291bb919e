// The exact volume of every material of a model: what the mesh's per-material volumes are
// measured against (FitBoundaries' volume errors).
//
// Bodies override earlier ones, so a material's volume is the sum of the visible parts of its
// bodies (and of the domain). The visible part of body i is its volume minus the volume of the
// later bodies inside it, which needs the bodies to be nested or disjoint: every later body
// either lies inside i, contains i, or is disjoint from it. Pairs of rectilinear bodies are
// decided exactly (their intersection on their face planes); a pair with a solid is decided
// by bounds (disjoint) or, when the container is convex (a box, a cylinder, a prism whose
// outline turns one way with outward arcs), by the inside test of every vertex of the other
// (closed, within 1e-9 of the bounds' diagonal). Materials whose volume depends on a pair that
// is neither, or on a body reaching out of the domain (meshed clipped), are reported with
// known = false.
#pragma once

#include <vector>

#include "core/model.h"
#include "core/solids.h"

namespace hexmesh {

struct ExactVolume {
  int material = 0;
  double volume = 0.0;  // model length units cubed
  bool known = true;
};

// One entry per material of the model (domain and bodies), sorted by material id.
std::vector<ExactVolume> ExactMaterialVolumes(const Model& model, const PreparedSolids& solids);

// The exact volume of one body's own shape (arcs and cylinders exact; a triangle surface's
// enclosed volume).
double BodyExactVolume(const Body& body, const PreparedSolid* solid);

}  // namespace hexmesh
