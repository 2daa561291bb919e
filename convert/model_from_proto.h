// The one conversion layer between the wire/file schema (hexmesh/v1/mesh.proto) and the
// meshing core's types. Only proto-level problems are reported here (a oneof not set, an
// unspecified enum, a value the schema reserves for later); every semantic rule is checked
// by the core's ValidateModel / ApplyDrmEdits. Messages start with the field path in the
// JSON spelling, e.g. "bodies[1].prism.axis: ...".
#pragma once

#include "core/divided_model.h"
#include "core/model.h"
#include "core/result.h"
#include "hexmesh/v1/mesh.pb.h"

namespace hexmesh::convert {

// MeshRequest -> Model (MeshRequest.drm and chunk_bytes are not part of the Model; see
// DrmFromProto). Fails with kInvalidArgument.
Result<Model> ModelFromProto(const v1::MeshRequest& request);

// DividedModel message -> core DividedModel. `path` prefixes error messages ("drm").
// Fails with kInvalidArgument when there are not exactly 3 axes or a count is out of range.
Result<DividedModel> DrmFromProto(const v1::DividedModel& drm, const std::string& path = "drm");

// Core DividedModel -> message (lossless; DrmFromProto(DrmToProto(d)) == d).
v1::DividedModel DrmToProto(const DividedModel& drm);

}  // namespace hexmesh::convert
