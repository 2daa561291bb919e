// ImproveQuality on meshes of models with stretched base cells (thin DRM intervals next to
// thick ones, bubbles making transition templates there). Checked independently of the stage's
// own figures: the scaled Jacobians recomputed per hex, exact material volumes of the model,
// boundary quads on their planes, connectivity and conformity unchanged.
#include "core/improve_quality.h"

#include <atomic>
#include <cmath>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "core/fit_boundaries.h"
#include "core/pipeline.h"
#include "core/quality.h"
#include "mesh_checks.h"

namespace hexmesh {
namespace {

// The mesh as BuildMesh makes it (the stages called directly, so that whatever GenerateMesh
// does after BuildMesh is not applied).
// Built with the stretched cells' templates as planned (ThinCells::kAsPlanned): the stage
// must raise them where the refinement does not remove them (a stretch below
// RefineOptions::thin_cell_aspect, or a refinement over its growth limit).
HexMesh Built(const Model& m) {
  auto rec = RecognizeShapes(m, {}, {});
  EXPECT_TRUE(rec.ok()) << rec.error().message;
  RefineOptions as_planned;
  as_planned.thin_cells = ThinCells::kAsPlanned;
  auto plan = PlanRefinement(m, *rec, as_planned, kDefaultMaxElements, {});
  EXPECT_TRUE(plan.ok()) << plan.error().message;
  auto mesh = BuildMesh(m, *plan, {});
  EXPECT_TRUE(mesh.ok()) << mesh.error().message;
  return std::move(mesh.value());
}

double Min(const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); }

std::uint64_t Below(const std::vector<double>& v, double t) {
  return static_cast<std::uint64_t>(std::count_if(v.begin(), v.end(), [t](double s) { return s < t; }));
}

// The axis of the plane a quad lies on (its 4 nodes share that coordinate exactly), or -1.
int QuadAxis(const HexMesh& mesh, std::size_t q) {
  for (int a = 0; a < 3; ++a) {
    const double c = mesh.xyz[3 * mesh.quads[4 * q] + a];
    bool flat = true;
    for (int k = 1; k < 4; ++k) flat = flat && mesh.xyz[3 * mesh.quads[4 * q + k] + a] == c;
    if (flat) return a;
  }
  return -1;
}

struct StretchedCase {
  const char* name;
  Model model;
};

Model Air(const Eigen::Vector3d& size, double base) {
  Model m;
  m.domain.box = {{0, 0, 0}, size};
  m.domain.material = 1;
  m.domain.name = "air";
  m.density.base_size = base;
  return m;
}

std::vector<StretchedCase> StretchedCases() {
  std::vector<StretchedCase> out;
  {  // An air slab 5 wide between 10-wide cells: 2:1 cells, no interface (every node free).
    Model m = Air({60, 40, 40}, 10);
    m.bodies = {{"slab", 1, Box{{20, 0, 0}, {25, 40, 40}}}};
    m.density.bubbles = {{{22.5, 20, 20}, 7, 3.4}};
    out.push_back({"air slab 2:1", m});
  }
  {  // An iron plate 10/3 thick: 3:1 cells with a material interface on both sides.
    Model m = Air({60, 40, 40}, 10);
    m.bodies = {{"iron", 2, Box{{20, 10, 10}, {20 + 10.0 / 3, 30, 30}}}};
    m.density.bubbles = {{{21.5, 20, 20}, 8, 3.4}};
    out.push_back({"iron plate 3:1", m});
  }
  {  // Thin gaps on two axes: a copper block 4 from an iron block (cells 4 x 10 x 5).
    Model m = Air({50, 40, 40}, 10);
    m.bodies = {{"iron", 2, Box{{10, 10, 10}, {20, 30, 25}}}, {"copper", 3, Box{{24, 10, 10}, {34, 30, 25}}}};
    m.density.bubbles = {{{22, 20, 17}, 9, 3.4}};
    out.push_back({"gap between two blocks", m});
  }
  // The e-core example without its vertex bubbles (260k hexes): 6 mm gaps beside ~12 mm cells.
  out.push_back({"e-core 1.9:1", testing::ECoreModel(false)});
  return out;
}

// The requirement of the stage (issue 2): min scaled Jacobian above 0.3 on axis-aligned models.
constexpr double kRequiredMinSj = 0.3;

void ExpectSameConnectivity(const HexMesh& a, const HexMesh& b) {
  EXPECT_EQ(a.hexes, b.hexes);
  EXPECT_EQ(a.hex_material, b.hex_material);
  EXPECT_EQ(a.quads, b.quads);
  EXPECT_EQ(a.quad_tag, b.quad_tag);
}

void ExpectExactVolumes(const Model& m, const HexMesh& mesh) {
  const auto exact = testing::ExactMaterialVolumes(m);
  const auto got = testing::MeshMaterialVolumes(mesh);
  ASSERT_EQ(exact.size(), got.size());
  for (const auto& [mat, v] : exact) EXPECT_NEAR(got.at(mat), v, 1e-9 * v) << "material " << mat;
}

TEST(ImproveQuality, RaisesStretchedTemplatesAndKeepsTheGeometry) {
  for (const StretchedCase& c : StretchedCases()) {
    SCOPED_TRACE(c.name);
    HexMesh mesh = Built(c.model);
    const HexMesh before = mesh;
    const std::vector<double> sj0 = ScaledJacobians(mesh);
    const ImproveOptions options;  // the defaults, as the pipeline runs them
    ASSERT_LT(Min(sj0), options.target_min_sj) << "the case must need work";

    const auto fig = ImproveQuality(mesh, options, {});
    ASSERT_TRUE(fig.ok()) << fig.error().message;
    const std::vector<double> sj = ScaledJacobians(mesh);

    // The figures agree with an independent recount.
    EXPECT_NEAR(fig->min_sj_before, Min(sj0), 1e-12);
    EXPECT_NEAR(fig->min_sj_after, Min(sj), 1e-12);
    EXPECT_EQ(fig->hexes_below_target_before, Below(sj0, options.target_min_sj));
    EXPECT_EQ(fig->hexes_below_target_after, Below(sj, options.target_min_sj));
    EXPECT_GT(fig->nodes_moved, 0u);
    EXPECT_LE(fig->nodes_moved, fig->free_nodes + fig->sliding_nodes);
    EXPECT_GE(fig->seconds, 0.0);

    // Quality: the requirement is met, the minimum never decreases, the count below the target
    // does not grow, no hex that was at the target falls below it, every hex is positive.
    EXPECT_GT(Min(sj), kRequiredMinSj);
    EXPECT_GE(Min(sj), Min(sj0));
    EXPECT_LE(Below(sj, options.target_min_sj), Below(sj0, options.target_min_sj));
    for (std::size_t h = 0; h < sj.size(); ++h) {
      if (sj0[h] >= options.target_min_sj) {
        ASSERT_GE(sj[h], options.target_min_sj) << "hex " << h;
      }
      ASSERT_GT(sj[h], 0.0) << "hex " << h;
    }

    // Geometry: connectivity, conformity and material volumes unchanged; every boundary quad
    // stays on its plane, and a node on quads of two planes (an edge of the boundary) stays put.
    ExpectSameConnectivity(mesh, before);
    EXPECT_EQ(testing::CheckConformity(mesh, c.model.domain.box), "");
    ExpectExactVolumes(c.model, mesh);
    const auto vol0 = testing::MeshMaterialVolumes(before), vol = testing::MeshMaterialVolumes(mesh);
    for (const auto& [mat, v] : vol0) EXPECT_NEAR(vol.at(mat), v, 1e-9 * v) << "material " << mat;
    std::vector<int> axis_of_node(mesh.node_count(), -1);  // -2: on quads of two planes
    for (std::size_t q = 0; q < mesh.quad_count(); ++q) {
      const int axis = QuadAxis(before, q);
      ASSERT_GE(axis, 0);
      ASSERT_EQ(QuadAxis(mesh, q), axis) << "quad " << q << " left its plane";
      for (int k = 0; k < 4; ++k) {
        const std::uint32_t n = mesh.quads[4 * q + k];
        EXPECT_EQ(mesh.xyz[3 * n + axis], before.xyz[3 * n + axis]) << "node " << n;
        int& seen = axis_of_node[n];
        seen = seen == -1 || seen == axis ? axis : -2;
      }
    }
    for (std::size_t n = 0; n < mesh.node_count(); ++n)
      if (axis_of_node[n] == -2) {
        for (int a = 0; a < 3; ++a) ASSERT_EQ(mesh.xyz[3 * n + a], before.xyz[3 * n + a]) << "node " << n;
      }

    // The count of moved nodes is right.
    std::size_t moved = 0;
    for (std::size_t n = 0; n < mesh.node_count(); ++n)
      moved += mesh.node(n) != before.node(n);
    EXPECT_EQ(moved, fig->nodes_moved);
  }
}

TEST(ImproveQuality, WithoutSlidingNoBoundaryNodeMoves) {
  for (const StretchedCase& c : StretchedCases()) {
    SCOPED_TRACE(c.name);
    HexMesh mesh = Built(c.model);
    const HexMesh before = mesh;
    const double min0 = Min(ScaledJacobians(mesh));
    ImproveOptions options;
    options.boundary_nodes = BoundaryNodes::kFixed;
    const auto fig = ImproveQuality(mesh, options, {});
    ASSERT_TRUE(fig.ok()) << fig.error().message;
    EXPECT_EQ(fig->sliding_nodes, 0u);
    for (std::uint32_t n : mesh.quads)
      for (int a = 0; a < 3; ++a) ASSERT_EQ(mesh.xyz[3 * n + a], before.xyz[3 * n + a]) << "node " << n;
    const double min1 = Min(ScaledJacobians(mesh));
    EXPECT_GE(min1, min0);
    EXPECT_GT(min1, 0.0);
    ExpectSameConnectivity(mesh, before);
    ExpectExactVolumes(c.model, mesh);
  }
}

TEST(ImproveQuality, AGoodMeshAndModeOffAreLeftBitIdentical) {
  // Cubic base cells: every template is well above the default target.
  Model cube = Air({30, 30, 30}, 10);
  cube.bodies = {{"iron", 2, Box{{10, 10, 10}, {20, 20, 20}}}};
  cube.density.bubbles = {{{15, 15, 15}, 6, 1.2}};
  HexMesh mesh = Built(cube);
  const HexMesh before = mesh;
  ASSERT_GE(Min(ScaledJacobians(mesh)), ImproveOptions{}.target_min_sj) << "the case must need no work";
  const auto fig = ImproveQuality(mesh, {}, {});
  ASSERT_TRUE(fig.ok());
  EXPECT_EQ(mesh.xyz, before.xyz);
  ExpectSameConnectivity(mesh, before);
  EXPECT_EQ(fig->hexes_below_target_before, 0u);
  EXPECT_EQ(fig->nodes_moved, 0u);
  EXPECT_EQ(fig->min_sj_before, fig->min_sj_after);

  // A stretched mesh with the stage off.
  HexMesh stretched = Built(StretchedCases()[1].model);
  const HexMesh stretched0 = stretched;
  ImproveOptions off;
  off.mode = ImproveMode::kOff;
  ASSERT_TRUE(ImproveQuality(stretched, off, {}).ok());
  EXPECT_EQ(stretched.xyz, stretched0.xyz);
  // And with no sweeps.
  ImproveOptions none;
  none.max_sweeps = 0;
  ASSERT_TRUE(ImproveQuality(stretched, none, {}).ok());
  EXPECT_EQ(stretched.xyz, stretched0.xyz);
}

// The polish (ImproveOptions::polish): after the target, the stage works towards polish_target.
// Checked against the same stage without it (the first run is the same, so its minimum is the
// one the polish starts from) and by recounting the scaled Jacobians.
TEST(ImproveQuality, ThePolishRaisesTheMinimumAndKeepsTheFirstTarget) {
  for (const StretchedCase& c : StretchedCases()) {
    if (std::string(c.name).rfind("e-core", 0) == 0) continue;  // the costly one; the others suffice
    SCOPED_TRACE(c.name);
    const HexMesh built = Built(c.model);
    const std::vector<double> sj0 = ScaledJacobians(built);
    ImproveOptions plain, polish;
    plain.polish = Polish::kOff;
    polish.polish = Polish::kAlways;
    HexMesh a = built, b = built;
    const auto fa = ImproveQuality(a, plain, {});
    const auto fb = ImproveQuality(b, polish, {});
    ASSERT_TRUE(fa.ok() && fb.ok());
    const std::vector<double> sja = ScaledJacobians(a), sjb = ScaledJacobians(b);
    ASSERT_LT(Min(sja), polish.polish_target) << "the case must leave room for the polish";
    ASSERT_GT(Min(sja), 0.0);

    EXPECT_FALSE(fa->polished);
    EXPECT_TRUE(fb->polished);
    EXPECT_EQ(fb->min_sj_before_polish, fa->min_sj_after);
    EXPECT_NEAR(fb->min_sj_after, Min(sjb), 1e-12);
    EXPECT_EQ(fb->hexes_below_target_after, Below(sjb, polish.target_min_sj));
    EXPECT_EQ(fb->hexes_below_polish_target_after, Below(sjb, polish.polish_target));

    // Higher, and at least as good at both targets; no hex at the first target as built falls
    // below it, and none is inverted.
    EXPECT_GT(Min(sjb), Min(sja) + 0.01);
    EXPECT_LE(Below(sjb, polish.target_min_sj), Below(sja, polish.target_min_sj));
    EXPECT_LT(Below(sjb, polish.polish_target), Below(sja, polish.polish_target));
    for (std::size_t h = 0; h < sjb.size(); ++h) {
      if (sj0[h] >= polish.target_min_sj) {
        ASSERT_GE(sjb[h], polish.target_min_sj) << "hex " << h;
      }
      if (sja[h] >= polish.target_min_sj) {
        ASSERT_GE(sjb[h], polish.target_min_sj) << "hex " << h << ": at the target after the first run";
      }
      ASSERT_GT(sjb[h], 0.0) << "hex " << h;
    }
    // The geometry stays as the first run keeps it.
    ExpectSameConnectivity(b, built);
    EXPECT_EQ(testing::CheckConformity(b, c.model.domain.box), "");
    ExpectExactVolumes(c.model, b);

    // By default it is for the fitted solids' curved surfaces: without them, no polish, the
    // mesh as without it; and a polish target at or below the target is none.
    HexMesh d = built, e = built;
    const auto fd = ImproveQuality(d, {}, {});
    ASSERT_TRUE(fd.ok());
    EXPECT_FALSE(fd->polished);
    EXPECT_EQ(d.xyz, a.xyz);
    ImproveOptions low = polish;
    low.polish_target = low.target_min_sj;
    const auto fe = ImproveQuality(e, low, {});
    ASSERT_TRUE(fe.ok());
    EXPECT_FALSE(fe->polished);
    EXPECT_EQ(e.xyz, a.xyz);
  }
}

TEST(ImproveQuality, IsDeterministic) {
  const Model m = StretchedCases()[2].model;
  HexMesh a = Built(m), b = Built(m);
  ASSERT_TRUE(ImproveQuality(a, {}, {}).ok());
  ASSERT_TRUE(ImproveQuality(b, {}, {}).ok());
  EXPECT_EQ(a.xyz, b.xyz);
}

TEST(ImproveQuality, CancelStopsItAndLeavesAValidMesh) {
  const Model m = StretchedCases()[1].model;
  struct Case {
    const char* name;
    bool raise_before;        // the flag is up before the call
    const char* raise_on;     // or it is raised by the progress report whose message starts so
  };
  for (const Case& c : {Case{"before the call", true, ""}, Case{"at the start", false, "finding"},
                        Case{"after the first sweep", false, "sweep"}}) {
    SCOPED_TRACE(c.name);
    HexMesh mesh = Built(m);
    const double min0 = Min(ScaledJacobians(mesh));
    std::atomic<bool> cancel{c.raise_before};
    RunContext ctx;
    ctx.cancel = &cancel;
    const std::string prefix = c.raise_on;
    ctx.progress = [&](std::string_view stage, double, std::string_view message) {
      EXPECT_EQ(stage, "improve");
      if (!prefix.empty() && message.substr(0, prefix.size()) == prefix) cancel = true;
    };
    const auto fig = ImproveQuality(mesh, {}, ctx);
    ASSERT_FALSE(fig.ok());
    EXPECT_EQ(fig.error().code, ErrorCode::kCancelled);
    // Whatever was done before the cancel was accepted moves only.
    EXPECT_GE(Min(ScaledJacobians(mesh)), min0);
    ExpectExactVolumes(m, mesh);
  }
}

TEST(ImproveQuality, RejectsBadOptions) {
  HexMesh mesh = Built(StretchedCases()[0].model);
  const HexMesh before = mesh;
  struct Case {
    const char* name;
    ImproveOptions options;
  };
  ImproveOptions nan_target, big_target, sweeps, steps, nan_polish, big_polish;
  nan_target.target_min_sj = std::nan("");
  big_target.target_min_sj = 1.5;
  sweeps.max_sweeps = -1;
  steps.steps_per_visit = 0;
  nan_polish.polish_target = std::nan("");
  big_polish.polish_target = 1.5;
  big_polish.polish = Polish::kAlways;
  for (const Case& c : {Case{"NaN target", nan_target}, Case{"target above 1", big_target},
                        Case{"negative sweeps", sweeps}, Case{"zero steps", steps},
                        Case{"NaN polish target", nan_polish}, Case{"polish target above 1", big_polish}}) {
    const auto fig = ImproveQuality(mesh, c.options, {});
    ASSERT_FALSE(fig.ok()) << c.name;
    EXPECT_EQ(fig.error().code, ErrorCode::kInvalidArgument) << c.name;
  }
  EXPECT_EQ(mesh.xyz, before.xyz);
}

}  // namespace
}  // namespace hexmesh

