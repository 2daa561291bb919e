// The quality-improvement stage (after BuildMesh, before MeasureQuality): raises the worst
// hexes by moving free nodes. Templates on stretched base cells (thin DRM intervals) inherit
// the stretch in their fixed face patterns; moving the nodes of the poor hexes to maximise the
// minimum scaled Jacobian of their incident hexes repairs most of it.
//
// What moves: only nodes of hexes whose scaled Jacobian is below the target, and of those only
// the free ones: not on the domain box
// and with all incident hexes in one material. Nodes on the domain box or on a material
// interface never move, so the boundary quads are unchanged and the per-material volumes
// (sums of trilinear hex volumes, i.e. integrals over the unchanged boundary surfaces) stay
// exact. A move is accepted only if the minimum scaled Jacobian of the node's incident hexes
// does not decrease (and the smoothed minimum rises), and no hex that was at or above the
// target falls below it: the mesh minimum never decreases and the count below the target
// never grows. Memory: a byte per node plus the neighbourhood's own incidence.
#pragma once

#include <cstdint>

#include "core/hex_mesh.h"
#include "core/result.h"
#include "core/run_context.h"

namespace hexmesh {

enum class ImproveMode {
  kOff,          // the mesh is left as built
  kBadElements,  // work on the hexes below target_min_sj only
};

struct ImproveOptions {
  ImproveMode mode = ImproveMode::kBadElements;
  // Hexes with a scaled Jacobian below it are worked on (their nodes are moved).
  double target_min_sj = 0.35;
  // Gauss-Seidel sweeps over the work nodes; stops earlier when a sweep changes nothing.
  int max_sweeps = 12;
  // Nodes inside a planar patch of a material interface or of a domain side (all their boundary
  // quads on one axis plane) may slide within that plane. Off: every boundary node stays put.
  bool slide_on_planes = true;
  // Accepted moves per node per visit (each a line search along the soft-min gradient).
  int steps_per_visit = 1;
};

struct ImproveFigures {
  double min_sj_before = 0.0;
  double min_sj_after = 0.0;
  std::uint64_t hexes_below_target_before = 0;
  std::uint64_t hexes_below_target_after = 0;
  std::uint64_t work_nodes = 0;      // nodes of the hexes below the target
  std::uint64_t free_nodes = 0;      // of them, the ones free to move (inside one material)
  std::uint64_t sliding_nodes = 0;   // the ones that may slide within a boundary plane
  std::uint64_t nodes_moved = 0;     // free nodes whose position changed
  std::uint64_t hexes_touched = 0;   // hexes incident to a work node (the only ones that can change)
  int sweeps = 0;
  double seconds = 0.0;
};

// Improves `mesh` in place. Never fails on a valid mesh; returns kInvalidArgument for bad
// options and kCancelled when ctx's cancel flag is raised (then the mesh is still valid, every
// move made so far having been accepted, but only partly improved). With mode kOff or when no
// hex is below the target, the mesh is left bit-identical.
Result<ImproveFigures> ImproveQuality(HexMesh& mesh, const ImproveOptions& options, const RunContext& ctx);

}  // namespace hexmesh
