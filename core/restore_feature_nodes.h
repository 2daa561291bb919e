// Sharp edges back after the improvement stage (between ImproveQuality and MeasureQuality).
// Where boundary fitting's kept attempt let nodes on sharp edges slide onto the faces beside
// them (FitFigures::released_nodes: held there, some hexes stayed below the bar for the fit's
// own untangling), the improvement stage's max-min ascent, which the fit does not have, can
// often still raise those hexes with the nodes on their edges. So: every released node goes
// back onto its edge, the stage runs again, and the result is kept when no hex ends below the
// floor (the bar, or the mesh's minimum before, if that is lower). Otherwise the mesh goes
// back to how it was, the released nodes at the poorest hexes stay released, and the others
// are tried again, for a few rounds; then each node still released alone (but one a round
// already tried alone from the same mesh). The mesh is unchanged unless a try is kept.
#pragma once

#include <cstdint>
#include <vector>

#include "core/fit_boundaries.h"
#include "core/hex_mesh.h"
#include "core/improve_quality.h"
#include "core/result.h"
#include "core/run_context.h"

namespace hexmesh {

struct RestoreOptions {
  // Scaled Jacobian no hex may end below (unless the mesh's minimum before was lower: then
  // that minimum). Default 0.3, the fit's FitOptions::retry_below.
  double bar = 0.3;
  // Rounds of "restore, improve, check" with all the nodes not yet dropped; each drops the
  // released nodes of the hexes left below the floor.
  int max_rounds = 4;
  // Then the nodes still released, one at a time from the mesh as kept, at most this many.
  int max_single = 16;
  ImproveOptions improve;  // the improvement stage run after each restoring (to its target: no polish)
};

struct RestoreFigures {
  std::uint64_t tried = 0;     // released nodes given
  std::uint64_t restored = 0;  // of them, back on their edges in the kept mesh
  int rounds = 0;              // tries made (each one improvement run)
  double min_sj_before = 0.0;  // the mesh's minimum when called
  double min_sj_after = 0.0;   // and at the end (>= min(bar, min_sj_before))
  std::uint64_t hexes_below_target_after = 0;  // hexes below improve.target_min_sj at the end
  std::uint64_t nodes_moved = 0;               // by the kept tries' improvement runs
  double seconds = 0.0;
};

// `released`: FitFigures::released_nodes of the fit that made `mesh` (node ids of `mesh`).
// `slides`: the curved-surface nodes the improvement runs may slide (as ImproveQuality's; the
// released nodes are not among FitFigures::surface_nodes), or none: they stay put.
// Errors: kInvalidArgument for a node id out of range or bad options, kCancelled.
Result<RestoreFigures> RestoreFeatureNodes(HexMesh& mesh, const std::vector<ReleasedFeatureNode>& released,
                                           const RestoreOptions& options, const RunContext& ctx,
                                           const SurfaceSlides* slides = nullptr);

}  // namespace hexmesh
