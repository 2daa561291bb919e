// Boundary fitting (the paper's mapping from the divided rectangular model back to the shape
// model) for bodies that are not rectilinear: cylinders, prisms with arcs or slanted edges,
// triangle surfaces and CAD files. Runs after BuildMesh and before ImproveQuality:
//
//   1. label: every hex whose centroid lies in a solid's bounds gets the material of the last
//      body containing its centroid (exact inside tests, core/solid_index.h);
//   2. extruded solids (caps on two planes of one axis, walls parallel to it within 0.5
//      degrees), one after the other: the hexes of the footprint, within 1.5 layers (one more
//      for each extruded solid nested inside) beyond the caps, are bounded by a sheet; the
//      sheet's wall nodes move within their cross-section plane onto the walls (keeping the
//      planes of rectilinear interfaces and domain sides they lie on; nodes on a straight
//      wall stay), and the sheet gets a padding layer on each side. The sheet runs on past the
//      caps, so the cap planes keep a ring of quads along their rims (the rim, a feature edge,
//      is kept) and no hex has two faces on the walls; past the caps it takes only hexes that
//      are axis-aligned boxes as built, and its wall nodes there move less the farther they
//      are from the cap (FitOptions::sheet_past_caps);
//   3. other solids: first their labels are made manifold (where a solid's hexes meet only
//      across an edge or a node, the smallest group there changes sides); the interface
//      nodes move to the closest surface point (kept on the rim of a planar axis face, or the
//      line of two, when they lie in one; on sharp edges and corners of the surface), are
//      smoothed along the surface, and every material next to the surface is padded along
//      its connected interface (copies set off along the true surface normal); then the
//      hexes left below scaled Jacobian 0.5 are untangled and improved; then the padding of
//      each patch of a solid with sharp edges is pillowed, so every edge of the patch's
//      border gets a ring quad on each side (PatchPillows; or, in some retries, only the
//      padding at the edge nodes the untangling let go), and untangled again (nodes inside a
//      material move, surface nodes slide along the surface, nodes on sharp edges along
//      the edge; where hexes stay below FitOptions::retry_below, the edge nodes of those
//      hexes are let go and untangled again, and go back onto their edge afterwards where
//      their hexes allow). An attempt whose worst hex stays below retry_below, or that let
//      edge nodes go, is made again from the input mesh with the settings of
//      FitOptions::retries (the last ones let every edge node go), and the best attempt is
//      kept (GenerateMesh by default judges the attempts itself, after improving each:
//      FitAttemptChoice in pipeline.h);
//   4. the boundary quads and tags of the hexes that changed are rebuilt.
// A padding copy is set off its sheet by padding_offset times the local size (half that
// again for each earlier sheet through the same node; for the 2.5D sheet at most
// extruded_padding_depth of its hexes' depth). Rectilinear bodies are untouched:
// their faces lie on the DRM planes and stay exact. A mesh without solids is left
// bit-identical. Not fully captured: sharp edges of solids that are no extrusions where the
// lattice meets them obliquely are rounded where holding their nodes on them leaves poor
// hexes, with the pillows and without (FitFigures::feature_nodes_released;
// bench/tilted_cylinders.py and the README give how often and how many).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/edge_slide.h"
#include "core/hex_mesh.h"
#include "core/improve_quality.h"
#include "core/model.h"
#include "core/result.h"
#include "core/run_context.h"
#include "core/solids.h"

