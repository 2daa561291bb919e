// ThinPartBubbles: bubbles where a solid is a layer thinner than a few cells (facing walls,
// normals more than 150 degrees apart) or a wedge sharper than 30 degrees, none at the corners
// of prisms (table-driven; the bubbles' sizes are checked against the thickness worked out
// here from the shape).
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/model.h"
#include "core/solids.h"
#include "core/thin_parts.h"

namespace hexmesh {
namespace {

// A Z prism of the outline from z = -5 to 5 in a 40^3 box of base size 4 (cells of 4: a
// part thinner than 8 is thin at the default 2 cells across).
Model PrismModel(const std::vector<Eigen::Vector2d>& outline) {
  Model m;
  m.name = "thin";
  m.domain.box = {{-20, -20, -20}, {20, 20, 20}};
  m.domain.material = 1;
  m.domain.name = "air";
  m.density.base_size = 4;
  Prism p;
  p.axis = Axis::kZ;
  p.low = -5;
  p.high = 5;
  p.outline = outline;
  m.bodies.push_back({"iron", 2, p});
  return m;
}

struct Case {
  const char* name;
  std::vector<Eigen::Vector2d> outline;  // counter-clockwise
  bool thin;                             // bubbles expected
  double thinnest;                       // the smallest thickness they may stand for (0: not checked)
};

TEST(ThinPartBubbles, LayersAndSharpWedgesButNotPrismCorners) {
  const double kPi = 3.14159265358979323846;
  // A slanted plate 1 thick (its walls at 20 degrees to x): thin, bubbles of half of 1.
  const double c = std::cos(20 * kPi / 180), s = std::sin(20 * kPi / 180);
  auto rot = [&](double x, double y) { return Eigen::Vector2d(c * x - s * y, s * x + c * y); };
  // A wedge of 20 degrees (tip at the origin, 12 long): thin all the way to its tip.
  const double w = std::tan(10 * kPi / 180) * 12;
  const std::vector<Case> cases = {
      {"slanted_plate", {rot(-10, -0.5), rot(10, -0.5), rot(10, 0.5), rot(-10, 0.5)}, true, 1.0},
      {"wedge_20_degrees", {{0, 0}, {12, -w}, {12, w}}, true, 0.0},
      {"triangle_56_degrees", {{-6.3, -5.1}, {7.2, -3.3}, {-1.1, 8.4}}, false, 0.0},
      {"square", {{-6, -6}, {6, -6}, {6, 6}, {-6, 6}}, false, 0.0},
  };
  for (const Case& k : cases) {
    const Model m = PrismModel(k.outline);
    const auto solids = PrepareSolids(m, {}, {});
    ASSERT_TRUE(solids.ok()) << k.name << ": " << solids.error().message;
    const std::vector<Bubble> bubbles = ThinPartBubbles(m, *solids, {});
    EXPECT_EQ(!bubbles.empty(), k.thin) << k.name << ": " << bubbles.size() << " bubbles";
    // A bubble's size is thickness / cells_across (2): no finer than the thinnest part allows.
    for (const Bubble& b : bubbles) {
      EXPECT_GE(b.size, 0.5 * k.thinnest * (1 - 1e-2)) << k.name;
      EXPECT_LT(b.size, 4.0) << k.name;  // finer than the cells it refines
    }
  }
}

}  // namespace
}  // namespace hexmesh
