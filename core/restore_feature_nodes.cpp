#include "core/restore_feature_nodes.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include "core/quality.h"

namespace hexmesh {

Result<RestoreFigures> RestoreFeatureNodes(HexMesh& mesh, const std::vector<ReleasedFeatureNode>& released,
                                           const RestoreOptions& options, const RunContext& ctx,
                                           const SurfaceSlides* slides) {
  const auto t0 = std::chrono::steady_clock::now();
  if (!(options.bar > -1 && options.bar <= 1)) return InvalidArgument("restore: bar must be in (-1, 1]");
  if (options.max_rounds < 0 || options.max_single < 0) return InvalidArgument("restore: max_rounds and max_single must be >= 0");
  for (const ReleasedFeatureNode& r : released)
    if (r.node >= mesh.node_count() || !r.on_edge.allFinite())
      return InvalidArgument("restore: released node " + std::to_string(r.node) + " is not a node of the mesh");
  RestoreFigures fig;
  fig.tried = released.size();
  std::vector<double> sj = ScaledJacobians(mesh);
  fig.min_sj_before = sj.empty() ? 1.0 : *std::min_element(sj.begin(), sj.end());
  fig.min_sj_after = fig.min_sj_before;
  auto count_below_target = [&] {
    return static_cast<std::uint64_t>(
        std::count_if(sj.begin(), sj.end(), [&](double v) { return v < options.improve.target_min_sj; }));
  };
  fig.hexes_below_target_after = count_below_target();
  auto finish = [&]() -> Result<RestoreFigures> {
    fig.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return fig;
  };
  if (released.empty()) return finish();
  const double floor = std::min(options.bar, fig.min_sj_before);
  // The rounds run the stage to its target only; a polish is the caller's, once, afterwards
  // (PolishQuality): polishing each round would cost ten levels a round for a check at the bar.
  ImproveOptions to_target = options.improve;
  to_target.polish = Polish::kOff;
  // Which released nodes each hex has: per node its index into `released` (none: kNone).
  constexpr std::uint32_t kNone = 0xffffffffu;
  std::vector<std::uint32_t> index_of(mesh.node_count(), kNone);
  for (std::uint32_t i = 0; i < released.size(); ++i) index_of[released[i].node] = i;
  std::vector<std::vector<std::uint32_t>> at_hex;  // per hex with any: the indices into `released`
  std::vector<std::uint32_t> hex_of;               // those hexes
  for (std::uint32_t h = 0; h < mesh.hex_count(); ++h) {
    std::vector<std::uint32_t> here;
    for (int c = 0; c < 8; ++c)
      if (const std::uint32_t i = index_of[mesh.hexes[8 * h + c]]; i != kNone) here.push_back(i);
    if (!here.empty()) {
      hex_of.push_back(h);
      at_hex.push_back(std::move(here));
    }
  }
  // One try: the nodes of `set` onto their edges, the stage, and the check; kept, or the mesh
  // back as it was (then `sj` holds the try's values, for choosing what to drop).
  std::vector<char> done(released.size(), 0);  // back on its edge in the kept mesh
  // Tried alone from the mesh as it is and not kept: the stage is deterministic, so trying it
  // alone again before another try is kept would do the same run for the same answer (a
  // round left with one node, then its single).
  std::vector<char> failed_alone(released.size(), 0);
  auto attempt = [&](const std::vector<char>& set) -> Result<bool> {
    if (ctx.cancelled()) return Cancelled("cancelled while putting nodes back onto sharp edges");
    const std::vector<double> saved = mesh.xyz;
    for (std::size_t i = 0; i < released.size(); ++i)
      if (set[i])
        for (int a = 0; a < 3; ++a) mesh.xyz[3 * released[i].node + a] = released[i].on_edge[a];
    ++fig.rounds;
    auto improved = ImproveQuality(mesh, to_target, ctx, slides);
    if (!improved) {
      mesh.xyz = saved;
      return improved.error();
    }
    sj = ScaledJacobians(mesh);
    const double m = sj.empty() ? 1.0 : *std::min_element(sj.begin(), sj.end());
    if (m >= floor && m > 0) {
      for (std::size_t i = 0; i < released.size(); ++i) done[i] = done[i] || set[i];
      std::fill(failed_alone.begin(), failed_alone.end(), 0);
      fig.min_sj_after = m;
      fig.hexes_below_target_after = count_below_target();
      fig.nodes_moved += improved->nodes_moved;
      return true;
    }
    mesh.xyz = saved;
    if (std::count(set.begin(), set.end(), 1) == 1)
      failed_alone[static_cast<std::size_t>(std::find(set.begin(), set.end(), 1) - set.begin())] = 1;
    return false;
  };
  // 1. All of them; where hexes stay below the floor, those hexes' released nodes stay
  // released and the others are tried again.
  std::vector<char> active(released.size(), 1);
  for (int round = 0; round < options.max_rounds; ++round) {
    if (std::find(active.begin(), active.end(), 1) == active.end()) break;
    auto kept = attempt(active);
    if (!kept) return kept.error();
    if (*kept) break;
    std::uint64_t dropped = 0;
    for (std::size_t k = 0; k < hex_of.size(); ++k)
      if (sj[hex_of[k]] < floor)
        for (std::uint32_t i : at_hex[k]) dropped += active[i] ? (active[i] = 0, 1) : 0;
    if (dropped == 0) break;  // the hexes left below hold none of the tried nodes: the next round would be this one
  }
  // 2. Those still released, one at a time (up to max_single), from the mesh as kept.
  int singles = 0;
  for (std::size_t i = 0; i < released.size() && singles < options.max_single; ++i) {
    if (done[i] || failed_alone[i]) continue;
    std::vector<char> one(released.size(), 0);
    one[i] = 1;
    ++singles;
    auto kept = attempt(one);
    if (!kept) return kept.error();
  }
  fig.restored = static_cast<std::uint64_t>(std::count(done.begin(), done.end(), 1));
  return finish();
}

}  // namespace hexmesh
