// The 27-tree plan: budgets refused before the memory is taken, no refinement far from the
// bubbles, closure and balance leaving only legal template patterns.
#include <algorithm>
#include <chrono>
#include <cmath>

#include <gtest/gtest.h>

#include "core/pipeline.h"
#include "core/quality.h"
#include "mesh_checks.h"

namespace hexmesh {
namespace {

Model BoxWithBubble(double size) {
  Model m;
  m.domain.box = {{0, 0, 0}, {100, 100, 100}};
  m.domain.name = "air";
  m.density.base_size = 10;
  m.density.bubbles = {{{50, 50, 50}, 12, size}};
  return m;
}

TEST(PlanRefinement, CountsExactlyWhatBuildMeshMakes) {
  const Model m = BoxWithBubble(1.2);
  const auto rec = RecognizeShapes(m, {}, {});
  const auto plan = PlanRefinement(m, *rec, {}, 0, {});
  ASSERT_TRUE(plan.ok()) << plan.error().message;
  const auto mesh = BuildMesh(m, *plan, {});
  ASSERT_TRUE(mesh.ok()) << mesh.error().message;
  EXPECT_EQ(mesh->hex_count(), plan->figures.estimated_hexes);
  EXPECT_EQ(plan->figures.base_cells, (std::array<int, 3>{10, 10, 10}));
  EXPECT_GT(plan->figures.leaves_per_level.at(2), 0u);
}

TEST(PlanRefinement, NoRefinementFarFromBubbles) {
  const Model m = BoxWithBubble(1.2);
  const auto r = GenerateMesh(m, {}, {});
  ASSERT_TRUE(r.ok());
  // Hexes whose centroid is more than 45 from the bubble centre are untouched base cells
  // (the refined zone is the bubble's box hull plus one balancing layer per level).
  for (std::size_t h = 0; h < r->mesh.hex_count(); ++h) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int k = 0; k < 8; ++k) c += r->mesh.node(r->mesh.hexes[8 * h + k]) / 8;
    if ((c - Eigen::Vector3d(50, 50, 50)).norm() > 45) {
      ASSERT_NEAR(testing::LongestEdge(r->mesh, h), 10.0, 1e-9) << "hex " << h;
    }
  }
  EXPECT_EQ(testing::CheckBubbles(r->mesh, m.density.bubbles), "");
}

TEST(PlanRefinement, OverBudgetIsRefusedFastBeforeMemory) {
  Model m = BoxWithBubble(0.05);  // would be ~1e9 hexes
  m.density.bubbles[0].radius = 40;
  const auto t0 = std::chrono::steady_clock::now();
  const auto r = GenerateMesh(m, {}, {});
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kResourceExhausted);
  EXPECT_NE(r.error().message.find("20000000"), std::string::npos) << r.error().message;
  EXPECT_LT(seconds, 1.0);
}

TEST(PlanRefinement, RequestBudgetAndCallerCap) {
  Model m = BoxWithBubble(1.2);
  m.density.max_elements = 2000;  // the base grid alone has 1000 cells; the bubble needs more
  auto r = GenerateMesh(m, {}, {});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kResourceExhausted);
  EXPECT_NE(r.error().message.find("2000"), std::string::npos);
  m.density.max_elements = 0;
  GenerateOptions capped;
  capped.max_elements_cap = 999;
  r = GenerateMesh(m, capped, {});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("999"), std::string::npos) << r.error().message;
}

TEST(PlanRefinement, TooDeepIsRejectedWithTheField) {
  Model m = BoxWithBubble(1e-6);
  m.density.bubbles[0].radius = 0.5;
  const auto r = GenerateMesh(m, {}, {});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(r.error().message.find("density.bubbles[0].size"), std::string::npos) << r.error().message;
}

// Axis-aligned models whose DRM has an interval much thinner than the base size, in the 40^3
// air box of base size 4 with a bubble of size 1.5 at the centre.
struct StretchedCase {
  const char* name;
  std::vector<Body> bodies;
};

