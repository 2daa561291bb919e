// The core's pipeline (core/pipeline.h) in two halves, so that the server can stream the
// mesh while its quality is measured on another thread: BuildStages runs what GenerateMesh
// runs up to BuildMesh, MeasureStages the rest. Together they give exactly GenerateMesh's
// MeshResult (same stages, budget, stage names and timings, warnings); tests/server checks
// the two against each other, so a change in core/generate_mesh.cpp that is not mirrored
// here fails a test.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "core/pipeline.h"

namespace hexmesh::server {

struct BuiltStages {
  Recognition recognition;
  RefinementFigures refinement;
  HexMesh mesh;
  std::vector<std::pair<std::string, double>> stage_seconds;  // recognize, refine, build
};

// `on_planned(estimated_hexes)` is called once the refinement is planned (may be empty).
Result<BuiltStages> BuildStages(const Model& model, const GenerateOptions& options, const RunContext& ctx,
                                const std::function<void(std::uint64_t)>& on_planned = {});

// MeasureQuality on the built mesh, its time, and GenerateMesh's warnings. Only reads
// `built`, so the mesh may be streamed meanwhile.
QualityReport MeasureStages(const Model& model, const BuiltStages& built, const RunContext& ctx);

}  // namespace hexmesh::server
