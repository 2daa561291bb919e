// Curvature-based size on top of the bubbles (issue 4): where a solid's smooth surface curves
// with radius R, the cells along it are refined to at most Density::curvature_size * R.
//
// Why: the fitted faces are bilinear, so a curved face is met by chords. Chords of length h
// on a circle of radius R miss (h/R)^2 / 6 of its area (a regular n-gon holds
// n sin(2 pi / n) / (2 pi) of the disc; with 2 pi / n = h / R that is 1 - (h/R)^2 / 6 + ...),
// so a thin cylinder meshed at the bubbles' size alone loses more than the 0.5 % of
// its volume (radius 5 at size 1.5: -0.9 %). 0.15 keeps that loss near 0.4 % (the 27-tree's
// sizes step by 3, so the cells come out up to 3 times finer). It is the request's choice
// (0 by default): along a face the lattice meets obliquely, the 27-tree's template closure
// fills much of the region around it with the finest cells (TEAM 7's coil at 0.15: 265k
// hexes become more than 4M), so the cost can be large.
//
// The radius is estimated on the surface's triangles: corner normals average the normals of
// the triangles at the vertex within smooth_angle_deg of the triangle's own (so a sharp edge
// does not blend its faces), and across each edge R = length / angle between its corner
// normals; a triangle takes its smallest. Flat triangles give none.
#pragma once

#include <cstddef>
#include <vector>

#include "core/model.h"
#include "core/solids.h"

namespace hexmesh {

struct CurvatureOptions {
  // Triangles whose normals differ by more than this meet at a sharp edge (degrees, as
  // FitBoundaries' sharp edges), default 30.
  double smooth_angle_deg = 30.0;
  // Bubbles a request may get this way before the refinement's own budget check; beyond it
  // the samples are thinned out (every k-th). Default 200,000.
  std::size_t max_bubbles = 200'000;
};

// Bubbles where the requested size along a curved face of a solid exceeds
// model.density.curvature_size times its radius: centred on the surface about one target size
// apart, radius and size the target size (rounded down to steps of 2^(1/8)). Empty when no
// face is curved that tightly, or curvature_size is 0.
std::vector<Bubble> CurvatureBubbles(const Model& model, const PreparedSolids& solids, const CurvatureOptions& options);

}  // namespace hexmesh
