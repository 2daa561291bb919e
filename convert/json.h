// JSON <-> messages with protobuf's JSON mapping. Reading rejects unknown fields and accepts
// both lowerCamelCase and snake_case field names; errors are kInvalidArgument with a message
// that names the field path (or the line and column of a syntax error).
#pragma once

#include <string>
#include <string_view>

#include <google/protobuf/message.h>

#include "core/result.h"
#include "hexmesh/v1/mesh.pb.h"

namespace hexmesh::convert {

// Parses `json` into `message` (cleared first).
Status ParseJson(std::string_view json, google::protobuf::Message* message);

Result<v1::MeshRequest> ParseMeshRequestJson(std::string_view json);
Result<v1::DividedModel> ParseDividedModelJson(std::string_view json);

enum class JsonNames {
  kCamelCase,   // protobuf's default JSON names ("blockMaterial"): model and DRM files
  kProtoNames,  // the .proto field names ("boundary_quads"): stats files
};

// Pretty-printed JSON (2-space indent, arrays of scalars on one line wrapped at ~100
// columns, trailing newline), default-valued fields included.
std::string ToJson(const google::protobuf::Message& message, JsonNames names = JsonNames::kCamelCase);

}  // namespace hexmesh::convert
