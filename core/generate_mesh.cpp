// The pipeline driver: the stages of pipeline.h in order, each timed.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <thread>

#include "core/exact_volumes.h"
#include "core/in_order_attempts.h"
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

// One fit attempt after the improvement stage and the restoring of its released nodes.
struct FittedAndImproved {
  FitFigures fit;
  ImproveFigures improve;
  RestoreFigures restore;      // all 0 when the fit released no node
  std::uint64_t inverted = 0;  // hexes with scaled Jacobian <= 0 at the end (counted only to
                               // judge the 3D method's attempts)
  double fit_wall = 0.0, improve_wall = 0.0;  // seconds of its fit and of the rest (StageClock)
};

// One of the 3D method's attempts judged by the improved mesh: its mesh and figures.
struct JudgedAttempt {
  HexMesh mesh;
  FittedAndImproved out;
};

class StageClock {
 public:
  explicit StageClock(std::vector<std::pair<std::string, double>>& out) : out_(out) {}
  // Adds the time since the last lap to `stage` (a stage timed again, the second fit's build
  // and fit, accumulates in its first entry, so every stage appears once, in order).
  void Lap(const char* stage) {
    const auto now = std::chrono::steady_clock::now();
    Add(stage, std::chrono::duration<double>(now - last_).count());
    last_ = now;
  }
  // The time since the last lap, `share` of it to `first` and the rest to `second` (an
  // attempt's fit and improvement, by the ratio of their own durations: attempts run ahead
  // overlap, so only their sum is the wall time).
  void LapSplit(const char* first, const char* second, double share) {
    const auto now = std::chrono::steady_clock::now();
    const double seconds = std::chrono::duration<double>(now - last_).count();
    Add(first, share * seconds);
    Add(second, seconds - share * seconds);
    last_ = now;
  }

 private:
  void Add(const char* stage, double seconds) {
    for (auto& [name, s] : out_)
      if (name == stage) {
        s += seconds;
        return;
      }
    out_.emplace_back(stage, seconds);
  }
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

// The hexes the attempt judge counts as inverted (AttemptScore::inverted): scaled Jacobian
// <= 0 (QualityReport's below_0 counts < 0).
std::uint64_t InvertedHexes(const HexMesh& mesh) {
  const std::vector<double> sj = ScaledJacobians(mesh);
  return static_cast<std::uint64_t>(std::count_if(sj.begin(), sj.end(), [](double v) { return v <= 0.0; }));
}

// GenerateMesh once more on `drm` with one more base cell in every interval of at least
// kLatticeRetryMinDivisions, without a lattice retry of its own or the hook (the caller runs
// it on the mesh it keeps). kInvalidArgument when no interval is that long.
Result<MeshResult> MeshOnAFinerLattice(const Model& model, const DividedModel& drm, const GenerateOptions& options,
                                       const RunContext& ctx) {
  DividedModel finer = drm;
  bool any = false;
  for (AxisPlanes& axis : finer.axes)
    for (int& n : axis.divisions)
      if (n >= kLatticeRetryMinDivisions) ++n, any = true;
  if (!any) return InvalidArgument("no DRM interval has " + std::to_string(kLatticeRetryMinDivisions) + " base cells");
  GenerateOptions again = options;
  again.lattice_retry = LatticeRetry::kOff;
  again.on_mesh_built = nullptr;
  again.on_planned = nullptr;
  again.drm_edits = std::move(finer);
  ctx.note(LogLevel::kInfo, "fit: places left off the sharp edges: meshing once more on a finer lattice");
  return GenerateMesh(model, again, ctx);
}

}  // namespace