std::vector<StretchedCase> StretchedCells() {
  return {
      {"a box 0.5 from a side (cells 0.5 x 3.6 x 3.9)", {{"iron", 2, Box{{-19.5, -4.3, -3.7}, {5.2, 4.1, 4.4}}}}},
      {"a box 1 from a side", {{"iron", 2, Box{{-19, -4.3, -3.7}, {5.2, 4.1, 4.4}}}}},
      {"a gap of 0.6 between two blocks",
       {{"iron", 2, Box{{-9, -6, -5}, {-0.3, 6, 5}}}, {"copper", 3, Box{{0.3, -6, -5}, {9, 6, 5}}}}},
      {"a plate 1.2 thick across the bubble's edge", {{"iron", 2, Box{{-12, -18, -0.6}, {14, 8, 0.6}}}}},
  };
}

Model StretchedModel(const StretchedCase& c) {
  Model m;
  m.domain.box = {{-20, -20, -20}, {20, 20, 20}};
  m.domain.name = "air";
  m.domain.material = 1;
  m.bodies = c.bodies;
  m.density.base_size = 4;
  m.density.bubbles = {{{0, 0, 0}, 16, 1.5}};
  return m;
}

Result<HexMesh> BuiltWith(const Model& m, const RefineOptions& options, RefinementFigures* figures) {
  const auto rec = RecognizeShapes(m, {}, {});
  if (!rec.ok()) return rec.error();
  const auto plan = PlanRefinement(m, *rec, options, 0, {});
  if (!plan.ok()) return plan.error();
  *figures = plan->figures;
  return BuildMesh(m, *plan, {});
}

double MinSj(const HexMesh& mesh) {
  const std::vector<double> sj = ScaledJacobians(mesh);
  return *std::min_element(sj.begin(), sj.end());
}

// ThinCells::kUngraded: no leaf of a stretched base cell keeps a template below
// thin_template_sj, so the mesh as built (before any node is moved) has no hex below it
// (unstretched cells' templates reach 0.29 at least); it stays conforming, exact and within the
// bubble's size, and costs at most thin_cell_growth more hexes.
TEST(PlanRefinement, StretchedCellsKeepNoPoorTemplate) {
  for (const StretchedCase& c : StretchedCells()) {
    SCOPED_TRACE(c.name);
    const Model m = StretchedModel(c);
    RefineOptions as_planned;
    as_planned.thin_cells = ThinCells::kAsPlanned;
    const RefineOptions ungraded;
    RefinementFigures planned_fig, fig;
    const auto planned = BuiltWith(m, as_planned, &planned_fig);
    const auto mesh = BuiltWith(m, ungraded, &fig);
    ASSERT_TRUE(planned.ok()) << planned.error().message;
    ASSERT_TRUE(mesh.ok()) << mesh.error().message;
    ASSERT_LT(MinSj(*planned), ungraded.thin_template_sj) << "the case must need it";
    EXPECT_EQ(planned_fig.thin_cell_refinements, 0u);

    EXPECT_GE(MinSj(*mesh), ungraded.thin_template_sj);
    EXPECT_GT(fig.thin_cell_refinements, 0u);
    EXPECT_EQ(fig.thin_templates_kept, 0u);
    EXPECT_EQ(fig.estimated_hexes, mesh->hex_count());
    EXPECT_GT(mesh->hex_count(), planned->hex_count());
    EXPECT_LE(static_cast<double>(mesh->hex_count()),
              (1 + ungraded.thin_cell_growth) * static_cast<double>(planned->hex_count()));
    EXPECT_EQ(testing::CheckConformity(*mesh, m.domain.box), "");
    EXPECT_EQ(testing::CheckBubbles(*mesh, m.density.bubbles), "");
    const auto exact = testing::ExactMaterialVolumes(m);
    const auto got = testing::MeshMaterialVolumes(*mesh);
    for (const auto& [material, volume] : exact) EXPECT_NEAR(got.at(material), volume, 1e-9 * volume) << material;

    // Through the whole pipeline the improvement stage then has the rest to do: above the
    // issue's bar of 0.3 (as planned, the stretched templates stayed at 0.10-0.29).
    const auto r = GenerateMesh(m, {}, {});
    ASSERT_TRUE(r.ok()) << r.error().message;
    EXPECT_GE(r->quality.scaled_jacobian.min, 0.3);
    EXPECT_EQ(r->refinement.thin_cell_refinements, fig.thin_cell_refinements);
  }
}

