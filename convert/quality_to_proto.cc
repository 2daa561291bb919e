#include "convert/quality_to_proto.h"

#include <cstdint>
#include <limits>

namespace hexmesh::convert {
namespace {

std::uint32_t U32(std::uint64_t v) {
  constexpr std::uint64_t kMax = std::numeric_limits<std::uint32_t>::max();
  return static_cast<std::uint32_t>(v > kMax ? kMax : v);
}

}  // namespace

v1::QualityReport QualityToProto(const QualityReport& quality, const std::string& name,
                                 const std::vector<LostVolume>& lost,
                                 const RefinementFigures& refinement) {
  v1::QualityReport out;
  out.set_name(name);
  out.set_nodes(U32(quality.nodes));
  out.set_hexes(U32(quality.hexes));
  out.set_boundary_quads(U32(quality.boundary_quads));
  out.set_inner_nodes(U32(quality.inner_nodes));
  out.set_eps_t(quality.eps_t);
  out.set_eps_g(quality.eps_g);

  v1::ScaledJacobianStats* sj = out.mutable_scaled_jacobian();
  sj->set_min(quality.scaled_jacobian.min);
  sj->set_mean(quality.scaled_jacobian.mean);
  for (std::uint64_t count : quality.scaled_jacobian.histogram) sj->add_histogram(U32(count));
  sj->set_below_0(U32(quality.scaled_jacobian.below_0));
  sj->set_below_0_2(U32(quality.scaled_jacobian.below_0_2));
  sj->set_below_0_5(U32(quality.scaled_jacobian.below_0_5));

  for (const MaterialStats& m : quality.materials) {
    v1::MaterialStats* pm = out.add_materials();
    pm->set_material(m.material);
    pm->set_name(m.name);
    pm->set_hexes(U32(m.hexes));
    pm->set_volume(m.volume);
  }
  for (const auto& [stage, seconds] : quality.stage_seconds) {
    v1::StageSeconds* ps = out.add_stage_seconds();
    ps->set_stage(stage);
    ps->set_seconds(seconds);
  }
  for (const std::string& w : quality.warnings) out.add_warnings(w);
  for (const LostVolume& l : lost) {
    v1::LostVolume* pl = out.add_lost_volume();
    pl->set_body(l.body);
    pl->set_exact_volume(l.exact_volume);
    pl->set_drm_volume(l.drm_volume);
  }

  v1::RefinementStats* pr = out.mutable_refinement();
  for (int cells : refinement.base_cells) pr->add_base_cells(cells < 0 ? 0u : static_cast<std::uint32_t>(cells));
  pr->set_leaves(U32(refinement.leaves));
  for (std::uint64_t n : refinement.leaves_per_level) pr->add_leaves_per_level(U32(n));
  pr->set_closure_refinements(U32(refinement.closure_refinements));
  pr->set_cap_side_refinements(U32(refinement.cap_side_refinements));
  pr->set_thin_cell_refinements(U32(refinement.thin_cell_refinements));
  pr->set_thin_templates_kept(U32(refinement.thin_templates_kept));
  pr->set_thin_cell_hexes_refused(U32(refinement.thin_cell_hexes_refused));
  return out;
}

v1::QualityReport QualityToProto(const MeshResult& result, const std::string& name,
                                 const std::vector<std::string>& input_warnings) {
  v1::QualityReport out = QualityToProto(result.quality, name, result.recognition.lost, result.refinement);
  if (!input_warnings.empty()) {
    google::protobuf::RepeatedPtrField<std::string> core_warnings;
    core_warnings.Swap(out.mutable_warnings());
    for (const std::string& w : input_warnings) out.add_warnings(w);
    for (std::string& w : core_warnings) out.add_warnings(std::move(w));
  }
  const ImproveFigures& f = result.improve;
  v1::ImproveStats* pi = out.mutable_improve();
  pi->set_target_min_sj(f.target_min_sj);
  pi->set_min_sj_before(f.min_sj_before);
  pi->set_min_sj_after(f.min_sj_after);
  pi->set_hexes_below_target_before(U32(f.hexes_below_target_before));
  pi->set_hexes_below_target_after(U32(f.hexes_below_target_after));
  pi->set_nodes_moved(U32(f.nodes_moved));
  pi->set_surface_nodes(U32(f.surface_nodes));
  if (f.polished) {
    pi->set_polished(true);
    pi->set_polish_target(f.polish_target);
    pi->set_min_sj_before_polish(f.min_sj_before_polish);
    pi->set_hexes_below_polish_target_after(U32(f.hexes_below_polish_target_after));
  }

  const FitFigures& fit = result.fit;
  v1::FitStats* pf = out.mutable_fit();
  pf->set_solids(U32(fit.solids));
  pf->set_hexes_relabelled(U32(fit.hexes_relabelled));
  pf->set_interface_quads(U32(fit.interface_quads));
  pf->set_hexes_unpinched(U32(fit.hexes_unpinched));
  pf->set_attempts(U32(fit.attempts));
  pf->set_features_held(fit.features_held);
  pf->set_feature_nodes_released(U32(fit.feature_nodes_released));
  pf->set_feature_corners_cut(U32(fit.feature_corners_cut));
  pf->set_feature_nodes_restored(U32(result.restore.restored));
  pf->set_extruded_untangled(fit.extruded_untangled);
  pf->set_interface_nodes(U32(fit.interface_nodes));
  pf->set_feature_nodes(U32(fit.feature_nodes));
  pf->set_padding_hexes(U32(fit.padding_hexes));
  pf->set_max_distance_relative(fit.max_distance_relative);
  pf->set_max_distance(fit.max_distance);
  pf->set_max_tessellation_deviation(fit.max_tessellation_deviation);
  pf->set_min_sj_after_fit(fit.min_sj_after_fit);
  pf->set_inverted_after_fit(U32(fit.inverted_after_fit));
  for (const MaterialVolumeError& v : fit.volumes) {
    v1::MaterialVolumeError* pv = pf->add_volumes();
    pv->set_material(v.material);
    pv->set_name(v.name);
    pv->set_exact_volume(v.exact_volume);
    pv->set_mesh_volume(v.mesh_volume);
    pv->set_relative_error(v.relative_error);
    pv->set_exact_known(v.exact_known);
  }
  pf->set_seconds(fit.seconds);
  return out;
}

}  // namespace hexmesh::convert
