// The 27-tree plan: budgets refused before the memory is taken, no refinement far from the
// bubbles, closure and balance leaving only legal template patterns.
#include <chrono>

#include <gtest/gtest.h>

#include "core/pipeline.h"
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
