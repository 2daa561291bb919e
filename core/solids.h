// The non-rectilinear bodies of a model as checked solids: cylinders and prisms with arcs or
// slanted edges are tessellated (core/tessellate.h), inline and CAD surfaces are checked and
// repaired (core/check_surface.h), and each gets a SolidIndex (core/solid_index.h) for the
// inside tests and closest points of shape recognition and boundary fitting.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/check_surface.h"
#include "core/extrusion.h"
#include "core/model.h"
#include "core/result.h"
#include "core/run_context.h"
#include "core/solid_index.h"
#include "core/tessellate.h"

namespace hexmesh {

// Whether the body is meshed exactly on DRM planes (a box, or a prism whose edges are all
// straight and axis-parallel) rather than fitted as a solid.
bool IsRectilinear(const Body& body);
// The prism's case: every edge straight (bulge 0) and axis-parallel.
bool IsRectilinear(const Prism& prism);

struct PreparedSolid {
  std::shared_ptr<const SolidIndex> index;  // shared: Recognition is copied
  SurfaceReport report;                     // of CheckSurface (repairs, flipped, ...)
  double exact_volume = 0.0;                // of the true shape (arcs exact), > 0
  double tessellation_deviation = 0.0;      // 0 for triangle surfaces
  std::vector<AxisFacePlane> face_planes;   // its axis-aligned planar faces
  // Every triangle on an exact face plane (AllFacesOnExactPlanes): labelling alone meshes
  // it, and neither the refinement nor the fit treats it as a solid.
  bool on_exact_planes = false;
  // Its extrusion along an axis (DetectExtrusion), if it is one: fitted in 2.5D, and its caps
  // on domain sides are kept free of transitions.
  std::optional<Extrusion> extrusion;
  // Fitted as a solid, in 2.5D or (when it is no extrusion) in 3D.
  bool fitted() const { return !on_exact_planes; }
};

// One entry per body; null for rectilinear bodies.
struct PreparedSolids {
  std::vector<std::shared_ptr<const PreparedSolid>> by_body;
};

struct SolidOptions {
  TessellateOptions tessellate;
  SurfaceCheckOptions check;
  double axis_tolerance_deg = 0.5;  // near-axis faces give DRM planes (AxisFacePlanes)
  // Only planar faces of at least this fraction of the solid's surface area give DRM planes
  // (a cylinder's tessellation has thin facets that are exactly axis-aligned; they are no
  // faces of the true shape). Dimensionless, default 0.01.
  double min_face_area_fraction = 0.01;
};

// Errors name the body: "bodies[2] (coil): open edge ..." (kInvalidArgument).
Result<PreparedSolids> PrepareSolids(const Model& model, const SolidOptions& options, const RunContext& ctx);

// Whether p lies in the body: BodyContains for rectilinear bodies, the solid's exact inside
// test otherwise.
bool BodyOrSolidContains(const Body& body, const PreparedSolid* solid, const Eigen::Vector3d& p);

}  // namespace hexmesh
