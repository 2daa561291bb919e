// CheckSurface: checks and repairs a closed triangle surface before it is used as a body.
//
// In order (the first failing check is the error; messages name triangles by their index in
// the input surface, and vertices by their input index and position):
//   1. shape: vertices.size() and triangles.size() multiples of 3, indices in range, at most
//      options.max_triangles triangles, at least one triangle.
//   2. finite coordinates (a NaN or infinity is an error naming the vertex) and
//      |coordinate| <= options.max_abs_coordinate (default 1e9; it also keeps the exact
//      predicates of core/exact_predicates.h exact).
//   3. repairs: exactly coincident vertices are merged, unreferenced vertices removed;
//      degenerate triangles (a repeated vertex, or three exactly collinear ones) are dropped
//      with a note. A dropped collinear triangle that bridged a T-junction leaves the
//      surface open there, which step 4 then reports.
//   4. closed: every edge is used by exactly two triangles. An edge used once is an "open
//      edge" error naming a triangle and the edge's end positions; more than twice is a
//      "non-manifold edge" error.
//   5. consistently oriented: the two triangles of every edge traverse it in opposite
//      directions, else an error naming both triangles.
//   6. manifold vertices: the triangles around every vertex form one fan. Two shells that
//      share just a vertex (e.g. two cubes touching at a corner, whose coincident corners
//      were merged in step 3) are an error.
//   7. orientation: the signed volume must be nonzero; if it is negative the surface is
//      inward, every triangle is flipped and the report says so (flipped = true).
//      Multiple shells are allowed (a cavity's shell is correctly inward-facing inside
//      an outward one); the decision is made on the total signed volume.
//   8. no self-intersection (unless options.check_self_intersection is false): exact
//      triangle-triangle tests between every pair of triangles whose bounding boxes
//      overlap (a uniform grid finds the pairs). Triangles that share no vertex must not
//      touch at all: a vertex of one lying on another, touching edges, crossing or
//      coplanar overlap are all errors. Triangles that share one vertex must meet only in
//      it; triangles that share an edge must meet only in it (a coplanar fold-back is an
//      error).
//      Cost: near linear for well-shaped triangles; k long slivers fanned around one
//      vertex (a circular cap exported as a fan) overlap in their boxes and cost O(k^2)
//      pair tests (a 2048-sided fan cap: about 3 s).
//
// On success `surface` holds the repaired surface (merged, compacted, degenerate triangles
// removed, outward). On error `surface` is left in an unspecified but valid state.
// Pure computation: no I/O, no printing, never throws; polls ctx.cancel (kCancelled).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

#include "core/result.h"
#include "core/run_context.h"
#include "core/triangle_surface.h"

namespace hexmesh {

struct SurfaceCheckOptions {
  double max_abs_coordinate = 1e9;
  std::size_t max_triangles = 50'000'000;
  bool check_self_intersection = true;
};

struct SurfaceReport {
  std::size_t triangles = 0;           // after the repairs
  std::size_t vertices = 0;            // after merging
  std::size_t input_triangles = 0;
  std::size_t dropped_degenerate = 0;  // triangles removed in step 3
  std::size_t merged_vertices = 0;     // coincident vertices merged into others
  bool flipped = false;                // the input was inward and was turned
  double signed_volume = 0.0;          // of the returned (outward) surface: > 0
  Eigen::Vector3d bbox_min = Eigen::Vector3d::Zero();
  Eigen::Vector3d bbox_max = Eigen::Vector3d::Zero();
  std::vector<std::string> notes;      // human-readable repairs (dropped, merged, flipped)
};

Result<SurfaceReport> CheckSurface(TriangleSurface& surface, const SurfaceCheckOptions& options,
                                   const RunContext& ctx);

}  // namespace hexmesh
