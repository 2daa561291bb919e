// The one conversion layer between the wire/file schema (hexmesh/v1/mesh.proto) and the
// meshing core's types. Only proto-level problems are reported here (a oneof not set, an
// unspecified enum, a surface index out of range, a CAD file that cannot be parsed); every
// semantic rule is checked by the core's ValidateModel / ApplyDrmEdits, and a surface's
// closedness, orientation and self-intersection by the pipeline (PrepareSolids). Messages
// start with the field path in the JSON spelling, e.g. "bodies[1].prism.axis: ...", or,
// for what is wrong inside a body's CAD data, with the body: "bodies[1] (coil): STL file
// coil.stl: ...".
#pragma once

#include <string>
#include <vector>

#include "core/divided_model.h"
#include "core/improve_quality.h"
#include "core/model.h"
#include "core/result.h"
#include "hexmesh/v1/mesh.pb.h"

namespace hexmesh::convert {

// MeshRequest -> Model (MeshRequest.drm and chunk_bytes are not part of the Model; see
// DrmFromProto). Fails with kInvalidArgument.
//
// Body shapes: box, prism (bulge -> Prism::bulge, left empty when every bulge is 0),
// cylinder, surface (-> SurfaceSolid, source "inline surface") and file (-> SurfaceSolid):
// GeometryFile.data is parsed here with the io readers (ReadStl, ReadObj, ReadDxf; format
// case-insensitive). `path` is never opened (the server reads no files); it only names the
// file in messages and SurfaceSolid::source ("STL file coil.stl"). A DXF body is the layer
// named by `layer` (case-insensitive), or every layer merged when it is empty. `scale`
// (0 = default) multiplies STL/OBJ coordinates and is DxfOptions::scale for DXF.
//
// `warnings` (optional) gets what the readers skipped or assumed, each "bodies[i] (name):
// <source>: <warning>"; the caller shows them (the CLI in its report, the server in
// QualityReport.warnings). They are appended, never cleared.
Result<Model> ModelFromProto(const v1::MeshRequest& request, std::vector<std::string>* warnings = nullptr);

// DividedModel message -> core DividedModel. `path` prefixes error messages ("drm").
// Fails with kInvalidArgument when there are not exactly 3 axes or a count is out of range.
Result<DividedModel> DrmFromProto(const v1::DividedModel& drm, const std::string& path = "drm");

// Lowest and highest MeshRequest.quality.target_min_sj a request may ask for (0 = default).
inline constexpr double kLowestTargetMinSj = 0.05, kHighestTargetMinSj = 0.6;

// MeshRequest.quality -> the improvement stage's options: `defaults` with the request's target
// and polish target (each when it is not 0) and polish (when not POLISH_DEFAULT). Fails with
// kInvalidArgument ("quality.targetMinSj: ...", "quality.polishTargetMinSj: ...") when a target
// is not finite or outside [kLowestTargetMinSj, kHighestTargetMinSj] (above 0.6 nearly every
// hex of a graded mesh is worked on: transition templates are at 0.476 at best, and the
// stage's memory and time grow with the whole mesh), when the polish target given is not above
// the target with the polish not off, or for an unknown quality.polish value.
Result<ImproveOptions> ImproveOptionsFromProto(const v1::MeshRequest& request, const ImproveOptions& defaults = {});

// Core DividedModel -> message (lossless; DrmFromProto(DrmToProto(d)) == d).
v1::DividedModel DrmToProto(const DividedModel& drm);

}  // namespace hexmesh::convert