Result<MeshResult> GenerateMesh(const Model& model, const GenerateOptions& options, const RunContext& ctx) {
  std::vector<std::pair<std::string, double>> seconds;
  StageClock clock(seconds);
  // The fit's options, retries too, before any work (GenerateMesh may run the retries itself).
  if (Status valid = ValidateFitOptions(options.fit); !valid) return valid.error();
  if (options.attempt_threads < 1 || options.attempt_threads > kMaxAttemptThreads)
    return InvalidArgument("attempt threads must be 1 to " + std::to_string(kMaxAttemptThreads) + ", not " +
                           std::to_string(options.attempt_threads));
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
  // Whether the 3D method's attempts are judged here, by the improved mesh, rather than by
  // FitBoundaries (the same conditions as its retries').
  const bool judge_improved = options.fit_attempt_choice == FitAttemptChoice::kByImprovedMesh &&
                              options.fit.untangling == Untangling::kPoorHexes && !options.fit.retries.empty() &&
                              UsesGeneralMethod(recognition.solids);
  // The improvement runs' options in the 3D method's attempts: the sharp edges' nodes slide
  // only where options.edge_sliding says (`sliding_edges`: the last restoring's and polish's).
  ImproveOptions improve = options.improve;
  improve.edge_nodes = options.edge_sliding == EdgeSliding::kEverywhere ? EdgeNodes::kSlideAlongEdge : EdgeNodes::kFixed;
  ImproveOptions sliding_edges = options.improve;
  sliding_edges.edge_nodes = EdgeNodes::kSlideAlongEdge;
  // RestoreFeatureNodes on `a`'s released nodes with `bar` (its improvement runs, with
  // `improve_with`, go to the target: it never polishes), its figures added to `a`'s (`first`:
  // the first restoring of `a`, whose nodes tried and minimum before are the fit's); `a`'s
  // released nodes are those still off after it.
  auto restore = [&](HexMesh& m, FittedAndImproved& a, double bar, const SurfaceSlides& slides, bool first,
                     const ImproveOptions& improve_with, const RunContext& ctx) -> Status {
    RestoreOptions ro;
    ro.bar = bar;
    ro.improve = improve_with;
    auto r = RestoreFeatureNodes(m, a.fit.released_nodes, ro, ctx, &slides);
    if (!r) return r.error();
    if (first) {
      a.restore.tried = r->tried;
      a.restore.min_sj_before = r->min_sj_before;
      a.restore.min_sj_after = r->min_sj_after;
      a.restore.hexes_below_target_after = r->hexes_below_target_after;
    }
    a.restore.restored += r->restored;
    a.restore.rounds += r->rounds;
    a.restore.nodes_moved += r->nodes_moved;
    a.restore.seconds += r->seconds;
    if (r->restored > 0) {
      // The kept round's figures are the stage's: it ends with them.
      a.restore.min_sj_after = r->min_sj_after;
      a.restore.hexes_below_target_after = r->hexes_below_target_after;
      // The nodes not on their edges (the others were put back; the improvement stage may
      // since have slid them along their edges, SurfaceSlides::edges).
      std::vector<ReleasedFeatureNode> still;
      for (const ReleasedFeatureNode& n : a.fit.released_nodes) {
        const EdgeSlide* e = FindEdgeSlide(slides.edges, n.node);
        if (e != nullptr ? !OnEdge(*e, m.node(n.node)) : m.node(n.node) != n.on_edge) still.push_back(n);
      }
      a.fit.released_nodes = std::move(still);
      a.fit.feature_nodes_released = a.fit.released_nodes.size();
      a.fit.features_held = a.fit.feature_nodes_released == 0;
      a.improve.min_sj_after = r->min_sj_after;
      a.improve.hexes_below_target_after = r->hexes_below_target_after;
      a.improve.nodes_moved += r->nodes_moved + r->restored;
    }
    ctx.note(LogLevel::kInfo, "restore: " + std::to_string(r->restored) + " of " + std::to_string(r->tried) +
                                  " nodes back on their sharp edges (" + std::to_string(r->rounds) + " rounds, bar " +
                                  Fixed(bar) + ")");
    return Status();
  };
  // One fit of `m` with `fit`, the improvement stage and the released nodes put back, with
  // `ctx` (the caller's, or that of an attempt run ahead). Thread-safe: it reads the shared
  // model, recognition and options and writes only `m` and its result.
  auto fit_and_improve = [&](HexMesh& m, const FitOptions& fit, const RunContext& ctx) -> Result<FittedAndImproved> {
    const auto start = std::chrono::steady_clock::now();
    auto fitted = FitBoundaries(m, model, recognition.solids, fit, ctx);
    if (!fitted) return fitted.error();
    FittedAndImproved out;
    out.fit = std::move(fitted.value());
    const auto fitted_at = std::chrono::steady_clock::now();
    out.fit_wall = std::chrono::duration<double>(fitted_at - start).count();
    if (out.fit.solids > 0)
      ctx.note(LogLevel::kInfo, "fit: " + std::to_string(out.fit.solids) + " solids, " +
                                    std::to_string(out.fit.interface_nodes) + " interface nodes projected, " +
                                    std::to_string(out.fit.padding_hexes) + " padding hexes, min scaled Jacobian " +
                                    Fixed(out.fit.min_sj_after_fit));
    // The fitted nodes inside the curved solids' surfaces slide on them (their tessellations),
    // and those on their sharp edges along the edges.
    const SurfaceSlides slides = SurfaceSlidesOf(out.fit, recognition.solids);
    // To the target first; the polish last, on the mesh as restored (polished before, the
    // restoring would start from other positions and put back other nodes).
    ImproveOptions to_target = improve;
    to_target.polish = Polish::kOff;
    auto improved = ImproveQuality(m, to_target, ctx, &slides);
    if (!improved) return improved.error();
    out.improve = improved.value();
    if (options.restore_features != RestoreFeatures::kOff && !out.fit.released_nodes.empty()) {
      // The nodes the fit let off sharp edges, back onto them where the improvement stage
      // then keeps the hexes at the bar.
      if (Status s = restore(m, out, fit.retry_below, slides, /*first=*/true, improve, ctx); !s) return s.error();
    }
    // The polish's curved surfaces are the 3D method's only: on the 2.5D method's walls it
    // would cost more than it gives (ImproveOptions::polish).
    const SurfaceSlides* polish_slides = UsesGeneralMethod(recognition.solids) ? &slides : nullptr;
    auto polished = PolishQuality(m, improve, out.improve, ctx, polish_slides);
    if (!polished) return polished.error();
    out.improve = polished.value();
    if (options.restore_features == RestoreFeatures::kAfterImproveAndPolish && out.improve.polished &&
        !out.fit.released_nodes.empty() && out.improve.min_sj_after >= options.improve.target_min_sj) {
      // The polish raised the hexes around the nodes still off their edges: once more, each
      // back where the hexes then stay at the bar, and the polish again (it holds the hexes
      // at or above the target and raises the others). Before the judge, which sees it.
      const std::uint64_t restored_before = out.restore.restored;
      if (Status s = restore(m, out, fit.retry_below, slides, /*first=*/false, improve, ctx); !s) return s.error();
      if (out.restore.restored > restored_before) {
        const double before_polish = out.improve.min_sj_before_polish;
        auto again = PolishQuality(m, improve, out.improve, ctx, polish_slides);
        if (!again) return again.error();
        out.improve = again.value();
        out.improve.min_sj_before_polish = before_polish;
      }
    }
    if (options.edge_sliding == EdgeSliding::kLastRestoring && options.restore_features != RestoreFeatures::kOff &&
        !out.fit.released_nodes.empty() && !slides.edges.empty() &&
        out.improve.min_sj_after >= fit.retry_below) {
      // The nodes still off their edges, once more, with the edges' nodes sliding along them
      // (the restored ones' neighbours even out along the edge where they would pin a hex), and
      // the polish again with them sliding. Only in an attempt at the bar: one below it loses
      // to any at it in the judge whatever its edges (case 65 of the 117: its first six
      // attempts, left inverted, doubled the restorings' time for nothing).
      const std::uint64_t restored_before = out.restore.restored;
      if (Status s = restore(m, out, fit.retry_below, slides, /*first=*/false, sliding_edges, ctx); !s) return s.error();
      if (out.restore.restored > restored_before && out.improve.polished) {
        const double before_polish = out.improve.min_sj_before_polish;
        auto again = PolishQuality(m, sliding_edges, out.improve, ctx, polish_slides);
        if (!again) return again.error();
        out.improve = again.value();
        out.improve.min_sj_before_polish = before_polish;
      }
    }
    if (judge_improved) out.inverted = InvertedHexes(m);
    out.improve_wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - fitted_at).count();
    return out;
  };
  // The stages' times up to now: a fit and improvement just taken (without fitted solids, all
  // of it is the improvement stage's, as in an axis-aligned run).
  auto lap_attempt = [&](const FittedAndImproved& a) {
    const double total = a.fit_wall + a.improve_wall;
    if (a.fit.solids == 0) clock.Lap("improve");
    else clock.LapSplit("fit", "improve", total > 0 ? a.fit_wall / total : 1.0);
  };
  FittedAndImproved kept;
  if (!judge_improved) {
    auto first = fit_and_improve(mesh.value(), options.fit, ctx);
    if (!first) return first.error();
    kept = std::move(first.value());
    lap_attempt(kept);
  } else {
    // FitBoundaries' order, on the improved meshes (FitAttemptChoice). Past the bar, an
    // attempt that holds every edge node but stays below the improvement target is not the
    // end yet: a later one may hold them higher. Attempt -1 is the first (the options without
    // their retries), i >= 0 retries[i]; each starts from a copy of the built mesh. While
    // one runs, the one the judge would take next if it changed nothing runs ahead
    // (options.attempt_threads), so the attempts taken are those of taking them in turn.
    auto score = [](const FittedAndImproved& a) {
      return ScoreOf(a.fit, a.inverted, a.improve.min_sj_after);
    };
    const HexMesh input = std::move(mesh.value());  // read by the attempts run ahead
    FitOptions first_fit = options.fit;
    first_fit.retries.clear();
    InOrderAttempts<JudgedAttempt> runner(
        options.attempt_threads,
        [&](long i, const RunContext& c) -> Result<JudgedAttempt> {
          JudgedAttempt a{input, {}};
          auto r = fit_and_improve(a.mesh, i < 0 ? first_fit : WithAttempt(options.fit, options.fit.retries[i]), c);
          if (!r) return r.error();
          a.out = std::move(r.value());
          return a;
        },
        ctx);
    AttemptJudge judge(options.fit, options.improve.target_min_sj);
    const long retries = static_cast<long>(options.fit.retries.size());
    // The retry the judge would make after `i` if the kept attempt stayed `best` (a copy of
    // the judge decides, so the real one still decides each retry once, in order); -1: none.
    auto likely_after = [&](long i, const FittedAndImproved* best) -> long {
      if (best == nullptr) return retries > 0 ? 0 : -1;
      AttemptJudge probe = judge;
      for (long k = i + 1; k < retries; ++k) {
        if (probe.Done(score(*best), static_cast<std::size_t>(k))) return -1;
        if (probe.Makes(score(*best), static_cast<std::size_t>(k))) return k;
      }
      return -1;
    };
    // The attempt taken runs on this thread unless it was run ahead (its messages and progress
    // reach ctx as they come); the one likely next is started ahead before it.
    if (const long next = likely_after(-1, nullptr); next >= 0) runner.RunAhead(next, -1);
    // Each attempt's score, as the judge sees it (-vv), so a choice can be followed.
    auto note_score = [&](std::uint64_t n, const FittedAndImproved& a) {
      const AttemptScore s = score(a);
      ctx.note(LogLevel::kDebug, "fit: attempt " + std::to_string(n) + " scored min " + Fixed(s.min_sj) + ", " +
                                     std::to_string(s.inverted) + " inverted, " + std::to_string(s.released) +
                                     " edge nodes off, " + std::to_string(s.cut) + " turns cut");
    };
    auto first = runner.Take(-1);
    if (!first) return first.error();
    note_score(1, first->out);
    lap_attempt(first->out);
    mesh.value() = std::move(first->mesh);
    kept = std::move(first->out);
    std::uint64_t attempts = 1;
    double fit_seconds = kept.fit.seconds;
    for (long i = 0; i < retries; ++i) {
      if (judge.Done(score(kept), static_cast<std::size_t>(i))) break;
      if (!judge.Makes(score(kept), static_cast<std::size_t>(i))) continue;
      ctx.note(LogLevel::kInfo, "fit: attempt " + std::to_string(attempts + 1) + " (the kept one left " +
                                    std::to_string(kept.fit.feature_nodes_released) + " edge nodes off and " +
                                    std::to_string(kept.fit.feature_corners_cut) + " turns cut, min " +
                                    Fixed(kept.improve.min_sj_after) + ")");
      runner.StopBefore(i);
      if (const long next = likely_after(i, &kept); next >= 0) runner.RunAhead(next, i);
      auto r = runner.Take(i);
      if (!r) return r.error();
      lap_attempt(r->out);
      ++attempts;
      note_score(attempts, r->out);
      fit_seconds += r->out.fit.seconds;
      if (judge.Better(score(r->out), score(kept))) {
        kept = std::move(r->out);
        mesh.value() = std::move(r->mesh);
      }
    }
    runner.StopAll();
    kept.fit.attempts = attempts;
    kept.fit.seconds = fit_seconds;
  }
  if (options.extruded_refit == ExtrudedRefit::kWhenPoor && kept.fit.solids > 0 &&
      kept.improve.min_sj_after < options.extruded_refit_below &&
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
    auto refitted = fit_and_improve(*built, again, ctx);
    if (!refitted) return refitted.error();
    lap_attempt(refitted.value());
    const std::uint64_t attempts = kept.fit.attempts + refitted->fit.attempts;  // both fits count
    const double fit_seconds = kept.fit.seconds + refitted->fit.seconds;
    if (refitted->improve.min_sj_after > kept.improve.min_sj_after) {
      mesh.value() = std::move(built.value());
      kept = std::move(refitted.value());
    }
    kept.fit.attempts = attempts;
    kept.fit.seconds = fit_seconds;
  }
  // Not where the user gave the DRM (its division counts are theirs).
  if (options.lattice_retry == LatticeRetry::kWherePlacesOff && !options.drm_edits &&
      options.fit.untangling == Untangling::kPoorHexes && UsesGeneralMethod(recognition.solids) &&
      (kept.fit.feature_nodes_released > 0 || kept.fit.feature_corners_cut > 0)) {
    if (!judge_improved) kept.inverted = InvertedHexes(mesh.value());  // counted only where it judged
    auto second = MeshOnAFinerLattice(model, recognition.drm, options, ctx);
    if (!second && second.error().code == ErrorCode::kCancelled) return second.error();
    const AttemptJudge judge(options.fit, options.improve.target_min_sj);
    const AttemptScore first_score = ScoreOf(kept.fit, kept.inverted, kept.improve.min_sj_after);
    // The same tree depth only: fewer base-cell sides can take a bubble across a level (4 / 3
    // above 1.3 but 3.81 / 3 below it), and a coarser mesh is no answer to its edges.
    const bool same_depth =
        second && second->refinement.leaves_per_level.size() == planned->figures.leaves_per_level.size();
    const std::uint64_t second_inverted = same_depth ? InvertedHexes(second->mesh) : 0;
    if (same_depth &&
        judge.Better(ScoreOf(second->fit, second_inverted, second->improve.min_sj_after), first_score)) {
      HookThread hook(options.on_mesh_built, second->mesh);
      if (Status s = hook.Join(); !s) return s.error();
      second->quality.warnings.insert(
          second->quality.warnings.begin(),
          "meshed on a finer lattice (one more base cell in every DRM interval of at least " +
              std::to_string(kLatticeRetryMinDivisions) + "): on the first, the kept attempt (of " +
              std::to_string(kept.fit.attempts) + ") left " + std::to_string(first_score.released) +
              " nodes off the curved bodies' sharp edges and " + std::to_string(first_score.cut) +
              " turns cut (min " + Fixed(kept.improve.min_sj_after) + ")");
      second->fit.attempts += kept.fit.attempts;
      second->fit.seconds += kept.fit.seconds;
      for (const auto& [stage, t] : seconds) {  // both runs' stages
        auto& into = second->quality.stage_seconds;
        auto at = std::find_if(into.begin(), into.end(), [&](const auto& e) { return e.first == stage; });
        if (at != into.end()) at->second += t;
        else into.emplace_back(stage, t);
      }
      return second;
    }
    ctx.note(LogLevel::kInfo, !second      ? "fit: the finer lattice failed (" + second.error().message + "); the first kept"
                              : !same_depth ? "fit: the finer lattice needs another tree depth; the first kept"
                                            : "fit: the finer lattice did not do better; the first kept");
    // Its time is a stage of its own; fit.attempts stays the kept lattice's (the log says how
    // the other went).
    clock.Lap("lattice retry");
  }
  const ImproveFigures& improved = kept.improve;
  ctx.note(LogLevel::kInfo, "improve: min scaled Jacobian " + Fixed(improved.min_sj_before) + " -> " +
                                Fixed(improved.min_sj_after) + ", hexes below " + Fixed(options.improve.target_min_sj) +
                                " " + std::to_string(improved.hexes_below_target_before) + " -> " +
                                std::to_string(improved.hexes_below_target_after) + ", " +
                                std::to_string(improved.nodes_moved) + " nodes moved" +
                                (improved.polished ? ", polished towards " + Fixed(improved.polish_target) + " from min " +
                                                         Fixed(improved.min_sj_before_polish)
                                                   : std::string()));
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
  out.improve = kept.improve;
  out.restore = kept.restore;
  out.fit = std::move(kept.fit);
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
          " slide onto the faces beside the edges; another lattice usually holds them all: the body moved by a "
          "fraction of a cell, or a slightly different density.baseSize (see the README's boundary fitting)");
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