namespace hexmesh {

enum class PaddingLayers {
  kNone,      // project only (staircase cells adjacent to curved faces may flatten)
  kBothSides, // a padding layer on each side of every fitted interface (default)
};

enum class Untangling {
  kOff,         // the 3D method's fitted nodes stay where projection and padding put them
  kPoorHexes,   // descent on the nodes of the hexes below scaled Jacobian 0.5 (default)
};

// Which group changes sides at a node where a 3D-fitted solid's hexes pinch (meet only
// across an edge or a node).
enum class UnpinchBy {
  kSmallestGroup,   // the group with the fewest hexes (default)
  kNearestSurface,  // the group whose hex centroids lie nearest the solid's surface, in sum
};

// Whose normal sets the 3D method's padding copies of a surface node off the surface (the
// sum of the patches' normals: both on a sharp edge).
enum class PaddingNormals {
  kSnappedPatches,  // the patches feature snapping put the node on (default)
  kPatchesAtNode,   // the patches the node lies on after smoothing along the surface
};

// What the 3D method's untangling may do with the nodes feature snapping put on sharp edges.
enum class FeatureNodes {
  kStayOnFeatures,  // slide along their edge; corners stay (the edges are kept)
  kFree,            // slide along the surface like the others (may leave the edge)
  // held as kStayOnFeatures; then the nodes of the hexes still below FitOptions::retry_below
  // are let go (kFree for them alone) and untangled again, up to three times: the edge is
  // rounded only where holding it leaves poor hexes (FitFigures::feature_nodes_released);
  // the default
  kReleaseWherePoor,
};

// Whether the 2.5D method's fitted hexes are untangled as well (nodes inside a material move;
// the walls' nodes slide along their walls, those on a cap plane, a rectilinear interface or a
// domain side stay).
enum class ExtrudedUntangling {
  kOff,  // left to ImproveQuality, which makes them valid in most cases (default; TEAM 7: 242
         // inverted after fitting, none after; untangled always, TEAM 7 has 8 inverted after
         // fitting and the same final minimum, but the fit takes about twice as long, which
         // would take bench/fit_bench.sh past its 3x)
  kOn,   // GenerateMesh fits again with this when ImproveQuality leaves the minimum below
         // GenerateOptions::extruded_refit_below (axis-aligned thin cylinders: 8 of 35 left
         // inverted without, 3 with, with the sheet's old way past the caps; README)
};

// The 2.5D method's sheet beyond an extruded solid's caps (it runs on 1.5 layers past them).
enum class SheetPastCaps {
  // Only hexes that are axis-aligned boxes as built join it there (a transition template's
  // hexes have slanted faces, along which the padding folds: caps in a graded region of the
  // 27-tree), and its wall nodes move onto the walls' extension the full way on the cap
  // planes, tapering linearly to not at all one local size beyond them (moved the full way,
  // a hex with three corners on the extension becomes a flat fin). The default.
  kTapered,
  // Every hex within reach, wall nodes moved the full way (the method before 2026-12-20:
  // bench/tilted_cylinders.py --along-z, 35 cylinders: 3 left with inverted hexes, none with
  // kTapered; --along-z --random 40, seeds 1 and 2: 13 of 80, none with kTapered).
  kAllProjected,
};

// Whether the 3D method gives each side of its solids' sharp edges a ring of quads. The lattice
// meets an oblique rim in a staircase of mesh edges; where the staircase turns, one interface
// quad has two of its edges on the rim, and with its three corners on the edge it is flat
// across it (without pillows its middle corner is put back onto the patch, and the edge is
// cut there). After the padding and its untangling, the padding hexes on both sides of each
// patch's quads are pillowed (a sheet around them that crosses the interface along the
// patch's border): every edge of the border then has a ring quad on each side with one edge
// on the rim, the turn's middle corner stays on the edge, and its copy, off the edge, takes
// the turn. The mesh is then untangled again. Patches on an exact axis plane are left alone
// (their rims' nodes stay in the plane). Costs about 5% more hexes and three to five times
// the fit's time per attempt (bench/tilted_cylinders.py).
enum class PatchPillows {
  kNone,       // the interface quads as the lattice gives them (the method before 2026-12-20)
  kEachPatch,  // a pillow around the padding of each patch of a solid with sharp edges (default)
  // None first; then, where the untangling left sharp-edge nodes off their edges (and where
  // staircase turns were cut, FitOptions::local_pillows_at), a pillow (per patch, as
  // kEachPatch's) around the padding of the interface quads at them
  // (FitOptions::released_pillow_rings), its border's nodes back onto their edges, and the
  // mesh untangled again. For the cases where the staircase turns at a few rim nodes and
  // the patch-wide pillow's thin hexes tangle (retries; bench/results/2026-12-21-local-pillows.txt,
  // with the cut turns bench/results/2026-12-21-judged-by-cuts.txt).
  kAtReleasedEdgeNodes,
};

// Where PatchPillows::kAtReleasedEdgeNodes pillows (FitOptions::local_pillows_at).
enum class LocalPillowsAt {
  // The interface quads at the sharp-edge nodes the untangling let go (the pillows' seeds
  // before 2026-12-21's judging of cut turns; the judge still counts the cuts).
  kReleasedEdgeNodes,
  // Those and the quads at the staircase turns the middle-corner rule cut (FitFigures::
  // feature_corners_cut): the pillow's border puts each such corner back onto its edge, so
  // the edge runs along mesh edges there again (default).
  kReleasedNodesAndCutTurns,
};

// One attempt of the 3D method (see FitOptions::retries).
struct FitAttempt {
  double untangle_below = 0.5;  // FitOptions::untangle_below
  UnpinchBy unpinch = UnpinchBy::kSmallestGroup;
  PaddingNormals padding_normals = PaddingNormals::kSnappedPatches;
  FeatureNodes feature_nodes = FeatureNodes::kStayOnFeatures;
  PatchPillows patch_pillows = PatchPillows::kEachPatch;
  int released_pillow_rings = 1;  // FitOptions::released_pillow_rings
};

struct FitOptions {
  PaddingLayers padding = PaddingLayers::kBothSides;
  // Offset of the padding copies from their sheet, as a fraction of the mean length of the
  // node's hex edges as built. Dimensionless, (0, 1), default 0.35.
  double padding_offset = 0.35;
  // The 2.5D sheet's copies are also set off at most this fraction of the depth of each hex of
  // their side at the node along the offset, so that they stay inside cells thinner than the
  // offset (a cap a fraction of a cell from a domain side: a cylinder along x with its cap at
  // x = -19.5 in a box from -20 ended with 49 inverted hexes, none with 0.35). Dimensionless,
  // [0, 1), default 0.35; 0: no limit. (The 3D method's copies are not limited: on the nine
  // tilted cylinders of bench/tilted_cylinders.py the limit left one of them inverted.)
  double extruded_padding_depth = 0.35;
  // Sweeps of the along-the-surface smoothing of projected nodes (3D method only; each moves
  // a free surface node half way to the mean of its quad neighbours, then onto the surface).
  int smoothing_sweeps = 8;
  // After padding, the 3D method's poor hexes are untangled: nodes inside a material move
  // freely, nodes on a solid's surface slide along it (possibly off a feature edge).
  Untangling untangling = Untangling::kPoorHexes;
  // Scaled Jacobian below which the 3D method's hexes are untangled and improved. (0, 1],
  // default 0.5 (the aim; bench/results/2026-12-15-tilted-cylinders.txt).
  double untangle_below = 0.5;
  UnpinchBy unpinch = UnpinchBy::kSmallestGroup;
  PaddingNormals padding_normals = PaddingNormals::kSnappedPatches;
  FeatureNodes feature_nodes = FeatureNodes::kReleaseWherePoor;
  ExtrudedUntangling extruded_untangling = ExtrudedUntangling::kOff;
  SheetPastCaps sheet_past_caps = SheetPastCaps::kTapered;
  PatchPillows patch_pillows = PatchPillows::kEachPatch;
  // PatchPillows::kAtReleasedEdgeNodes: the pillowed quads are those with a released node or
  // a cut turn's corner (local_pillows_at) (0), and those sharing a node with them, this many
  // times over (rings of quads). [0, 8], default 1.
  int released_pillow_rings = 1;
  // PatchPillows::kAtReleasedEdgeNodes: what its pillows go around (LocalPillowsAt); default
  // the nodes let go and the cut turns.
  LocalPillowsAt local_pillows_at = LocalPillowsAt::kReleasedNodesAndCutTurns;
  // When an attempt of the 3D method leaves its worst hex below retry_below (scaled Jacobian,
  // [-1, 1], default 0.3, the bar), or reaches it only with nodes let go off sharp
  // edges or staircase turns cut, the fit is made again from the input mesh with each of
  // `retries` in turn: until one reaches it with every edge node held and no turn cut, or,
  // once only kFree attempts are left, until one reaches it at all. Kept: the fewest inverted
  // hexes, then reaching the bar, then the fewest places off the sharp edges (edge nodes let
  // go plus turns cut), then the highest minimum (AttemptJudge). Which settings reach it is chaotic
  // in the node positions (a rounding difference can decide), so further attempts catch most
  // of the cases the first leaves; they cost time only in those cases. (This is
  // FitBoundaries' own rule; GenerateMesh by default judges each attempt after improving it
  // and goes on while the rims are held below the improvement target: FitAttemptChoice in
  // pipeline.h.) The first retries
  // pillow the patches and let edge nodes go only where hexes stay poor, the next ones do the
  // same without the pillows (the pillowed hexes are thinner, and some cases reach the bar
  // only with many rim nodes let go with them, few without), the next ones pillow only the
  // quads at the edge nodes still let go and at the cut turns (kAtReleasedEdgeNodes,
  // local_pillows_at: where the patch-wide pillow's thin hexes tangle at a rim but a turn of
  // the staircase needs its ring quad; rings 1, 2 and 0, then the other settings at ring 1,
  // then at ring 2, then untangling 0.6 with the other unpinching rule and untangling 0.45,
  // both at ring 1; made only when the best attempt before them leaves edge nodes off or turns
  // cut, or misses the bar, AttemptJudge::Makes; the last six come after the sixteen before
  // them, so they are made only where those left places off or missed the bar: on the 117
  // tilted cylinders the four at ring 2 put back every rim node of 3 of the 7 such cases, the
  // fifth follows case 24's rims with 6 nodes off instead of 2 off and 45 turns cut, and the
  // sixth leaves case 67 one rim node off instead of 7, bench/results/2026-12-22-rings-2.txt;
  // as single attempts, the other settings at ring 0 and the first at ring 3 held none of the
  // 7 better, nor nine other pairs of settings and six other thresholds at rings 1 and 2 the
  // four still off but 67), the last ones let every edge node
  // leave its edge, without pillows (validity before crisp edges). Thresholds in (0, 1];
  // empty: one attempt.
  static constexpr PatchPillows kPillows = PatchPillows::kEachPatch, kNoPillows = PatchPillows::kNone,
                                kLocal = PatchPillows::kAtReleasedEdgeNodes;
  double retry_below = 0.3;
  std::vector<FitAttempt> retries = {
      {0.6, UnpinchBy::kSmallestGroup, PaddingNormals::kSnappedPatches, FeatureNodes::kReleaseWherePoor, kPillows},
      {0.35, UnpinchBy::kSmallestGroup, PaddingNormals::kSnappedPatches, FeatureNodes::kReleaseWherePoor, kPillows},
      {0.5, UnpinchBy::kNearestSurface, PaddingNormals::kSnappedPatches, FeatureNodes::kReleaseWherePoor, kPillows},
      {0.5, UnpinchBy::kSmallestGroup, PaddingNormals::kPatchesAtNode, FeatureNodes::kReleaseWherePoor, kPillows},
      {0.5, UnpinchBy::kSmallestGroup, PaddingNormals::kSnappedPatches, FeatureNodes::kReleaseWherePoor, kNoPillows},
      {0.6, UnpinchBy::kSmallestGroup, PaddingNormals::kSnappedPatches, FeatureNodes::kReleaseWherePoor, kNoPillows},
      {0.35, UnpinchBy::kSmallestGroup, PaddingNormals::kSnappedPatches, FeatureNodes::kReleaseWherePoor, kNoPillows},
      {0.5, UnpinchBy::kNearestSurface, PaddingNormals::kSnappedPatches, FeatureNodes::kReleaseWherePoor, kNoPillows},
      {0.5, UnpinchBy::kSmallestGroup, PaddingNormals::kPatchesAtNode, FeatureNodes::kReleaseWherePoor, kNoPillows},
      {0.5, UnpinchBy::kSmallestGroup, PaddingNormals::kSnappedPatches, FeatureNodes::kReleaseWherePoor, kLocal, 1},
      {0.5, UnpinchBy::kSmallestGroup, PaddingNormals::kSnappedPatches, FeatureNodes::kReleaseWherePoor, kLocal, 2},
      {0.5, UnpinchBy::kSmallestGroup, PaddingNormals::kSnappedPatches, FeatureNodes::kReleaseWherePoor, kLocal, 0},
      {0.6, UnpinchBy::kSmallestGroup, PaddingNormals::kSnappedPatches, FeatureNodes::kReleaseWherePoor, kLocal, 1},
      {0.35, UnpinchBy::kSmallestGroup, PaddingNormals::kSnappedPatches, FeatureNodes::kReleaseWherePoor, kLocal, 1},
      {0.5, UnpinchBy::kNearestSurface, PaddingNormals::kSnappedPatches, FeatureNodes::kReleaseWherePoor, kLocal, 1},
      {0.5, UnpinchBy::kSmallestGroup, PaddingNormals::kPatchesAtNode, FeatureNodes::kReleaseWherePoor, kLocal, 1},
      {0.6, UnpinchBy::kSmallestGroup, PaddingNormals::kSnappedPatches, FeatureNodes::kReleaseWherePoor, kLocal, 2},
      {0.35, UnpinchBy::kSmallestGroup, PaddingNormals::kSnappedPatches, FeatureNodes::kReleaseWherePoor, kLocal, 2},
      {0.5, UnpinchBy::kNearestSurface, PaddingNormals::kSnappedPatches, FeatureNodes::kReleaseWherePoor, kLocal, 2},
      {0.5, UnpinchBy::kSmallestGroup, PaddingNormals::kPatchesAtNode, FeatureNodes::kReleaseWherePoor, kLocal, 2},
      {0.6, UnpinchBy::kNearestSurface, PaddingNormals::kSnappedPatches, FeatureNodes::kReleaseWherePoor, kLocal, 1},
      {0.45, UnpinchBy::kSmallestGroup, PaddingNormals::kSnappedPatches, FeatureNodes::kReleaseWherePoor, kLocal, 1},
      {0.5, UnpinchBy::kSmallestGroup, PaddingNormals::kSnappedPatches, FeatureNodes::kFree, kNoPillows},
      {0.6, UnpinchBy::kSmallestGroup, PaddingNormals::kSnappedPatches, FeatureNodes::kFree, kNoPillows},
      {0.35, UnpinchBy::kSmallestGroup, PaddingNormals::kSnappedPatches, FeatureNodes::kFree, kNoPillows},
      {0.5, UnpinchBy::kNearestSurface, PaddingNormals::kSnappedPatches, FeatureNodes::kFree, kNoPillows},
      {0.5, UnpinchBy::kSmallestGroup, PaddingNormals::kPatchesAtNode, FeatureNodes::kFree, kNoPillows},
      {0.6, UnpinchBy::kSmallestGroup, PaddingNormals::kPatchesAtNode, FeatureNodes::kFree, kNoPillows},
      {0.35, UnpinchBy::kSmallestGroup, PaddingNormals::kPatchesAtNode, FeatureNodes::kFree, kNoPillows},
      {0.6, UnpinchBy::kNearestSurface, PaddingNormals::kSnappedPatches, FeatureNodes::kFree, kNoPillows}};
};

// Per-material volume of the mesh against the exact volume of the input solids.
struct MaterialVolumeError {
  int material = 0;
  std::string name;
  double exact_volume = 0.0;  // from the bodies' exact volumes (arcs, cylinders exact)
  double mesh_volume = 0.0;   // sum of the trilinear hex volumes
  double relative_error = 0.0;  // (mesh - exact) / exact
  // False when the exact volume could not be derived: two bodies of the material's
  // neighbourhood overlap without one containing the other (exact_volume is then 0).
  bool exact_known = true;
};

// A node on a sharp edge that the kept attempt left off its edge, and the closest point of
// the edge, where it belongs (RestoreFeatureNodes tries it there again).
struct ReleasedFeatureNode {
  std::uint32_t node = 0;
  Eigen::Vector3d on_edge = Eigen::Vector3d::Zero();
};

// An interface node inside one curved solid's smooth surface (off its sharp edges, the
// domain sides and the rectilinear interfaces): the improvement stage may slide it on that
// surface (GenerateMesh passes these to ImproveQuality).
struct SurfaceNode {
  std::uint32_t node = 0;
  int body = 0;  // index into Model::bodies of the solid whose surface it lies on
};

struct FitFigures {
  std::uint64_t solids = 0;              // non-rectilinear bodies fitted
  std::uint64_t hexes_relabelled = 0;    // hexes whose material changed in step 1
  std::uint64_t hexes_unpinched = 0;     // 3D method: hexes that changed sides so no node pinches
  std::uint64_t interface_quads = 0;     // quads on solid surfaces (before padding)
  std::uint64_t interface_nodes = 0;     // nodes projected onto solid surfaces
  std::uint64_t feature_nodes = 0;       // of them, kept on a planar face's rim, a plane line or an outline corner
  std::uint64_t padding_hexes = 0;       // hexes added by the padding layers
  // The largest distance of an interface node from its true surface, relative to the local
  // size (the mean length of the node's incident hex edges), and the same in length units.
  double max_distance_relative = 0.0;
  double max_distance = 0.0;
  // Largest deviation of the tessellations of analytic shapes from their true surfaces
  // (model length units; 0 for triangle surfaces, which are the true surface).
  double max_tessellation_deviation = 0.0;
  double min_sj_after_fit = 0.0;          // before ImproveQuality
  std::uint64_t inverted_after_fit = 0;   // hexes with scaled Jacobian <= 0 before ImproveQuality
  std::uint64_t attempts = 0;             // fits made (1 + retries taken, FitOptions)
  // False when the kept attempt let the 3D method's nodes on sharp edges leave them
  // (FeatureNodes::kFree): the edges are then rounded where the untangling moved them.
  bool features_held = true;
  // Nodes on sharp edges that the kept attempt let go (FeatureNodes::kReleaseWherePoor); 0 for
  // the other settings (kFree lets every one go: features_held is then false).
  std::uint64_t feature_nodes_released = 0;
  std::vector<ReleasedFeatureNode> released_nodes;  // those nodes (as many as counted above)
  // Staircase turns cut across (3D method, attempts without PatchPillows::kEachPatch): where a
  // quad had three corners on one sharp edge, its middle corner went onto the quad's patch
  // (flat across the edge otherwise), so the edge runs across that quad instead of along its
  // edges. Counted at the end of the fit (a local pillow's border may have put it back); not
  // among feature_nodes or feature_nodes_released; the attempts are judged by both
  // (AttemptScore::off).
  std::uint64_t feature_corners_cut = 0;
  std::vector<SurfaceNode> surface_nodes;  // sorted by node; the released ones are not among them
  // The 3D method's nodes on a sharp edge of one solid (between two of its patches; not its
  // corners, nor nodes on a domain side or plane), the released ones too, sorted by node: the
  // improvement stage may slide them along the edge (GenerateMesh passes them to ImproveQuality
  // in SurfaceSlides::edges). Each carries the piece of its edge through its place, up to the
  // edge's corners; reach: the node's local size, or half the way to the nearer corner of
  // the piece when that is less (a node that near a corner gets no slide).
  std::vector<EdgeSlide> edge_slides;
  // True when the 2.5D method's hexes were untangled (ExtrudedUntangling::kOn: GenerateMesh's
  // second fit after ImproveQuality left hexes inverted).
  bool extruded_untangled = false;
  std::vector<MaterialVolumeError> volumes;  // one per material with hexes, sorted by material
  // Wall time of the fit; with GenerateMesh's attempts, the sum of the attempts taken, each
  // timed on its own (those run ahead overlap others: the sum may exceed the "fit" stage's).
  double seconds = 0.0;
};

// True when a solid goes to the 3D method (neither rectilinear nor an extrusion along an axis).
bool UsesGeneralMethod(const PreparedSolids& solids);

// kInvalidArgument naming the first option out of range (FitBoundaries' own check, retries
// included; GenerateMesh checks them once before its attempts).
Status ValidateFitOptions(const FitOptions& options);

// The options of one attempt: `options` with `attempt`'s settings and no retries (FitBoundaries
// runs its retries so; GenerateMesh too when it judges the attempts by the improved mesh).
FitOptions WithAttempt(const FitOptions& options, const FitAttempt& attempt);

// The figures the 3D method's attempts are judged by (FitOptions::retries): those of the
// fitted mesh (FitBoundaries) or of the improved one (GenerateMesh, FitAttemptChoice).
struct AttemptScore {
  std::uint64_t inverted = 0;  // hexes with scaled Jacobian <= 0
  double min_sj = 0.0;         // the lowest scaled Jacobian, [-1, 1]
  std::uint64_t released = 0;  // sharp-edge nodes left off their edges
  std::uint64_t cut = 0;       // staircase turns cut across (FitFigures::feature_corners_cut)
  // The places where a sharp edge does not run along mesh edges: a node let go rounds it, a
  // cut turn takes it across a quad (both a local defect of about one cell).
  std::uint64_t off() const { return released + cut; }
};

// The score of an attempt with this fit: its sharp-edge counts, and the hexes it is judged by
// (those of the fitted mesh in FitBoundaries, of the improved one in GenerateMesh).
inline AttemptScore ScoreOf(const FitFigures& fit, std::uint64_t inverted, double min_sj) {
  return {inverted, min_sj, fit.feature_nodes_released, fit.feature_corners_cut};
}

// How the 3D method's attempts are chosen and when the retries stop (FitOptions::retries),
// for FitBoundaries' own retries and GenerateMesh's (FitAttemptChoice). Holds a reference to
// the options: they outlive it.
class AttemptJudge {
 public:
  // `held_min`: an attempt that meets the bar holding the edges (HoldsTheEdges) ends the
  // retries once its minimum reaches this too (FitBoundaries: the bar; GenerateMesh: the improvement
  // stage's target, since a later attempt may hold the nodes higher).
  AttemptJudge(const FitOptions& options, double held_min) : options_(options), held_min_(held_min) {}

