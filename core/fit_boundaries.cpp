// FitBoundaries: labels hexes by the solids, pads and projects the interfaces onto the true
// surfaces (see fit_boundaries.h for the steps). Here: the driver with its retries, the
// labels, the local sizes and node constraints, the rebuilt quads and the figures.
#include "core/fitter.h"

namespace hexmesh::fit_detail {

Result<FitFigures> Fitter::Run() {
  const auto t0 = std::chrono::steady_clock::now();
  for (const auto& s : solids_.by_body)
    if (s) {
      ++fig_.solids;
      fig_.max_tessellation_deviation = std::max(fig_.max_tessellation_deviation, s->tessellation_deviation);
    }
  if (fig_.solids == 0) return fig_;
  ctx_.report("fit", 0.0, "labelling hexes");
  hexes_before_ = mesh_.hex_count();
  nodes_before_ = mesh_.node_count();
  original_xyz_ = mesh_.xyz;
  original_conn_ = mesh_.hexes;
  changed_hex_.assign(mesh_.hex_count(), 0);
  source_.resize(mesh_.hex_count());
  for (std::size_t h = 0; h < source_.size(); ++h) source_[h] = static_cast<std::uint32_t>(h);
  moved_node_.assign(mesh_.node_count(), 0);
  if (auto s = Label(); !s) return s.error();
  // The solids, in body order: extruded ones in 2.5D, the others in 3D afterwards.
  std::vector<int> general, extruded;
  for (std::size_t b = 0; b < solids_.by_body.size(); ++b) {
    const PreparedSolid* solid = solids_.by_body[b].get();
    if (solid == nullptr || !solid->fitted()) continue;
    if (ctx_.cancelled()) return Cancelled("cancelled while fitting boundaries");
    ctx_.report("fit", 0.2 + 0.5 * b / solids_.by_body.size(), "fitting " + model_.bodies[b].name);
    if (solid->extrusion) {
      ExtrudedSheet(static_cast<int>(b), *solid->extrusion);
      extruded.push_back(static_cast<int>(b));
    } else {
      general.push_back(static_cast<int>(b));
    }
  }
  if (!general.empty()) {
    Unpinch(general);
    Incidence inc(mesh_.hexes, mesh_.node_count());
    std::vector<SheetFace> faces = FindSolidFaces(inc, general);
    fig_.interface_quads += faces.size();
    Project3D(inc, faces);
    const bool pillows = PillowsRun(), local_pillows = LocalPillowsRun();
    std::vector<FaceKey> keys;
    if (pillows || local_pillows)
      for (const SheetFace& sf : faces) keys.push_back(FaceNodes(mesh_.hexes, sf.in_hex, sf.in_face));
    if (options_.padding == PaddingLayers::kBothSides) PadMaterials(inc, faces);
    if (options_.untangling == Untangling::kPoorHexes) Untangle3D(general);
    if (ctx_.cancelled()) return Cancelled("cancelled while fitting boundaries");
    // The pillows go on the untangled padding (on tangled hexes their copies' offsets are
    // no good), and the mesh is untangled again.
    if (pillows) {
      PillowPatches(keys);
      if (options_.untangling == Untangling::kPoorHexes) Untangle3D(general);
    } else if (const std::vector<std::uint32_t> seeds = LocalPillowSeeds(); local_pillows && !seeds.empty()) {
      // Around the nodes still off their edges (and the cut turns' corners). The nodes
      // ReturnToEdges put back stay released (free to slide off again in the second
      // untangling) outside the pillow's border, which holds its own again: holding every one
      // again left case 53 of bench/results/2026-12-21-local-pillows.txt with a rim node off.
      const std::vector<char> only = QuadsAtNodes(keys, seeds, options_.released_pillow_rings);
      PillowPatches(keys, &only);
      if (options_.untangling == Untangling::kPoorHexes) Untangle3D(general);
    }
  } else if (options_.untangling == Untangling::kPoorHexes &&
             options_.extruded_untangling == ExtrudedUntangling::kOn) {
    // The 2.5D method's hexes: nodes inside a material move, and the walls' nodes slide
    // along their walls (those on a cap plane, a rectilinear interface or a domain side stay).
    UntangleRounds(extruded);
    fig_.extruded_untangled = true;
  }
  if (ctx_.cancelled()) return Cancelled("cancelled while fitting boundaries");
  ctx_.report("fit", 0.8, "rebuilding boundary quads");
  fig_.padding_hexes = mesh_.hex_count() - hexes_before_;
  Incidence inc(mesh_.hexes, mesh_.node_count());
  RebuildQuads(inc);
  Measure(inc);
  CollectSurfaceNodes(inc);
  fig_.features_held = fig_.feature_nodes_released == 0;  // set by ReturnToEdges alone
  // (No node is pushed twice: the middle-corner rule clears the feature mark of the node it moves.)
  for (std::uint32_t v : corners_cut_)  // those a local pillow's border did not put back
    if (const auto on = on_patches_.find(v); on == on_patches_.end() || on->second.size() < 2) ++fig_.feature_corners_cut;
  fig_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ctx_.report("fit", 1.0, "done");
  return fig_;
}

Status Fitter::Label() {
  const std::size_t n = mesh_.hex_count();
  owner_.assign(n, kUnknownOwner);
  std::vector<Box> bounds;
  for (const auto& s : solids_.by_body)
    if (s) bounds.push_back(s->index->bounds());
  std::vector<std::uint64_t> relabelled(8, 0);
  std::atomic<bool> stop{false};
  detail::ParallelChunks(n, [&](int chunk, std::size_t begin, std::size_t end) {
    for (std::size_t h = begin; h < end; ++h) {
      if (((h - begin) & 0xfff) == 0 && ctx_.cancelled()) {
        stop = true;
        return;
      }
      const Eigen::Vector3d c = Centroid(mesh_, static_cast<std::uint32_t>(h));
      bool near = false;
      for (const Box& b : bounds) {
        bool in = true;
        for (int a = 0; a < 3 && in; ++a) in = c[a] >= b.min[a] && c[a] <= b.max[a];
        near = near || in;
      }
      if (!near) continue;
      const int owner = OwnerAt(c);
      owner_[h] = owner;
      const int m = MaterialOf(owner);
      if (m != mesh_.hex_material[h]) {
        mesh_.hex_material[h] = m;
        changed_hex_[h] = 1;
        ++relabelled[chunk];
      }
    }
  });
  if (stop) return Cancelled("cancelled while labelling hexes");
  for (auto r : relabelled) fig_.hexes_relabelled += r;
  return {};
}

double Fitter::LocalSize(std::uint32_t v) {
  auto it = local_size_.find(v);
  if (it != local_size_.end()) return it->second;
  if (v >= nodes_before_) return 0.0;
  if (!original_inc_) original_inc_ = std::make_unique<Incidence>(original_conn_, nodes_before_);
  double sum = 0.0;
  int count = 0;
  for (const std::uint32_t* h = original_inc_->begin(v); h != original_inc_->end(v); ++h) {
    const std::uint32_t* hv = &original_conn_[8 * *h];
    for (int k : hex::kCornerFrame[CornerOf(hv, v)]) {
      sum += (Pos(original_xyz_, hv[k]) - Pos(original_xyz_, v)).norm();
      ++count;
    }
  }
  const double size = count > 0 ? sum / count : 0.0;
  local_size_[v] = size;
  return size;
}

NodeConstraint Fitter::Constraints(const Incidence& inc, std::uint32_t v, bool* solid_faces_in_one_plane,
                                   bool with_solid_planes) const {
  NodeConstraint con = OnDomainSides(model_.domain.box, Pos(mesh_.xyz, v));
  bool in_plane = true;
  int plane_axis = -1, solid_faces = 0;
  for (const std::uint32_t* it = inc.begin(v); it != inc.end(v); ++it) {
    const std::uint32_t h = *it;
    for (int f = 0; f < 6; ++f) {
      const FaceKey q = FaceNodes(mesh_.hexes, h, f);
      if (q[0] != v && q[1] != v && q[2] != v && q[3] != v) continue;
      const std::uint32_t o = FaceNeighbour(mesh_.hexes, inc, h, f);
      if (o == kNone || mesh_.hex_material[o] == mesh_.hex_material[h] || o < h) continue;
      int axis = -1;
      double c = 0.0;
      const bool planar = FacePlane(mesh_.xyz, q, &axis, &c);
      const int later = std::max(OwnerConst(h), OwnerConst(o));
      if (SolidOf(later) == nullptr) {
        if (planar) con.Add(axis, c);  // a rectilinear interface stays on its plane
        continue;
      }
      ++solid_faces;
      if (planar && IsExactFacePlane(later, axis, c)) {
        if (with_solid_planes) con.Add(axis, c);
        if (plane_axis < 0) plane_axis = axis;
        if (plane_axis != axis) in_plane = false;
      } else {
        in_plane = false;
      }
    }
  }
  if (solid_faces_in_one_plane) *solid_faces_in_one_plane = in_plane && plane_axis >= 0 && solid_faces > 0;
  return con;
}

void Fitter::RebuildQuads(const Incidence& inc) {
  std::vector<char> in_t(mesh_.hex_count(), 0);
  for (std::size_t h = 0; h < mesh_.hex_count(); ++h) in_t[h] = changed_hex_[h];
  for (std::size_t v = 0; v < mesh_.node_count(); ++v)
    if (moved_node_[v])
      for (const std::uint32_t* it = inc.begin(static_cast<std::uint32_t>(v)); it != inc.end(static_cast<std::uint32_t>(v)); ++it)
        in_t[*it] = 1;
  // Relabelled hexes' neighbours.
  {
    std::vector<char> mark(mesh_.node_count(), 0);
    for (std::size_t h = 0; h < hexes_before_; ++h)
      if (changed_hex_[h])
        for (int c = 0; c < 8; ++c) mark[mesh_.hexes[8 * h + c]] = 1;
    for (std::size_t v = 0; v < mesh_.node_count(); ++v)
      if (mark[v])
        for (const std::uint32_t* it = inc.begin(static_cast<std::uint32_t>(v)); it != inc.end(static_cast<std::uint32_t>(v)); ++it)
          in_t[*it] = 1;
  }
  // Old faces of the touched hexes (as built) that two of them share or that lie on the box.
  // (Sorted lists rather than hash maps: a few hundred thousand faces, scanned once.)
  std::vector<FaceKey> old_faces;
  for (std::size_t h = 0; h < hexes_before_; ++h)
    if (in_t[h])
      for (int f = 0; f < 6; ++f) old_faces.push_back(Sorted(FaceNodes(original_conn_, static_cast<std::uint32_t>(h), f)));
  std::sort(old_faces.begin(), old_faces.end());
  auto old_count = [&](const FaceKey& k) {
    const auto range = std::equal_range(old_faces.begin(), old_faces.end(), k);
    return static_cast<int>(range.second - range.first);
  };
  std::vector<std::uint32_t> kept_quads;
  std::vector<std::int32_t> kept_tags;
  for (std::size_t q = 0; q < mesh_.quad_count(); ++q) {
    const FaceKey k = Sorted({mesh_.quads[4 * q], mesh_.quads[4 * q + 1], mesh_.quads[4 * q + 2], mesh_.quads[4 * q + 3]});
    const int count = old_count(k);
    if (count == 2 || (count == 1 && mesh_.boundary_tags[TagIndex(mesh_.quad_tag[q])].side >= 0)) continue;
    for (int c = 0; c < 4; ++c) kept_quads.push_back(mesh_.quads[4 * q + c]);
    kept_tags.push_back(mesh_.quad_tag[q]);
  }
  struct Side {
    FaceKey key;
    std::uint32_t hex;
    int face;
    bool operator<(const Side& o) const { return key < o.key; }
  };
  std::vector<Side> faces;
  for (std::size_t h = 0; h < mesh_.hex_count(); ++h)
    if (in_t[h])
      for (int f = 0; f < 6; ++f)
        faces.push_back({Sorted(FaceNodes(mesh_.hexes, static_cast<std::uint32_t>(h), f)), static_cast<std::uint32_t>(h), f});
  std::sort(faces.begin(), faces.end());
  std::vector<std::pair<int, FaceKey>> side_faces;
  std::vector<std::pair<std::pair<int, int>, FaceKey>> interface_faces;
  const Box& dom = model_.domain.box;
  for (std::size_t i = 0; i < faces.size();) {
    if (i + 1 < faces.size() && faces[i + 1].key == faces[i].key) {
      const Side& a = faces[i];
      const Side& b = faces[i + 1];
      const int ma = mesh_.hex_material[a.hex], mb = mesh_.hex_material[b.hex];
      if (ma != mb) {
        const Side& low = ma < mb ? a : b;
        interface_faces.push_back({{std::min(ma, mb), std::max(ma, mb)}, FaceNodes(mesh_.hexes, low.hex, low.face)});
      }
      i += 2;
      continue;
    }
    // Seen once: on the domain box, or shared with an untouched hex (its quad was kept).
    const FaceKey q = FaceNodes(mesh_.hexes, faces[i].hex, faces[i].face);
    ++i;
    int axis = -1;
    double c = 0.0;
    if (!FacePlane(mesh_.xyz, q, &axis, &c)) continue;
    if (c == dom.min[axis]) side_faces.push_back({2 * axis, q});
    else if (c == dom.max[axis]) side_faces.push_back({2 * axis + 1, q});
  }
  std::sort(side_faces.begin(), side_faces.end());
  std::sort(interface_faces.begin(), interface_faces.end());
  mesh_.quads = std::move(kept_quads);
  mesh_.quad_tag = std::move(kept_tags);
  for (const auto& [s, q] : side_faces) AddQuad(SideTag(s), q);
  for (const auto& [pair, q] : interface_faces) AddQuad(InterfaceTag(pair.first, pair.second), q);
  std::vector<char> present;
  for (std::int32_t m : mesh_.hex_material) {
    if (m >= static_cast<int>(present.size())) present.resize(m + 1, 0);
    present[m] = 1;
  }
  std::vector<Region> regions;
  for (int m = 0; m < static_cast<int>(present.size()); ++m)
    if (present[m]) regions.push_back({m, RegionName(m)});
  mesh_.regions = std::move(regions);
}

void Fitter::Measure(const Incidence& inc) {
  // Interface nodes: projected nodes that hexes of two materials share.
  for (const auto& [v, solid] : projected_) {
    bool two = false;
    const std::uint32_t* b = inc.begin(v);
    for (const std::uint32_t* it = b; it != inc.end(v) && !two; ++it) two = mesh_.hex_material[*it] != mesh_.hex_material[*b];
    if (!two) continue;
    ++fig_.interface_nodes;
    const double d = SolidOf(solid)->index->Closest(Pos(mesh_.xyz, v)).distance;
    fig_.max_distance = std::max(fig_.max_distance, d);
    const double size = LocalSize(v);
    if (size > 0) fig_.max_distance_relative = std::max(fig_.max_distance_relative, d / size);
  }
  double min_sj = 1.0;
  for (std::uint32_t h = 0; h < mesh_.hex_count(); ++h) {
    if (!Touched(h)) continue;
    const double sj = HexSJ(h);
    min_sj = std::min(min_sj, sj);
    fig_.inverted_after_fit += sj <= 0.0;
  }
  fig_.min_sj_after_fit = min_sj;
}

}  // namespace hexmesh::fit_detail

