// Every validation rule, table-driven: a mutation of a valid model and the words the message
// must contain (the field and the value).
#include <cmath>
#include <functional>

#include <gtest/gtest.h>

#include "core/pipeline.h"
#include "mesh_checks.h"

namespace hexmesh {
namespace {

struct BadCase {
  const char* name;
  std::function<void(Model&)> mutate;
  std::vector<std::string> message_has;
};

Prism& CoilOf(Model& m) { return std::get<Prism>(m.bodies[1].shape); }
Box& FerriteOf(Model& m) { return std::get<Box>(m.bodies[0].shape); }

std::vector<BadCase> BadCases() {
  const double nan = std::nan("");
  return {
      {"zero base size", [](Model& m) { m.density.base_size = 0; }, {"density.baseSize", "0"}},
      {"negative base size", [](Model& m) { m.density.base_size = -3; }, {"density.baseSize", "-3"}},
      {"NaN base size", [nan](Model& m) { m.density.base_size = nan; }, {"density.baseSize", "NaN"}},
      {"negative bubble size", [](Model& m) { m.density.bubbles[0].size = -1; }, {"density.bubbles[0].size", "-1"}},
      {"zero bubble radius", [](Model& m) { m.density.bubbles[0].radius = 0; }, {"density.bubbles[0].radius"}},
      {"NaN bubble centre", [nan](Model& m) { m.density.bubbles[0].center.y() = nan; }, {"density.bubbles[0].center.y", "NaN"}},
      {"vertex bubble without size", [](Model& m) { m.density.vertex_bubbles = {6, 0}; }, {"density.vertexBubbles.size"}},
      {"inverted domain", [](Model& m) { m.domain.box.min.x() = 200; }, {"domain.box", "inverted", "200"}},
      {"empty domain", [](Model& m) { m.domain.box.max.z() = -80; }, {"domain.box", "empty", "-80"}},
      {"domain material 0", [](Model& m) { m.domain.material = 0; }, {"domain.material", "0"}},
      {"body material 0", [](Model& m) { m.bodies[2].material = 0; }, {"bodies[2].material", "0"}},
      {"inverted body box", [](Model& m) { FerriteOf(m).max.y() = -50; }, {"bodies[0].box", "inverted", "-50"}},
      {"empty body box", [](Model& m) { FerriteOf(m).max.x() = -40; }, {"bodies[0].box", "empty"}},
      {"NaN body", [nan](Model& m) { FerriteOf(m).min.z() = nan; }, {"bodies[0].box.min.z", "NaN"}},
      {"body outside the domain",
       [](Model& m) { FerriteOf(m) = {{200, 0, 0}, {210, 10, 10}}; },
       {"bodies[0]", "ferrite", "wholly outside", "200"}},
      {"prism low >= high", [](Model& m) { CoilOf(m).high = 20; }, {"bodies[1].prism", "low", "high"}},
      {"slanted outline edge", [](Model& m) { CoilOf(m).outline[2] = {20, 36}; }, {"bodies[1].prism.outline[1]", "slanted"}},
      {"too few outline points", [](Model& m) { CoilOf(m).outline.resize(3); }, {"bodies[1].prism.outline", "3 points"}},
      {"self-intersecting outline",
       [](Model& m) {
         // A figure-eight of two squares crossing at a shared edge segment.
         CoilOf(m).outline = {{0, 0}, {20, 0}, {20, 20}, {10, 20}, {10, -10}, {0, -10}};
       },
       {"bodies[1].prism.outline", "self-intersecting"}},
      {"outline folding back", [](Model& m) { CoilOf(m).outline = {{0, 0}, {20, 0}, {10, 0}, {10, 10}, {0, 10}}; },
       {"bodies[1].prism.outline", "folds back"}},
  };
}

TEST(ValidateModel, AcceptsTheECoreExample) {
  EXPECT_TRUE(ValidateModel(testing::ECoreModel(true)).ok());
}

TEST(ValidateModel, RejectsEachBadInputNamingFieldAndValue) {
  for (const BadCase& c : BadCases()) {
    Model m = testing::ECoreModel(true);
    c.mutate(m);
    const Status s = ValidateModel(m);
    ASSERT_FALSE(s.ok()) << c.name;
    EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument) << c.name;
    for (const std::string& word : c.message_has)
      EXPECT_NE(s.error().message.find(word), std::string::npos) << c.name << ": \"" << s.error().message
                                                                  << "\" lacks \"" << word << "\"";
  }
}

TEST(ValidateModel, GenerateMeshRejectsBadInputBeforeWork) {
  Model m = testing::ECoreModel(true);
  m.density.base_size = -1;
  const auto r = GenerateMesh(m, {}, {});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace hexmesh
