// Boundary fitting (the paper's mapping from the divided rectangular model back to the shape
// model) for bodies that are not rectilinear: cylinders, prisms with arcs or slanted edges,
// triangle surfaces and CAD files. Runs after BuildMesh and before ImproveQuality:
//
//   1. label: every hex gets the material of the last body whose solid contains its centroid
//      (exact inside tests, core/solid_index.h), so cells cut by a curved face go to the side
//      that owns their centre;
//   2. pillow: the interfaces that lie on a solid's surface get a padding layer of hexes on
//      each side (the nodes of those interfaces are split, and every interface quad becomes
//      two new hexes), so that afterwards no hex has more than one face on a curved interface;
//   3. project: the interface nodes move onto the true surface: onto the rim of a planar face
//      when they lie on one of the solid's exact axis planes (feature edges and corners where
//      a curved face meets a planar one are kept), onto the line where two such planes meet,
//      else to the closest surface point; nodes on the domain box stay on its sides;
//   4. place and untangle: the padding layer's inner nodes are set off the surface by a
//      fraction of the local edge length, then smoothed (constrained Laplacian, keeping
//      every hex's scaled Jacobian from falling below the untangle floor where possible);
//   5. the boundary quads and their tags are rebuilt for the new hexes.
// Rectilinear bodies (boxes, axis-parallel prisms) are untouched: their faces lie on the DRM
// planes and stay exact. A mesh without non-rectilinear bodies is left bit-identical.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/hex_mesh.h"
#include "core/model.h"
#include "core/result.h"
#include "core/run_context.h"
#include "core/solids.h"

namespace hexmesh {

enum class PaddingLayers {
  kNone,      // project only (staircase cells adjacent to curved faces may flatten)
  kBothSides, // a padding layer on each side of every fitted interface (default)
};

struct FitOptions {
  PaddingLayers padding = PaddingLayers::kBothSides;
  // Offset of the padding layer's inner nodes from the surface, as a fraction of the mean
  // length of the node's incident hex edges. Dimensionless, (0, 1), default 0.35.
  double padding_offset = 0.35;
  // Smoothing sweeps over the nodes near fitted interfaces (each sweep visits every node of
  // the padding layer and the next ring once).
  int smoothing_sweeps = 8;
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

struct FitFigures {
  std::uint64_t solids = 0;              // non-rectilinear bodies fitted
  std::uint64_t hexes_relabelled = 0;    // hexes whose material changed in step 1
  std::uint64_t interface_quads = 0;     // quads on solid surfaces (before padding)
  std::uint64_t interface_nodes = 0;     // nodes projected onto solid surfaces
  std::uint64_t feature_nodes = 0;       // of them, kept on a planar face's rim or a plane line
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
  std::vector<MaterialVolumeError> volumes;  // one per material with hexes, sorted by material
  double seconds = 0.0;
};

// Fits `mesh` (as BuildMesh made it from `model`) to the model's solids. `solids` are the
// prepared solids of the model (PrepareSolids), in body order. With no solids it only fills
// `volumes` (rectilinear bodies are exact) and leaves the mesh bit-identical.
// Errors: kInvalidArgument for bad options, kCancelled when ctx's flag is raised.
Result<FitFigures> FitBoundaries(HexMesh& mesh, const Model& model, const PreparedSolids& solids,
                                 const FitOptions& options, const RunContext& ctx);

}  // namespace hexmesh
