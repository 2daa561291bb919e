// Core quality figures -> v1::QualityReport (the figures of `hexmesh mesh --stats-json` and the
// last message of MeshService.Generate).
#pragma once

#include <string>
#include <vector>

#include "core/pipeline.h"
#include "core/quality.h"
#include "hexmesh/v1/mesh.pb.h"

namespace hexmesh::convert {

// `name` is the request's name. Counts above 2^32 - 1 saturate (the element budget keeps real
// meshes far below that).
v1::QualityReport QualityToProto(const QualityReport& quality, const std::string& name,
                                 const std::vector<LostVolume>& lost,
                                 const RefinementFigures& refinement);

// The same, from a whole pipeline result (with the improvement and fitting stages' figures).
// `input_warnings` (the conversion's, ModelFromProto) come first in QualityReport.warnings,
// before the core's.
v1::QualityReport QualityToProto(const MeshResult& result, const std::string& name,
                                 const std::vector<std::string>& input_warnings = {});

}  // namespace hexmesh::convert
