// The pipeline driver: the stages of pipeline.h in order, each timed.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <thread>

#include "core/exact_volumes.h"
#include "core/pipeline.h"

namespace hexmesh {
namespace {

// A fitted material whose volume is off the exact one by more than this (the bar,
// 0.5 %) gets a warning naming the curvature size.
constexpr double kVolumeWarning = 0.005;

std::string Fixed(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f", v);
  return buf;
}

class StageClock {
 public:
  explicit StageClock(std::vector<std::pair<std::string, double>>& out) : out_(out) {}
  // Adds the time since the last lap to `stage` (a stage timed again, the second fit's build
  // and fit, accumulates in its first entry, so every stage appears once, in order).
  void Lap(const char* stage) {
    const auto now = std::chrono::steady_clock::now();
    const double seconds = std::chrono::duration<double>(now - last_).count();
    last_ = now;
    for (auto& [name, s] : out_)
      if (name == stage) {
        s += seconds;
        return;
      }
    out_.emplace_back(stage, seconds);
  }

 private:
  std::vector<std::pair<std::string, double>>& out_;
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

// Runs the caller's hook on its own thread; an exception from it (the hook is caller code)
// becomes an error rather than std::terminate.
class HookThread {
 public:
  HookThread(const MeshBuiltHook& hook, const HexMesh& mesh) {
    if (!hook) return;
    thread_ = std::thread([this, &hook, &mesh] {
      try {
        status_ = hook(mesh);
      } catch (const std::exception& e) {
        status_ = Error{ErrorCode::kInternal, std::string("mesh hook failed: ") + e.what()};
      } catch (...) {
        status_ = Error{ErrorCode::kInternal, "mesh hook failed"};
      }
    });
  }
  HookThread(const HookThread&) = delete;
  HookThread& operator=(const HookThread&) = delete;
  ~HookThread() { Join(); }
  Status Join() {
    if (thread_.joinable()) thread_.join();
    return status_;
  }

