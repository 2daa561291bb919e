// The quality-improvement stage (after BuildMesh, before MeasureQuality): raises the worst
// hexes by moving free nodes. Templates on stretched base cells (thin DRM intervals) inherit
// the stretch in their fixed face patterns; moving the nodes of the poor hexes to maximise the
// minimum scaled Jacobian of their incident hexes repairs most of it.
//
// What moves: only nodes of hexes whose scaled Jacobian is below the target. Of those, a node
// inside one material and off the boundary moves freely; a node inside a planar patch of a
// material interface or of a domain side (all its boundary quads on one axis plane) slides
// within that plane; a node inside one fitted solid's curved surface (SurfaceSlides, from
// the fit) slides along that surface (CurvedNodes), and a node on one fitted solid's sharp edge
// (SurfaceSlides::edges) along that edge; every other node (boundary edges and corners, the
// corners of the sharp edges) stays put. So the boundary quads stay on their planes and tile
// the same regions, and the per-material volumes of axis-aligned models (sums of trilinear hex
// volumes = integrals over the unchanged boundary surfaces) stay exact; on curved surfaces the
// nodes stay on the surface and the volumes change by the chords' second order. A move is
// accepted only if the minimum scaled Jacobian of the node's incident hexes does not decrease
// (and it or the smoothed minimum rises), no hex that was at or above the target falls
// below it, and no hex that is not inverted becomes inverted: the mesh minimum never
// decreases, and neither the count below the target nor the count of inverted hexes grows.
// The worst hexes are raised first, in levels of 0.05 up to the target. Then, when given fitted
// surfaces to slide on (GenerateMesh: the 3D method's), the polish (ImproveOptions::polish)
// runs the same once more towards 0.5, holding every hex at or above the first target there.
// Memory: a byte per node plus the neighbourhood's own incidence. Deterministic (sequential
// sweeps).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <vector>

#include "core/edge_slide.h"
#include "core/hex_mesh.h"
#include "core/result.h"
#include "core/run_context.h"