namespace hexmesh {

using fit_detail::Fitter;

SurfaceSlides SurfaceSlidesOf(const FitFigures& fit, const PreparedSolids& solids) {
  SurfaceSlides slides;
  for (const SurfaceNode& n : fit.surface_nodes) {
    slides.nodes.push_back(n.node);
    slides.surface.push_back(n.body);
  }
  slides.project = [&solids](int body, const Eigen::Vector3d& p, Eigen::Vector3d* on, Eigen::Vector3d* normal) {
    const SurfacePoint sp = solids.by_body[static_cast<std::size_t>(body)]->index->Closest(p);
    *on = sp.point;
    *normal = sp.normal;
  };
  slides.edges = fit.edge_slides;
  return slides;
}

bool UsesGeneralMethod(const PreparedSolids& solids) {
  for (const auto& s : solids.by_body)
    if (s && s->fitted() && !s->extrusion) return true;
  return false;
}

FitOptions WithAttempt(const FitOptions& options, const FitAttempt& attempt) {
  FitOptions one = options;
  one.retries.clear();
  one.untangle_below = attempt.untangle_below;
  one.unpinch = attempt.unpinch;
  one.padding_normals = attempt.padding_normals;
  one.feature_nodes = attempt.feature_nodes;
  one.patch_pillows = attempt.patch_pillows;
  one.released_pillow_rings = attempt.released_pillow_rings;
  return one;
}

Status ValidateFitOptions(const FitOptions& options) {
  if (!(options.padding_offset > 0 && options.padding_offset < 1))
    return InvalidArgument("fit padding offset must be in (0, 1) (got " + std::to_string(options.padding_offset) + ")");
  if (!(options.extruded_padding_depth >= 0 && options.extruded_padding_depth < 1))
    return InvalidArgument("fit extruded padding depth must be in [0, 1) (got " +
                           std::to_string(options.extruded_padding_depth) + ")");
  if (options.smoothing_sweeps < 0)
    return InvalidArgument("fit smoothing sweeps must be >= 0 (got " + std::to_string(options.smoothing_sweeps) + ")");
  auto rings_ok = [](int rings) { return rings >= 0 && rings <= 8; };
  for (const FitAttempt& a : options.retries) {
    if (!(a.untangle_below > 0 && a.untangle_below <= 1))
      return InvalidArgument("fit retry untangling threshold must be in (0, 1] (got " + std::to_string(a.untangle_below) + ")");
    if (!rings_ok(a.released_pillow_rings))
      return InvalidArgument("fit retry pillow rings must be in [0, 8] (got " + std::to_string(a.released_pillow_rings) + ")");
  }
  if (!rings_ok(options.released_pillow_rings))
    return InvalidArgument("fit pillow rings must be in [0, 8] (got " + std::to_string(options.released_pillow_rings) + ")");
  if (!(options.untangle_below > 0 && options.untangle_below <= 1))
    return InvalidArgument("fit untangling threshold must be in (0, 1] (got " + std::to_string(options.untangle_below) + ")");
  return {};
}

bool AttemptJudge::Better(const AttemptScore& r, const AttemptScore& b) const {
  if (r.inverted != b.inverted) return r.inverted < b.inverted;
  const bool rm = MeetsTheBar(r), bm = MeetsTheBar(b);
  if (rm != bm) return rm;
  if (rm && r.off() != b.off()) return r.off() < b.off();
  return r.min_sj > b.min_sj;
}

bool AttemptJudge::Done(const AttemptScore& best, std::size_t next) const {
  // (An attempt that lets nodes go where poor hexes stay includes the attempt that holds
  // them: its first untangling is that one, so there is no holding attempt to make apart.)
  return (HoldsTheEdges(best) && best.min_sj >= held_min_) ||
         (MeetsTheBar(best) && (next >= options_.retries.size() || options_.retries[next].feature_nodes == FeatureNodes::kFree));
}

bool AttemptJudge::Makes(const AttemptScore& best, std::size_t i) {
  if (i >= options_.retries.size()) return false;
  if (options_.retries[i].patch_pillows != PatchPillows::kAtReleasedEdgeNodes) return true;
  if (!local_pillows_decided_) {
    local_pillows_decided_ = true;
    local_pillows_ = options_.local_pillows_at == LocalPillowsAt::kReleasedEdgeNodes
                         ? !(MeetsTheBar(best) && best.released == 0)
                         : !HoldsTheEdges(best);
  }
  return local_pillows_;
}

Result<FitFigures> FitBoundaries(HexMesh& mesh, const Model& model, const PreparedSolids& solids,
                                 const FitOptions& options, const RunContext& ctx) {
  if (Status valid = ValidateFitOptions(options); !valid) return valid.error();
  // Retries only where the 3D method runs (its attempts differ in more than the untangling
  // threshold) and the first attempt leaves its worst hex below retry_below; the input mesh
  // is kept for them.
  const bool may_retry = options.untangling == Untangling::kPoorHexes && !options.retries.empty() &&
                         UsesGeneralMethod(solids);
  std::optional<HexMesh> input;
  if (may_retry) input = mesh;
  Result<FitFigures> best = Fitter(mesh, model, solids, options, ctx).Run();
  auto score = [](const FitFigures& f) { return ScoreOf(f, f.inverted_after_fit, f.min_sj_after_fit); };
  AttemptJudge judge(options, options.retry_below);
  if (!best || !may_retry || judge.Done(score(*best), 0)) {
    if (best) best->attempts = 1;
    return best;
  }
  std::uint64_t attempts = 1;
  double seconds = best->seconds;
  for (std::size_t i = 0; i < options.retries.size(); ++i) {
    // Done before Makes, as GenerateMesh's loop asks it: after retries skipped (local pillows
    // not wanted) the next may be a free one, which an attempt at the bar does not need.
    if (judge.Done(score(*best), i)) break;
    if (!judge.Makes(score(*best), i)) continue;
    HexMesh trial = *input;
    Result<FitFigures> r = Fitter(trial, model, solids, WithAttempt(options, options.retries[i]), ctx).Run();
    ++attempts;
    if (!r) return r;
    seconds += r->seconds;
    if (judge.Better(score(*r), score(*best))) {
      best = std::move(r);
      mesh = std::move(trial);
    }
  }
  best->attempts = attempts;
  best->seconds = seconds;
  return best;
}

}  // namespace hexmesh