  // No inverted hex, and the minimum at or above options.retry_below.
  bool MeetsTheBar(const AttemptScore& a) const { return a.inverted == 0 && a.min_sj >= options_.retry_below; }
  // Meets the bar with every edge node on its edge and no staircase turn cut: the sharp edges
  // run along mesh edges everywhere.
  bool HoldsTheEdges(const AttemptScore& a) const { return MeetsTheBar(a) && a.off() == 0; }

  // Whether attempt `r` beats `b`: fewer inverted hexes, then meeting the bar, then (both
  // meeting it) fewer places off the sharp edges (AttemptScore::off: nodes let go plus turns
  // cut), then the higher minimum. So an attempt that keeps the edges at the bar beats one
  // that cuts them for a higher minimum: the issue asks for the edges kept and the bar met
  // (bench/results/2026-12-21-judged-by-cuts.txt).
  bool Better(const AttemptScore& r, const AttemptScore& b) const;

  // Whether the retries stop before retries[next] (next == retries.size(): none left), with
  // `best` the best attempt so far: it holds the edges (HoldsTheEdges: the bar, every edge
  // node, no turn cut) at held_min or above; or it meets the bar and no retry is left, or
  // retries[next] lets every edge node go (FeatureNodes::kFree: it cannot hold more).
  bool Done(const AttemptScore& best, std::size_t next) const;

