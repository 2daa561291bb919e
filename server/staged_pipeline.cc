#include "server/staged_pipeline.h"

#include <algorithm>
#include <chrono>

namespace hexmesh::server {
namespace {

double SecondsSince(std::chrono::steady_clock::time_point* last) {
  const auto now = std::chrono::steady_clock::now();
  const double s = std::chrono::duration<double>(now - *last).count();
  *last = now;
  return s;
}

}  // namespace

// Mirrors core/generate_mesh.cpp up to BuildMesh.
Result<BuiltStages> BuildStages(const Model& model, const GenerateOptions& options, const RunContext& ctx,
                                const std::function<void(std::uint64_t)>& on_planned) {
  BuiltStages out;
  auto last = std::chrono::steady_clock::now();
  auto recognized = RecognizeShapes(model, options.recognize, ctx);
  if (!recognized) return recognized.error();
  out.recognition = std::move(recognized.value());
  if (options.drm_edits) {
    auto edited = ApplyDrmEdits(model, out.recognition, *options.drm_edits);
    if (!edited) return edited.error();
    out.recognition = std::move(edited.value());
  }
  out.stage_seconds.emplace_back("recognize", SecondsSince(&last));
  std::uint64_t budget = model.density.max_elements == 0 ? kDefaultMaxElements : model.density.max_elements;
  if (options.max_elements_cap != 0) budget = std::min(budget, options.max_elements_cap);
  auto planned = PlanRefinement(model, out.recognition, options.refine, budget, ctx);
  if (!planned) return planned.error();
  out.stage_seconds.emplace_back("refine", SecondsSince(&last));
  if (on_planned) on_planned(planned->figures.estimated_hexes);
  auto mesh = BuildMesh(model, planned.value(), ctx);
  if (!mesh) return mesh.error();
  out.stage_seconds.emplace_back("build", SecondsSince(&last));
  out.refinement = planned->figures;
  out.mesh = std::move(mesh.value());
  if (ctx.cancelled()) return Cancelled("cancelled before measuring quality");
  return out;
}

// Mirrors the rest of core/generate_mesh.cpp.
QualityReport MeasureStages(const Model& model, const BuiltStages& built, const RunContext& ctx) {
  auto last = std::chrono::steady_clock::now();
  ctx.report("quality", 0.0, "measuring");
  QualityReport quality = MeasureQuality(built.mesh, model.domain.box.min, model.domain.box.max, &ctx);
  quality.stage_seconds = built.stage_seconds;
  quality.stage_seconds.emplace_back("quality", SecondsSince(&last));
  ctx.report("quality", 1.0, "done");
  for (const LostVolume& lost : built.recognition.lost)
    quality.warnings.push_back("body \"" + lost.body + "\" (bodies[" + std::to_string(lost.body_index) +
                               "]) lost volume in shape recognition: " + std::to_string(lost.exact_volume) +
                               " -> " + std::to_string(lost.drm_volume) +
                               " (planes closer than the merge tolerance were merged; edit the DRM to restore it)");
  return quality;
}

}  // namespace hexmesh::server