namespace hexmesh {
namespace {

// Random boxes make random thin intervals (cells up to ~10:1), the case that reaches the lowest
// minima (issue 2: down to 0.08 before this stage).
TEST(ImproveQuality, RandomThinIntervalModels) {
  testing::TestRandom random(2026);
  auto pick = [&](double lo, double hi) { return random.Uniform(lo, hi); };
  for (int trial = 0; trial < 10; ++trial) {
    Model m = Air({pick(20, 50), pick(20, 50), pick(20, 50)}, 0);
    const Eigen::Vector3d size = m.domain.box.max;
    for (int b = 0; b < 1 + trial % 3; ++b) {
      Eigen::Vector3d lo, hi;
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::round(pick(1, size[a] - 6));
        hi[a] = std::min(lo[a] + std::round(pick(2, size[a] / 2)), size[a] - 1);
      }
      m.bodies.push_back({"box" + std::to_string(b), 2 + b % 2, Box{lo, hi}});
    }
    m.density.base_size = pick(4, 8);
    m.density.bubbles = {{{pick(0, size.x()), pick(0, size.y()), pick(0, size.z())}, pick(4, 10), m.density.base_size / 3.2}};
    SCOPED_TRACE("trial " + std::to_string(trial));
    HexMesh mesh = Built(m);
    const std::vector<double> sj0 = ScaledJacobians(mesh);
    const auto fig = ImproveQuality(mesh, {}, {});
    ASSERT_TRUE(fig.ok()) << fig.error().message;
    const std::vector<double> sj = ScaledJacobians(mesh);
    // Very thin intervals (cells beyond ~4:1) can stay below the 0.3 bar; asked here: never
    // worse, positive, fewer hexes below the target, geometry exact.
    EXPECT_GE(Min(sj), Min(sj0));
    EXPECT_GT(Min(sj), 0.0);
    EXPECT_LE(Below(sj, ImproveOptions{}.target_min_sj), Below(sj0, ImproveOptions{}.target_min_sj));
    ExpectExactVolumes(m, mesh);
    EXPECT_EQ(testing::CheckConformity(mesh, m.domain.box), "");
  }
}

}  // namespace
}  // namespace hexmesh