// Over thin_cell_growth the plan is restored: the same mesh as planned, with the figures saying
// how many poor templates were kept and at least what the refinement would have cost.
TEST(PlanRefinement, StretchedCellsOverTheGrowthLimitKeepThePlan) {
  const Model m = StretchedModel(StretchedCells()[0]);
  RefineOptions as_planned, limited;
  as_planned.thin_cells = ThinCells::kAsPlanned;
  limited.thin_cell_growth = 0.01;  // the refinement adds about 11 %
  RefinementFigures planned_fig, fig, full_fig;
  const auto planned = BuiltWith(m, as_planned, &planned_fig);
  const auto mesh = BuiltWith(m, limited, &fig);
  const auto full = BuiltWith(m, {}, &full_fig);
  ASSERT_TRUE(planned.ok() && mesh.ok() && full.ok());
  EXPECT_EQ(mesh->hexes, planned->hexes);
  EXPECT_EQ(mesh->xyz, planned->xyz);
  EXPECT_EQ(fig.thin_cell_refinements, 0u);
  EXPECT_GT(fig.thin_templates_kept, 0u);
  // At least what the limit allowed, at most what the full refinement adds (the rounds stop
  // once the leaves alone pass the limit).
  EXPECT_GT(static_cast<double>(fig.thin_cell_hexes_refused), limited.thin_cell_growth * static_cast<double>(planned->hex_count()));
  EXPECT_LE(fig.thin_cell_hexes_refused, full->hex_count() - planned->hex_count());
  EXPECT_EQ(fig.closure_refinements, planned_fig.closure_refinements);
  // A budget below the refined count also keeps the plan instead of failing the request.
  Model tight = m;
  tight.density.max_elements = planned->hex_count() + 10;
  const auto r = GenerateMesh(tight, {}, {});
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->mesh.hex_count(), planned->hex_count());
  EXPECT_GT(r->refinement.thin_templates_kept, 0u);
}

TEST(PlanRefinement, BadThinCellOptionsAreRejected) {
  const Model m = StretchedModel(StretchedCells()[0]);
  const auto rec = RecognizeShapes(m, {}, {});
  ASSERT_TRUE(rec.ok());
  struct Bad {
    RefineOptions options;
    const char* names;
  };
  std::vector<Bad> bad;
  for (double v : {0.5, std::nan(""), HUGE_VAL}) {
    bad.push_back({RefineOptions{}, "thin cell aspect"});
    bad.back().options.thin_cell_aspect = v;
  }
  for (double v : {-0.1, 1.5, std::nan("")}) {
    bad.push_back({RefineOptions{}, "thin template scaled Jacobian"});
    bad.back().options.thin_template_sj = v;
  }
  for (double v : {-1.0, std::nan(""), HUGE_VAL}) {
    bad.push_back({RefineOptions{}, "thin cell growth"});
    bad.back().options.thin_cell_growth = v;
  }
  for (const Bad& b : bad) {
    const auto r = PlanRefinement(m, *rec, b.options, 0, {});
    ASSERT_FALSE(r.ok()) << b.names;
    EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
    EXPECT_NE(r.error().message.find(b.names), std::string::npos) << r.error().message;
  }
}

TEST(PlanRefinement, CancelFlagStopsTheRun) {
  std::atomic<bool> cancel{true};
  RunContext ctx;
  ctx.cancel = &cancel;
  const auto r = GenerateMesh(BoxWithBubble(1.2), {}, ctx);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kCancelled);
}

}  // namespace
}  // namespace hexmesh
