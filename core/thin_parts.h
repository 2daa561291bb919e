// Thin parts of solids: where a solid is thinner than a few cells of the requested density,
// centroid labelling would miss it (a plate a quarter of a cell thick owns no hex centre), so
// shape recognition adds bubbles that refine the cells there to a fraction of the thickness.
//
// The thickness at a surface point p with outward normal n is the distance along -n to where
// the solid ends (exact inside tests, bisection to 1/1000 of the local size), counted only
// when the wall it leaves through faces the first one (normals more than 150 degrees apart:
// a layer or a wedge sharper than 30 degrees, not the corner of a prism). Points are sampled
// over every triangle at half the local size (the explicit bubbles' size there, or the base
// size).
#pragma once

#include <vector>

#include "core/model.h"
#include "core/solids.h"

namespace hexmesh {

struct ThinPartOptions {
  // Cells wanted across a thin part; parts thinner than this many local cells are refined.
  // Dimensionless, >= 1, default 2 (the 27-tree's sizes step by 3, so a part gets 2 to 6
  // cells across).
  double cells_across = 2.0;
  // Bubbles a request may get this way before the refinement's own budget check; beyond it
  // the samples are thinned out (every k-th). Default 200,000.
  std::size_t max_bubbles = 200'000;
};

// The bubbles for the thin parts of the model's solids (empty when none is thin).
std::vector<Bubble> ThinPartBubbles(const Model& model, const PreparedSolids& solids, const ThinPartOptions& options);

}  // namespace hexmesh