namespace hexmesh {

enum class ImproveMode {
  kOff,          // the mesh is left as built
  kBadElements,  // work on the hexes below target_min_sj only
};

enum class BoundaryNodes {
  kFixed,         // every node on a material interface or the domain box stays put
  kSlideInPlane,  // nodes inside a planar boundary patch may move within its plane
};

// The directions a node climbs along (each with a backtracking line search on the true
// minimum of its hexes' scaled Jacobians; a small pattern search along the axes when both fail).
enum class Ascent {
  kSoftMin,              // the gradient of the soft minimum of the corner values alone
  // Also the least-norm direction of the active corners' gradients (Freitag and Plassmann's
  // max-min ascent), the better of the two steps taken: it climbs where corners tie or hexes
  // are held at their floor, where the soft-min's gradient trades one against the other and
  // stalls (a triangular prism's acute corner on a domain side: 0.277 -> 0.328).
  kSoftMinAndActiveSet,
};

// Nodes on curved surfaces (the fitted solids' interfaces) that may slide on them, and how a
// point is put on a surface; and nodes on the solids' sharp edges that may slide along them.
// Without it (or with CurvedNodes::kFixed) such nodes stay put.
struct SurfaceSlides {
  std::vector<std::uint32_t> nodes;  // sorted, unique mesh node indices
  std::vector<int> surface;          // per entry of `nodes`: the surface it lies on
  // The point of surface `s` closest to p, and the unit outward normal there. Must be
  // deterministic and thread-compatible (called from the caller's thread only).
  std::function<void(int s, const Eigen::Vector3d& p, Eigen::Vector3d* on, Eigen::Vector3d* normal)> project;
  // Sorted by node, none of them among `nodes`. With ImproveOptions::edge_nodes
  // kSlideAlongEdge, a node slides along its edge only while it is on it (within 1e-9 of its
  // reach: a node the fit let go and nothing put back stays put), in the runs where the
  // surfaces' nodes slide; a step is refused beyond the reach or where the tessellated edge
  // turns by more than 30 degrees.
  std::vector<EdgeSlide> edges;
};

// How the nodes in SurfaceSlides move. Sliding, a node moves along its surface: each step is
// taken in the tangent plane and put back on the surface; a step whose normal turns by more
// than 30 degrees (across a rounded edge) is refused. The volumes then change by the chords'
// second order.
enum class CurvedNodes {
  kFixed,            // they stay put
  kSlideOnSurface,   // they slide from the start
  // The stage runs with them fixed, and where hexes stay below the target once more with them
  // sliding (default). The ascent is greedy and path dependent: sliding from the start ended
  // lower in 42 of the 330 cylinders of bench/tilted_cylinders.py's along-axis and on-side
  // sets (0.351 -> 0.318 the most) and higher in 27.
  kSlideWherePoor,
};

// How the nodes in SurfaceSlides::edges move (in the runs where the surfaces' nodes slide, as
// curved_nodes says). Held, the rim nodes of an edge the lattice meets obliquely pin the hexes
// around them; sliding, they even out along the rim. Greedy like the rest of the ascent: slid
// in every run, the 117 tilted cylinders of bench/fit3d_speed.py lost rim nodes in 3 cases and
// gained in 1, so GenerateMesh slides them only in a last restoring (GenerateOptions::edge_sliding,
// which sets this; bench/results/2026-12-21-edge-slides.txt).
enum class EdgeNodes {
  kFixed,           // they stay put (default)
  kSlideAlongEdge,  // each slides along its edge, within its reach
};

// Whether the stage goes on past target_min_sj to ImproveOptions::polish_target. The 3D
// method's padding and pillow hexes stop the ascent at the target: hexes raised just to it hold
// their neighbours' nodes, so the worst of them stay a little above the fit's bar (the 117
// tilted cylinders of bench/fit3d_speed.py: 22 below 0.35, worst 0.301). With the target
// raised to 0.5 for a second run, those hexes are worked on too and the worst rise (one of
// them 0.301 -> 0.409, at 0.4 s more of a 17 s run). Elsewhere the same run costs more than it
// gives: the e-core example 15.6 s on a 4.0 s run, the plate with a hole 1.0 s on 0.33 s (their
// hexes below 0.5 are the many stretched templates), TEAM 7 from primitives (the 2.5D
// method's walls) 0.450 -> 0.500 but its stage 0.31 -> 1.02 s (0.24 -> 0.75 s on its
// rectilinear twin: the stretched templates). Hence the default; a request asks for kAlways
// with quality.polish (the TEAM 7 examples do).
enum class Polish {
  kOff,
  // Only when the stage is given fitted surfaces to slide on (a SurfaceSlides with nodes and
  // `project`, or edges that edge_nodes lets slide, whatever curved_nodes says; GenerateMesh
  // gives them to the polish for models the 3D method fits only) (default).
  kWithCurvedSurfaces,
  kAlways,
};

struct ImproveOptions {
  ImproveMode mode = ImproveMode::kBadElements;
  // Hexes with a scaled Jacobian below it are worked on (their nodes are moved). The work grows
  // with the number of hexes below it: 0.35 costs the e-core example (2.9M hexes, 12,400 below
  // 0.35, min 0.27) about half of BuildMesh's time and reaches 0.35; 0.4 reaches 0.40 there but
  // costs about twice BuildMesh (57k hexes below); 0.5 reaches only ~0.39 there (137k below,
  // held by the many hexes just under 0.5) and 0.495 on cubic base cells. Meshes whose minimum
  // is already above the target (every model with cubic base cells: templates >= 0.476) cost
  // one scaled-Jacobian pass.
  double target_min_sj = 0.35;
  // Sweeps per level over the active work nodes (see improve_quality.cpp); a level ends earlier
  // when a sweep gains nothing.
  int max_sweeps = 12;
  // Nodes inside a planar patch of a material interface or of a domain side (all their boundary
  // quads on one axis plane) may slide within that plane (kSlideInPlane), or stay put (kFixed).
  BoundaryNodes boundary_nodes = BoundaryNodes::kSlideInPlane;
  // Accepted moves per node per visit (each the better step of the line searches of `ascent`).
  int steps_per_visit = 1;
  Ascent ascent = Ascent::kSoftMinAndActiveSet;
  CurvedNodes curved_nodes = CurvedNodes::kSlideWherePoor;
  EdgeNodes edge_nodes = EdgeNodes::kFixed;
  // After the target, the stage runs once more with this as its target (the curved surfaces'
  // nodes as curved_nodes says) when `polish` applies, the minimum is below it and no hex is
  // left inverted (the first run went through every level up to its target and left them:
  // the fit's tangled attempts would take ten levels more each, for nothing). The guarantees hold for
  // both runs: the minimum never decreases, no hex becomes inverted, and no hex at or above
  // target_min_sj after the first run falls below it. Scaled Jacobian, (target_min_sj, 1];
  // at or below target_min_sj: no polish. Default 0.5 (the aim).
  double polish_target = 0.5;
  Polish polish = Polish::kWithCurvedSurfaces;
};

struct ImproveFigures {
  double target_min_sj = 0.0;  // the options' target
  double min_sj_before = 0.0;
  double min_sj_after = 0.0;
  std::uint64_t hexes_below_target_before = 0;
  std::uint64_t hexes_below_target_after = 0;
  std::uint64_t work_nodes = 0;      // nodes of the hexes below the target
  std::uint64_t free_nodes = 0;      // of them, the ones free to move (inside one material)
  std::uint64_t sliding_nodes = 0;   // the ones that may slide within a boundary plane
  std::uint64_t surface_nodes = 0;   // the ones that may slide on a curved surface (SurfaceSlides)
  std::uint64_t edge_nodes = 0;      // the ones that may slide along a sharp edge (SurfaceSlides::edges; the first run's, as the others)
  std::uint64_t nodes_moved = 0;     // free nodes whose position changed
  std::uint64_t hexes_touched = 0;   // hexes incident to a work node (the only ones that can change)
  int sweeps = 0;
  double seconds = 0.0;
  // The polish (ImproveOptions::polish): whether it ran, and the minimum it started from (the
  // first run's) and the hexes still below polish_target at its end (min_sj_after and
  // hexes_below_target_after are the final ones, counted against target_min_sj).
  bool polished = false;
  double polish_target = 0.0;  // the options' polish_target when it ran
  double min_sj_before_polish = 0.0;
  std::uint64_t hexes_below_polish_target_after = 0;
};

// Improves `mesh` in place. Never fails on a valid mesh; returns kInvalidArgument for bad
// options and kCancelled when ctx's cancel flag is raised (then the mesh is still valid, every
// move made so far having been accepted, but only partly improved), and kInvalidArgument for
// a polish_target outside (-1, 1]. With mode kOff, or when no hex is below the target and the
// polish does not apply (ImproveOptions::polish) or no hex is below its target, the mesh is
// left bit-identical.
Result<ImproveFigures> ImproveQuality(HexMesh& mesh, const ImproveOptions& options, const RunContext& ctx,
                                      const SurfaceSlides* slides = nullptr);

// The polish alone (ImproveQuality runs it last): `so_far` are the figures of the mesh as it is
// now (its min_sj_after and hexes_below_target_after must be the mesh's). Returns them with the
// polish's (polished, min_sj_before_polish, the final minimum and counts), or unchanged when it
// does not apply (ImproveOptions::polish; the mesh is then untouched). For callers that change
// the mesh between the two (GenerateMesh puts the fit's released nodes back first). Errors as
// ImproveQuality's.
Result<ImproveFigures> PolishQuality(HexMesh& mesh, const ImproveOptions& options, const ImproveFigures& so_far,
                                     const RunContext& ctx, const SurfaceSlides* slides = nullptr);

}  // namespace hexmesh