namespace hexmesh {
namespace {

// GenerateMesh runs the stage between BuildMesh and MeasureQuality and reports it.
TEST(ImproveQuality, GenerateMeshRunsItBeforeMeasuring) {
  const Model m = testing::ECoreModel(false);
  GenerateOptions off;
  off.improve.mode = ImproveMode::kOff;
  const auto plain = GenerateMesh(m, off, {});
  const auto improved = GenerateMesh(m, {}, {});
  ASSERT_TRUE(plain.ok() && improved.ok());
  EXPECT_LT(plain->quality.scaled_jacobian.min, kRequiredMinSj) << "the case must need work";
  EXPECT_NEAR(improved->improve.min_sj_before, plain->quality.scaled_jacobian.min, 1e-12);
  EXPECT_NEAR(improved->improve.min_sj_after, improved->quality.scaled_jacobian.min, 1e-12);
  EXPECT_GT(improved->quality.scaled_jacobian.min, kRequiredMinSj);
  EXPECT_GT(improved->improve.nodes_moved, 0u);
  EXPECT_EQ(improved->mesh.hexes, plain->mesh.hexes);
  ASSERT_EQ(improved->quality.materials.size(), plain->quality.materials.size());
  for (std::size_t i = 0; i < plain->quality.materials.size(); ++i)
    EXPECT_NEAR(improved->quality.materials[i].volume, plain->quality.materials[i].volume,
                1e-9 * plain->quality.materials[i].volume);
  bool timed = false;
  for (const auto& [stage, s] : improved->quality.stage_seconds) timed = timed || stage == "improve";
  EXPECT_TRUE(timed);
}

// A triangular prism with 56-degree corners from the domain side z = -20: after fitting, an air
// hex at an acute corner on the side spans 164 degrees there, and its free node on the side
// could turn it towards 150 degrees only in a direction in which two neighbouring hexes, just
// above the target, rise too; the soft-min's gradient weighs those two and points where the
// worst hex falls. The least-norm direction of the active gradients climbs.
TEST(ImproveQuality, TheActiveSetClimbsWhereTheSoftMinStalls) {
  Model m = testing::AirBoxWithBubble(20, 4, 16.0, 1.5);
  Prism p;
  p.axis = Axis::kZ;
  p.low = -20;
  p.high = 6.3;
  p.outline = {{-6.3, -5.1}, {7.2, -3.3}, {-1.1, 8.4}};
  m.bodies.push_back({"iron", 2, p});
  // The shoelace area of the outline times the height.
  const double area = 0.5 * std::abs((7.2 + 6.3) * (8.4 + 5.1) - (-1.1 + 6.3) * (-3.3 + 5.1));
  const double exact = area * (p.high - p.low);
  double min_sj[2] = {};
  const Ascent ascents[2] = {Ascent::kSoftMin, Ascent::kSoftMinAndActiveSet};
  for (int i = 0; i < 2; ++i) {
    GenerateOptions o;
    o.improve.ascent = ascents[i];
    o.improve.polish = Polish::kOff;  // the ascent to the target alone (the polish climbs on)
    const auto r = GenerateMesh(m, o, {});
    ASSERT_TRUE(r.ok()) << r.error().message;
    // Recomputed here, not read from the report.
    const std::vector<double> sj = ScaledJacobians(r->mesh);
    min_sj[i] = Min(sj);
    EXPECT_NEAR(r->quality.scaled_jacobian.min, min_sj[i], 1e-12);
    EXPECT_NEAR(testing::MeshMaterialVolumes(r->mesh).at(2), exact, 1e-9 * exact) << "the walls and corners stay";
    EXPECT_EQ(testing::CheckConformity(r->mesh, m.domain.box), "");
  }
  EXPECT_LT(min_sj[0], kRequiredMinSj) << "the case must stall without the active set";
  EXPECT_GE(min_sj[1], kRequiredMinSj);
}

// The sharp edges' nodes (SurfaceSlides::edges) of a tilted cylinder fitted by the first
// attempt alone: sliding (EdgeNodes::kSlideAlongEdge), those on their edges move along them
// and end on them, within their reach, and the released ones (off their edges) stay put;
// held (kFixed), none moves. Checked against the slides' own segments and the true rims.
TEST(ImproveQuality, SharpEdgeNodesSlideAlongTheirEdgesOnly) {
  Model m = testing::AirBoxWithBubble(40, 4, 36, 1.34);
  Cylinder c;
  c.base = {1.23, -23.59, 18.07};
  c.axis = {0.45, 34.06, -32.99};
  c.radius = 12.69;
  m.bodies.push_back({"iron", 2, c});
  GenerateOptions o;
  o.fit.retries.clear();  // the first attempt alone (FitBoundaries runs the retries itself)
  auto recognized = RecognizeShapes(m, o.recognize, {});
  ASSERT_TRUE(recognized.ok()) << recognized.error().message;
  auto planned = PlanRefinement(m, *recognized, o.refine, kDefaultMaxElements, {});
  ASSERT_TRUE(planned.ok()) << planned.error().message;
  auto built = BuildMesh(m, *planned, {});
  ASSERT_TRUE(built.ok()) << built.error().message;
  auto fit = FitBoundaries(*built, m, recognized->solids, o.fit, {});
  ASSERT_TRUE(fit.ok()) << fit.error().message;
  ASSERT_GT(fit->edge_slides.size(), 100u);
  const SurfaceSlides slides = SurfaceSlidesOf(*fit, recognized->solids);
  const HexMesh fitted = *built;
  const double min_before = Min(ScaledJacobians(fitted));
  auto off_rims = [&](const Eigen::Vector3d& p) { return testing::DistanceFromRims(c, p); };
  for (const EdgeNodes edges : {EdgeNodes::kFixed, EdgeNodes::kSlideAlongEdge}) {
    HexMesh mesh = fitted;
    ImproveOptions io = o.improve;
    io.edge_nodes = edges;
    io.curved_nodes = CurvedNodes::kSlideOnSurface;  // one run, the edges sliding from its start
    io.polish = Polish::kOff;
    const auto fig = ImproveQuality(mesh, io, {}, &slides);
    ASSERT_TRUE(fig.ok()) << fig.error().message;
    EXPECT_GE(Min(ScaledJacobians(mesh)), min_before);
    EXPECT_EQ(mesh.hexes, fitted.hexes);
    std::size_t moved = 0, released_moved = 0;
    for (const EdgeSlide& e : slides.edges) {
      const Eigen::Vector3d was = fitted.node(e.node), now = mesh.node(e.node);
      if (!OnEdge(e, was)) {
        released_moved += now != was;
        continue;
      }
      moved += (now - was).norm() > 1e-9;
      EXPECT_LE((now - e.anchor).norm(), e.reach * (1 + 1e-12)) << "node " << e.node;
      EXPECT_LE(off_rims(now), fit->max_tessellation_deviation + 1e-9) << "node " << e.node;
    }
    EXPECT_EQ(released_moved, 0u);
    if (edges == EdgeNodes::kSlideAlongEdge) {
      EXPECT_GT(moved, 0u);
      EXPECT_GT(fig->edge_nodes, 0u);
    } else {
      EXPECT_EQ(moved, 0u);
      EXPECT_EQ(fig->edge_nodes, 0u);
    }
  }
}

}  // namespace
}  // namespace hexmesh
