// The meshing pipeline: named, public stages, each separately tested and each returning its
// figures, and a short driver (GenerateMesh) that runs them in order.
//
//   ValidateModel -> RecognizeShapes (PrepareSolids, core/solids.h) -> [ApplyDrmEdits]
//                 -> PlanRefinement -> BuildMesh -> FitBoundaries (core/fit_boundaries.h)
//                 -> ImproveQuality (core/improve_quality.h) -> MeasureQuality
//
// Paper: Nagakura, Noguchi, Yamashita, Cingoski, "Automatic Hexahedral Mesh Generation for FEM
// Using Shape Recognition Technique and Tree Method", IEEE Trans. Magn. 38(2), 2002.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/curvature_sizing.h"
#include "core/divided_model.h"
#include "core/fit_boundaries.h"
#include "core/hex_mesh.h"
#include "core/improve_quality.h"
#include "core/model.h"
#include "core/quality.h"
#include "core/restore_feature_nodes.h"
#include "core/result.h"
#include "core/run_context.h"
#include "core/solids.h"
#include "core/thin_parts.h"

namespace hexmesh {

// Checks every rule of the request schema; the message names the field path and the value,
// e.g. "bodies[1].box: min.x (5) must be < max.x (2)".
Status ValidateModel(const Model& model);

struct RecognizeOptions {
  // Planes closer than merge_tolerance * the smallest target size near them are merged into
  // one (the paper's thin-area case, Fig. 5a). Dimensionless, default 0.05.
  double merge_tolerance = 0.05;
  // Tessellation and checks of the non-rectilinear bodies (PrepareSolids).
  SolidOptions solids;
  // Refinement of the solids' thin parts (ThinPartBubbles).
  ThinPartOptions thin_parts;
  // Refinement along the solids' curved faces (CurvatureBubbles).
  CurvatureOptions curvature;
};

// A body whose volume in the DRM differs from its exact volume (merged planes shrank it).
struct LostVolume {
  std::string body;
  int body_index = 0;
  double exact_volume = 0.0;  // of the body's own shape (before later bodies override it)
  double drm_volume = 0.0;    // of the same shape snapped to the DRM planes
};

struct Recognition {
  DividedModel drm;
  // The non-rectilinear bodies as checked solids (one entry per body, null for rectilinear
  // ones). Their axis-aligned planar faces give DRM planes; the blocks' materials come from
  // the rectilinear bodies only (solids own hexes by the inside test of FitBoundaries).
  PreparedSolids solids;
  // Bubbles that refine the solids' thin parts (ThinPartBubbles) and curved faces
  // (CurvatureBubbles); PlanRefinement adds them to the request's own.
  std::vector<Bubble> solid_bubbles;
  std::vector<LostVolume> lost;  // empty when every body keeps its volume
  std::size_t merged_planes = 0;
};

// Step 1 of the paper: body faces give planes per axis (for solids: their axis-aligned planar
// faces, PrepareSolids); planes closer than the tolerance are merged; each block gets the
// material of the last rectilinear body that owns it (or the domain's).
// divisions[i] = ceil(length / base size) per interval.
Result<Recognition> RecognizeShapes(const Model& model, const RecognizeOptions& options,
                                    const RunContext& ctx);

// Step 2 (interactive control): check a user-edited DRM against the recognized one and return
// the DRM to mesh. Allowed edits: division counts (>= 1), moved planes (strictly increasing,
// the first and last stay the domain bounds), block materials (known material ids).
// Block materials are re-derived from the bodies when the user left them as recognized, so
// body faces on a moved plane move with it.
Result<Recognition> ApplyDrmEdits(const Model& model, const Recognition& recognized,
                                  const DividedModel& edited);

enum class BalanceRule {
  kVertex,  // leaves that share any point differ by at most one level (needed by templates)
};

// Extruded solids (core/extrusion.h) with a cap on a domain side. The 2.5D fit moves their
// wall nodes within cross-section planes and holds those on the side in the side's plane; a
// transition template in a leaf at the side (the lattice graded along the axis there, where
// the bubbles end short of the side) puts a coarse face on the side and finer cross-sections
// just inside, and its wall quads between a node held on the side's rim and nodes of the next
// cross-section at other angles are slivers no placement makes valid (a cylinder along x
// from the side x = -20 of a 40^3 box at bubble size 1.5 kept 2 inverted hexes, min -0.33).
enum class CapsOnSides {
  kUngraded,   // leaves on the side that the solid's rim crosses are split until none has a
               // transition template (finer cells touching it); the grading moves inward (default)
  kAsPlanned,  // no refinement of its own
};

// Transition templates in a stretched base cell (a DRM interval much thinner than the base
// size: a body's face half a cell from a domain side or from another body's face) are sheared
// by the stretch: their diagonal edges cross the thin direction, and no node placement helps
// (a box with its face 0.5 from the side of a 40^3 box at base size 4: min 0.095).
enum class ThinCells {
  kUngraded,   // leaves in base cells stretched beyond RefineOptions::thin_cell_aspect are split
               // until none has a poor template (thin_template_sj), so the grading happens in
               // the unstretched cells beside them; if that would add more than
               // thin_cell_growth times the plan's hexes, the plan stays as it was (default)
  kAsPlanned,  // no refinement of its own
};

struct RefineOptions {
  int max_level = 6;  // deepest 27-tree level below a base cell (size / 3^level)
  BalanceRule balance = BalanceRule::kVertex;
  CapsOnSides caps_on_sides = CapsOnSides::kUngraded;
  ThinCells thin_cells = ThinCells::kUngraded;
  // A base cell is stretched when its longest side exceeds this many times its shortest (a
  // cube's templates reach scaled Jacobian 0.48; stretched by 2 in one axis, 0.29).
  double thin_cell_aspect = 2.0;
  // In stretched cells, a leaf is split when its template, on the leaf's box, has a hex below
  // this scaled Jacobian (the improvement stage lifts milder ones; 0.24 at a stretch of 2.5).
  double thin_template_sj = 0.25;
  // The largest growth (added hexes / the plan's hexes) that refinement may cost; above it the
  // plan is kept as it was (and a warning says so).
  double thin_cell_growth = 0.5;
};

// Steps 3-4: the base grid and the balanced, template-closed 27-tree. Opaque to callers.
struct RefinementPlan;
struct RefinementPlanDeleter {
  void operator()(RefinementPlan* plan) const;
};
using RefinementPlanPtr = std::unique_ptr<RefinementPlan, RefinementPlanDeleter>;

struct RefinementFigures {
  std::array<int, 3> base_cells{};    // base grid size per axis
  std::uint64_t leaves = 0;           // tree leaves after balancing and closure
  std::vector<std::uint64_t> leaves_per_level;
  std::uint64_t estimated_hexes = 0;  // exact count BuildMesh will make
  std::uint64_t closure_refinements = 0;  // leaves split only to make template patterns legal
  std::uint64_t cap_side_refinements = 0;  // leaves split by CapsOnSides::kUngraded
  std::uint64_t thin_cell_refinements = 0;  // leaves split by ThinCells::kUngraded
  // When that refinement was refused (over thin_cell_growth or the budget): the leaves that
  // keep their poor templates, and at least how many hexes it would have added (the rounds
  // stop as soon as the tree's leaves alone pass the limit).
  std::uint64_t thin_templates_kept = 0;
  std::uint64_t thin_cell_hexes_refused = 0;
};

struct PlannedRefinement {
  RefinementPlanPtr plan;
  RefinementFigures figures;
};

// Fails with kResourceExhausted before building when the hex count would exceed
// `max_elements` (the request's own budget, or kDefaultMaxElements). The count is bounded
// from below while the tree grows, so an over-budget request is refused before its memory
// is taken.
Result<PlannedRefinement> PlanRefinement(const Model& model, const Recognition& recognition,
                                         const RefineOptions& options, std::uint64_t max_elements,
                                         const RunContext& ctx);

// Steps 5-6: templates to hexes, nodes merged by integer lattice keys, tagged boundary quads.
Result<HexMesh> BuildMesh(const Model& model, const PlannedRefinement& plan, const RunContext& ctx);

// What GenerateMesh calls back with the built mesh. It runs on a thread of its own while
// MeasureQuality runs on the caller's thread, so a caller can write or stream the mesh
// meanwhile; both only read the mesh. It must not keep a reference past its return.
// An error it returns ends GenerateMesh with that error (once quality is done).
using MeshBuiltHook = std::function<Status(const HexMesh& mesh)>;

// What GenerateMesh does when ImproveQuality leaves the minimum scaled Jacobian below
// GenerateOptions::extruded_refit_below and only the 2.5D method fitted (no solid of the 3D
// method, which untangles and retries on its own).
enum class ExtrudedRefit {
  kOff,
  kWhenPoor,  // fit and improve again from the built mesh with the 2.5D hexes untangled
              // (FitOptions::extruded_untangling kOn); the better minimum is kept (default)
};

// Whether GenerateMesh meshes once more on another lattice where the 3D method's kept attempt
// leaves places off the sharp edges (edge nodes let go or turns cut; AttemptScore::off):
// where the lattice meets an edge obliquely the same few places stay off whatever the
// attempts' settings, and on a lattice a little finer they are different places or none. The
// 117 tilted cylinders' four cases with rim nodes off (24, 40, 67, 77; 9 nodes in all) held
// every rim node with baseSize 3.9 instead of 4 (1 to 3 attempts, min 0.364-0.413, 9-13 %
// more hexes), as with the cylinder moved by (0.3, 0.2, 0.1)
// (bench/results/2026-12-22-lattice-retry.txt).
enum class LatticeRetry {
  kOff,
  // The DRM again with one more base cell in every interval of at least
  // kLatticeRetryMinDivisions (base cells only shrink, the bubbles' sizes still hold, and short
  // intervals keep theirs), the whole
  // pipeline on it (its own attempts; the element budget checked first), and that mesh kept
  // when the judge (AttemptJudge::Better) ranks it above the first (default). Not made when
  // the caller gave drm_edits (the division counts are the user's); a second plan of another
  // tree depth is not used (fewer base-cell sides can take a bubble across a level). The
  // caller's cancel flag stops the second run too: a deadline reached there fails the request
  // (the first mesh is not returned), and the first mesh stays in memory meanwhile.
  kWherePlacesOff,
};
inline constexpr int kLatticeRetryMinDivisions = 4;

// What GenerateMesh does with the nodes the 3D method's kept fit attempt let off sharp edges
// (FitFigures::released_nodes).
enum class RestoreFeatures {
  kOff,           // they stay where the fit left them, on the faces beside their edges
  kAfterImprove,  // back onto their edges where the improvement stage then keeps every hex at
                  // or above FitOptions::retry_below (RestoreFeatureNodes)
  // The same, and once more after the polish (ImproveOptions::polish) for the nodes still off,
  // when the polish ran and left no hex below the target: the polish raised their hexes, so
  // more can go back at the same bar; then the polish again. In each attempt GenerateMesh
  // improves: with FitAttemptChoice::kByImprovedMesh every 3D-method attempt, before it is
  // judged; with kByFittedMesh the kept one (default). The 117 tilted cylinders: 26 -> 18 rim nodes off (case 67 13 -> 9,
  // case 53 2 -> 0 after 11 attempts instead of 17; bench/results/2026-12-21-restore-after-polish.txt).
  kAfterImproveAndPolish,
};

// Where the improvement runs of the 3D method's attempts slide the nodes on the solids' sharp
// edges along them (ImproveOptions::edge_nodes; FitFigures::edge_slides).
enum class EdgeSliding {
  kNever,  // they stay where the fit and the restorings put them
  // Once more RestoreFeatureNodes, after the restorings restore_features asks for (not with
  // kOff), in an attempt at the fit's bar (FitOptions::retry_below) after them, on the nodes
  // still off their edges, with the edges' nodes sliding; then the polish
  // again where it ran (without it, as after the first restoring, the minimum may end lower,
  // at or above the bar) (default). The attempts that hold every node without it are
  // unchanged, but the judge may now stop at an earlier attempt that holds every node with it:
  // of the 117 tilted cylinders, 15 rim nodes off instead of 18 and 396 attempts instead of
  // 453; 7 cases with their rims held already keep an earlier attempt, 3 with a higher minimum
  // and 4 with a lower one (at or above the target; bench/results/2026-12-21-edge-slides.txt).
  // GenerateMesh sets ImproveOptions::edge_nodes from this (the request's is not used).
  kLastRestoring,
  // In every improvement run (the stage, the restorings, the polishes). Greedy and path
  // dependent: of the 9 tilted cylinders with nodes off, one held every node where it had one
  // off, while 53, 67 and 77 ended with a node more off each (20 off in all instead of 18).
  kEverywhere,
};

// How GenerateMesh chooses among the 3D method's fit attempts (FitOptions::retries).
enum class FitAttemptChoice {
  // FitBoundaries' own choice, by the fitted mesh before the improvement stage (the choice
  // made before 2026-12-21; the kept attempt is then improved and restored as below).
  kByFittedMesh,
  // Each attempt is improved (ImproveQuality, to the target), its released rim nodes put back
  // (RestoreFeatureNodes, unless restore_features is kOff) and then polished
  // (PolishQuality, ImproveOptions::polish; then restored and polished once more, as
  // restore_features says) before it is judged, by the same
  // order as FitBoundaries' (fewest inverted hexes, then reaching FitOptions::retry_below, then
  // the fewest places off the sharp edges: edge nodes off and staircase turns cut, then the
  // highest minimum). The retries stop at the first that reaches
  // ImproveOptions::target_min_sj with every edge node on its edge and no turn cut, or at
  // the attempts that let every edge node go (kFree) once one reaches the bar; the local
  // pillows' retries are passed over when an earlier attempt reaches the bar with every edge
  // node held and no turn cut (AttemptJudge, fit_boundaries.h) (default). Why: the fit's
  // untangling is local and greedy, and the improvement stage's max-min ascent often raises
  // an attempt that the fit judged poor: a tilted cylinder (r 6.48) whose pillowed first
  // attempt left a hex inverted (-0.083, 2 rim nodes let go) ends at 0.360 with all 90 rim
  // nodes held, where the fit's own choice kept an attempt without pillows and 1 of 61 off
  // (bench/results/2026-12-21-attempts-by-improved-mesh.txt). Cost: each retry also runs
  // the improvement and restoring (the first attempt's are run anyway), and an attempt that
  // holds the rims between the bar and the target is retried. MeshResult::improve and
  // restore are the kept attempt's; the stage times ("fit", "improve") cover every attempt.
  kByImprovedMesh,
};

// GenerateMesh guesses one attempt ahead, so more threads than 2 would never be used.
inline constexpr int kMaxAttemptThreads = 2;

struct GenerateOptions {
  RecognizeOptions recognize;
  RefineOptions refine;
  std::optional<DividedModel> drm_edits;  // the user's edited DRM, if any
  std::uint64_t max_elements_cap = 0;      // a caller-wide cap (server); 0 = none
  FitOptions fit;                          // boundary fitting of those bodies after BuildMesh
  ImproveOptions improve;                  // the quality-improvement stage after fitting
  ExtrudedRefit extruded_refit = ExtrudedRefit::kWhenPoor;
  // Scaled Jacobian, [-1, 1]; default 0.3, the bar (at 0, only meshes left inverted
  // were fitted again: bench/tilted_cylinders.py --along-z --random 40 --seed 6 kept two
  // cylinders at 0.121 and 0.191 that the second fit takes to 0.37).
  double extruded_refit_below = 0.3;
  RestoreFeatures restore_features = RestoreFeatures::kAfterImproveAndPolish;
  LatticeRetry lattice_retry = LatticeRetry::kWherePlacesOff;
  EdgeSliding edge_sliding = EdgeSliding::kLastRestoring;
  FitAttemptChoice fit_attempt_choice = FitAttemptChoice::kByImprovedMesh;
  // With kByImprovedMesh, how many of the 3D method's attempts run at once: while the one
  // taken next runs, the one the judge would take after it (if that one changed nothing) runs
  // ahead on another thread, and is stopped when it is not taken. The attempts taken, the
  // mesh and the messages are those of taking them one by one (each attempt depends only on
  // the built mesh and its options); the wall time of a run with retries falls by up to the
  // share of the attempts run ahead. Memory: one more copy of the mesh and its fit per thread
  // (the README cylinder: 129 MB peak with 1, 314 MB with 2; bench/results/2026-12-21-fit3d-speed.txt).
  // 1 or 2 (kMaxAttemptThreads), default 2 (the service machine's cores); 1: one by one.
  int attempt_threads = 2;
  // Called once the refinement is planned, with the exact hex count BuildMesh will make (of the
  // first lattice: a lattice retry's plan is not reported).
  std::function<void(const RefinementFigures& planned)> on_planned;
  MeshBuiltHook on_mesh_built;  // none: GenerateMesh only measures
};

struct MeshResult {
  Recognition recognition;
  RefinementFigures refinement;
  HexMesh mesh;
  QualityReport quality;
  FitFigures fit;          // what FitBoundaries did (interface distances, volume errors, ...)
  ImproveFigures improve;  // what ImproveQuality did (min scaled Jacobian before/after, ...)
  RestoreFigures restore;  // what RestoreFeatureNodes did (all 0 when the fit released no node)
};

// The driver: runs the stages above in order, timing each into quality.stage_seconds
// ("recognize", "refine", "build", "fit" (only when the model has solids), "improve",
// "quality"; the hook's time is the caller's to report, as it overlaps "quality").
Result<MeshResult> GenerateMesh(const Model& model, const GenerateOptions& options,
                                const RunContext& ctx);

}  // namespace hexmesh