 private:
  std::thread thread_;
  Status status_;
};

}  // namespace

Result<MeshResult> GenerateMesh(const Model& model, const GenerateOptions& options, const RunContext& ctx) {
  std::vector<std::pair<std::string, double>> seconds;
  StageClock clock(seconds);
  auto recognized = RecognizeShapes(model, options.recognize, ctx);
  if (!recognized) return recognized.error();
  Recognition recognition = std::move(recognized.value());
  if (options.drm_edits) {
    auto edited = ApplyDrmEdits(model, recognition, *options.drm_edits);
    if (!edited) return edited.error();
    recognition = std::move(edited.value());
  }
  clock.Lap("recognize");
  std::uint64_t budget = model.density.max_elements == 0 ? kDefaultMaxElements : model.density.max_elements;
  if (options.max_elements_cap != 0) budget = std::min(budget, options.max_elements_cap);
  auto planned = PlanRefinement(model, recognition, options.refine, budget, ctx);
  if (!planned) return planned.error();
  clock.Lap("refine");
  if (options.on_planned) options.on_planned(planned->figures);
  auto mesh = BuildMesh(model, planned.value(), ctx);
  if (!mesh) return mesh.error();
  clock.Lap("build");
  auto fitted = FitBoundaries(mesh.value(), model, recognition.solids, options.fit, ctx);
  if (!fitted) return fitted.error();
  if (fitted->solids > 0) {
    clock.Lap("fit");
    ctx.note(LogLevel::kInfo, "fit: " + std::to_string(fitted->solids) + " solids, " +
                                  std::to_string(fitted->interface_nodes) + " interface nodes projected, " +
                                  std::to_string(fitted->padding_hexes) + " padding hexes, min scaled Jacobian " +
                                  Fixed(fitted->min_sj_after_fit));
  }
  // The fitted nodes inside the curved solids' surfaces slide on them (their tessellations).
  auto surface_slides = [&](const FitFigures& f) {
    SurfaceSlides slides;
    for (const SurfaceNode& n : f.surface_nodes) {
      slides.nodes.push_back(n.node);
      slides.surface.push_back(n.body);
    }
    slides.project = [&solids = recognition.solids](int body, const Eigen::Vector3d& p, Eigen::Vector3d* on,
                                                     Eigen::Vector3d* normal) {
      const SurfacePoint sp = solids.by_body[static_cast<std::size_t>(body)]->index->Closest(p);
      *on = sp.point;
      *normal = sp.normal;
    };
    return slides;
  };
  SurfaceSlides slides = surface_slides(*fitted);
  auto improved = ImproveQuality(mesh.value(), options.improve, ctx, &slides);
  if (!improved) return improved.error();
  clock.Lap("improve");
  if (options.extruded_refit == ExtrudedRefit::kWhenPoor && fitted->solids > 0 &&
      improved->min_sj_after < options.extruded_refit_below &&
      options.fit.untangling == Untangling::kPoorHexes && options.fit.extruded_untangling == ExtrudedUntangling::kOff &&
      !UsesGeneralMethod(recognition.solids)) {
    // ImproveQuality left hexes poor where only the 2.5D method fitted: once more from
    // the built mesh (built again: deterministic, and cheaper than keeping a copy in every
    // run) with the 2.5D hexes untangled first; the better minimum is kept.
    auto built = BuildMesh(model, planned.value(), ctx);
    if (!built) return built.error();
    clock.Lap("build");
    FitOptions again = options.fit;
    again.extruded_untangling = ExtrudedUntangling::kOn;
    auto refitted = FitBoundaries(*built, model, recognition.solids, again, ctx);
    if (!refitted) return refitted.error();
    clock.Lap("fit");
    SurfaceSlides reslides = surface_slides(*refitted);
    auto reimproved = ImproveQuality(*built, options.improve, ctx, &reslides);
    if (!reimproved) return reimproved.error();
    const std::uint64_t attempts = fitted->attempts + refitted->attempts;  // both fits count
    const double seconds = fitted->seconds + refitted->seconds;
    if (reimproved->min_sj_after > improved->min_sj_after) {
      mesh.value() = std::move(built.value());
      fitted = std::move(refitted);
      improved = std::move(reimproved);
    }
    fitted->attempts = attempts;
    fitted->seconds = seconds;
  }
  RestoreFigures restored;
  if (options.restore_features == RestoreFeatures::kAfterImprove && !fitted->released_nodes.empty()) {
    // The nodes the fit let off sharp edges, back onto them where the improvement stage
    // then keeps the hexes at the bar.
    RestoreOptions ro;
    ro.bar = options.fit.retry_below;
    ro.improve = options.improve;
    auto r = RestoreFeatureNodes(mesh.value(), fitted->released_nodes, ro, ctx);
    if (!r) return r.error();
    restored = *r;
    if (restored.restored > 0) {
      // The kept round's figures are the stage's: it ends with them.
      std::vector<ReleasedFeatureNode> still;  // the nodes not at their edge points
      for (const ReleasedFeatureNode& n : fitted->released_nodes)
        if (mesh->node(n.node) != n.on_edge) still.push_back(n);
      fitted->released_nodes = std::move(still);
      fitted->feature_nodes_released = fitted->released_nodes.size();
      fitted->features_held = fitted->feature_nodes_released == 0;
      improved->min_sj_after = restored.min_sj_after;
      improved->hexes_below_target_after = restored.hexes_below_target_after;
      improved->nodes_moved += restored.nodes_moved + restored.restored;
    }
    ctx.note(LogLevel::kInfo, "restore: " + std::to_string(restored.restored) + " of " + std::to_string(restored.tried) +
                                  " nodes back on their sharp edges (" + std::to_string(restored.rounds) + " rounds)");
  }
  clock.Lap("improve");
  ctx.note(LogLevel::kInfo, "improve: min scaled Jacobian " + Fixed(improved->min_sj_before) + " -> " +
                                Fixed(improved->min_sj_after) + ", hexes below " + Fixed(options.improve.target_min_sj) +
                                " " + std::to_string(improved->hexes_below_target_before) + " -> " +
                                std::to_string(improved->hexes_below_target_after) + ", " +
                                std::to_string(improved->nodes_moved) + " nodes moved");
  if (ctx.cancelled()) return Cancelled("cancelled before measuring quality");
  ctx.report("quality", 0.0, "measuring");
  MeshResult out;
  {
    HookThread hook(options.on_mesh_built, mesh.value());
    out.quality = MeasureQuality(mesh.value(), model.domain.box.min, model.domain.box.max, &ctx);
    clock.Lap("quality");
    if (Status s = hook.Join(); !s) return s.error();
  }
  if (ctx.cancelled()) return Cancelled("cancelled while measuring quality");
  ctx.report("quality", 1.0, "done");
  out.recognition = std::move(recognition);
  out.refinement = planned->figures;
  out.mesh = std::move(mesh.value());
  out.quality.stage_seconds = std::move(seconds);
  out.improve = improved.value();
  out.restore = restored;
  out.fit = std::move(fitted.value());
  if (out.fit.solids > 0) {
    for (const ExactVolume& ev : ExactMaterialVolumes(model, out.recognition.solids)) {
      MaterialVolumeError e;
      e.material = ev.material;
      e.exact_volume = ev.volume;
      e.exact_known = ev.known;
      for (const MaterialStats& m : out.quality.materials)
        if (m.material == ev.material) {
          e.name = m.name;
          e.mesh_volume = m.volume;
        }
      e.relative_error = ev.known && ev.volume > 0 ? (e.mesh_volume - ev.volume) / ev.volume : 0.0;
      out.fit.volumes.push_back(e);
    }
    if (!out.fit.features_held)
      out.quality.warnings.push_back(
          "sharp edges of the curved bodies are rounded where the lattice meets them obliquely: with their nodes "
          "kept on the edges the worst hex stayed below scaled Jacobian " +
          std::to_string(options.fit.retry_below).substr(0, 4) + ", so the kept attempt (of " +
          std::to_string(out.fit.attempts) + ") let " +
          (out.fit.feature_nodes_released > 0
               ? std::to_string(out.fit.feature_nodes_released) + " of the " + std::to_string(out.fit.feature_nodes) +
                     " nodes on them (those of the poorest hexes)"
               : std::string("them")) +
          " slide onto the faces beside the edges");
    if (out.quality.scaled_jacobian.below_0 > 0)
      out.quality.warnings.push_back(std::to_string(out.quality.scaled_jacobian.below_0) +
                                     " hexes are inverted after fitting the curved bodies (best of " +
                                     std::to_string(out.fit.attempts) +
                                     " attempts), most likely along a sharp edge that the lattice meets obliquely "
                                     "or where the cells are coarse against a face's curvature (see the README's "
                                     "boundary fitting); a solver will reject these hexes: finer bubbles along that "
                                     "edge, density.curvatureSize (e.g. 0.15) or a slightly moved body give another "
                                     "lattice");
    for (const MaterialVolumeError& e : out.fit.volumes)
      if (e.exact_known && std::abs(e.relative_error) > kVolumeWarning && model.density.curvature_size == 0)
        out.quality.warnings.push_back("material " + std::to_string(e.material) + " (" + e.name + "): its volume is " +
                                       Fixed(100 * e.relative_error) + " % off the exact one (more than " +
                                       Fixed(100 * kVolumeWarning) +
                                       " %): the chords of its curved faces; density.curvatureSize (e.g. 0.15) "
                                       "refines the cells along them by their radius of curvature");
  }
  if (out.improve.hexes_below_target_after > 0)
    out.quality.warnings.push_back(
        std::to_string(out.improve.hexes_below_target_after) + " hexes stay below the scaled-Jacobian target " +
        Fixed(options.improve.target_min_sj) + " after quality improvement (min " + Fixed(out.improve.min_sj_before) +
        " -> " + Fixed(out.improve.min_sj_after) +
        (out.fit.solids > 0 ? "): near curved or slanted bodies the fitted padding layers can stay below it (finer bubbles along "
                              "their surfaces help); elsewhere very thin DRM intervals stretch the base cells"
                            : "): very thin DRM intervals stretch the base cells; fewer divisions there or moved planes (--drm) help"));
  if (out.improve.hexes_below_target_after > 0 && out.refinement.thin_templates_kept > 0)
    out.quality.warnings.push_back(
        std::to_string(out.refinement.thin_templates_kept) +
        " leaves in stretched base cells (a DRM interval thinner than half its cells' sides) kept transition "
        "templates below scaled Jacobian " + Fixed(options.refine.thin_template_sj) + ": refining them away " +
        "would have added at least " + std::to_string(out.refinement.thin_cell_hexes_refused) + " hexes, more than " +
        std::to_string(static_cast<int>(std::lround(100 * options.refine.thin_cell_growth))) +
        " % of the mesh or the element budget (the hexes below the target may lie elsewhere)");
  for (std::size_t b = 0; b < out.recognition.solids.by_body.size(); ++b) {
    const PreparedSolid* solid = out.recognition.solids.by_body[b].get();
    if (solid == nullptr) continue;
    for (const std::string& note : solid->report.notes)
      if (note.rfind("merged ", 0) != 0 && note.rfind("removed ", 0) != 0)  // routine for STL
        out.quality.warnings.push_back("bodies[" + std::to_string(b) + "] (" + model.bodies[b].name + "): " + note);
  }
  for (const LostVolume& lost : out.recognition.lost)
    out.quality.warnings.push_back("body \"" + lost.body + "\" (bodies[" + std::to_string(lost.body_index) +
                                   "]) lost volume in shape recognition: " + std::to_string(lost.exact_volume) +
                                   " -> " + std::to_string(lost.drm_volume) +
                                   " (planes closer than the merge tolerance were merged; edit the DRM to restore it)");
  return out;
}

}  // namespace hexmesh