  // Whether retries[i] is made (call in order, once per retry not Done). The attempts with
  // local pillows (PatchPillows::kAtReleasedEdgeNodes) are made only when the best attempt
  // before the first of them leaves edge nodes off or turns cut (or misses the bar; with
  // LocalPillowsAt::kReleasedEdgeNodes cut turns do not count: those attempts would leave them
  // cut): they hold what others let go, and where all is held they would only trade the
  // patch-wide pillows' ring quads for a higher minimum (the README's cylinder: 178 rim nodes
  // at 0.336 for 118 at 0.379, its rims covered less closely).
  bool Makes(const AttemptScore& best, std::size_t i);

 private:
  const FitOptions& options_;
  double held_min_;
  bool local_pillows_decided_ = false;  // at the first kAtReleasedEdgeNodes retry
  bool local_pillows_ = false;          // whether those attempts are made
};

// What the improvement stage may slide after the fit: fit.surface_nodes on their solids'
// tessellations (the nearest point of `solids`' surface and its normal) and fit.edge_slides
// along their edges. `solids` must outlive the result (its projection refers to them).
SurfaceSlides SurfaceSlidesOf(const FitFigures& fit, const PreparedSolids& solids);

// Fits `mesh` (as BuildMesh made it from `model`) to the model's solids. `solids` are the
// prepared solids of the model (PrepareSolids), in body order. With no solids it only fills
// `volumes` (rectilinear bodies are exact) and leaves the mesh bit-identical.
// Errors: kInvalidArgument for bad options, kCancelled when ctx's flag is raised.
Result<FitFigures> FitBoundaries(HexMesh& mesh, const Model& model, const PreparedSolids& solids,
                                 const FitOptions& options, const RunContext& ctx);

}  // namespace hexmesh
