// Every validation rule, table-driven: a mutation of a valid model and the words the message
// must contain (the field and the value).
#include <cmath>
#include <functional>

#include <gtest/gtest.h>

#include "core/body_geometry.h"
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
      {"too few outline points", [](Model& m) { CoilOf(m).outline.resize(2); }, {"bodies[1].prism.outline", "2 points"}},
      {"two points, straight", [](Model& m) {
         CoilOf(m).outline.resize(2);
         CoilOf(m).bulge = {0, 0};
       }, {"bodies[1].prism.outline", "2 points"}},
      {"two points, the same arc there and back", [](Model& m) {
         CoilOf(m).outline.resize(2);
         CoilOf(m).bulge = {0.5, -0.5};
       }, {"bodies[1].prism.outline", "2 points"}},
      {"repeated outline point", [](Model& m) { CoilOf(m).outline[2] = CoilOf(m).outline[1]; },
       {"bodies[1].prism.outline[1]", "repeats the next point", "(25, -36)"}},
      {"bulge count", [](Model& m) { CoilOf(m).bulge = {0.5}; }, {"bodies[1].prism", "1 bulge values for 4 outline points"}},
      {"NaN bulge", [nan](Model& m) { CoilOf(m).bulge = {0, 0, nan, 0}; }, {"bodies[1].prism.outline[2].bulge", "NaN"}},
      {"huge bulge", [](Model& m) { CoilOf(m).bulge = {0, 0, 0, -2000}; },
       {"bodies[1].prism.outline[3].bulge", "-2000", "1000"}},
      {"slanted bow tie",
       [](Model& m) { CoilOf(m).outline = {{0, 0}, {20, 20}, {20, 0}, {0, 20}}; },
       {"bodies[1].prism.outline is self-intersecting", "edge 0 (0, 0) -> (20, 20)", "edge 2 (20, 0) -> (0, 20)"}},
      {"slanted edge touching a vertex",
       // The vertex (10, 10) lies exactly on the slanted edge (0, 0) -> (30, 30): a touch.
       [](Model& m) { CoilOf(m).outline = {{0, 0}, {30, 30}, {0, 30}, {10, 10}, {-10, 20}}; },
       {"bodies[1].prism.outline is self-intersecting"}},
      {"chords of arcs crossing",
       [](Model& m) {
         CoilOf(m).outline = {{0, 0}, {20, 20}, {20, 0}, {0, 20}};
         CoilOf(m).bulge = {0.1, 0, 0, 0};
       },
       {"bodies[1].prism.outline is self-intersecting", "arcs are checked by their chords"}},
      {"slanted fold back", [](Model& m) { CoilOf(m).outline = {{0, 0}, {20, 10}, {10, 5}, {0, 10}}; },
       {"bodies[1].prism.outline[1]", "folds back"}},
      {"cylinder radius 0", [](Model& m) { m.bodies[1].shape = Cylinder{{0, 0, 0}, {0, 0, 10}, 0}; },
       {"bodies[1].cylinder.radius", "0"}},
      {"cylinder NaN radius", [nan](Model& m) { m.bodies[1].shape = Cylinder{{0, 0, 0}, {0, 0, 10}, nan}; },
       {"bodies[1].cylinder.radius", "NaN"}},
      {"cylinder zero axis", [](Model& m) { m.bodies[1].shape = Cylinder{{0, 0, 0}, {0, 0, 0}, 5}; },
       {"bodies[1].cylinder.axis", "length 0"}},
      {"cylinder infinite axis", [](Model& m) { m.bodies[1].shape = Cylinder{{0, 0, 0}, {0, HUGE_VAL, 0}, 5}; },
       {"bodies[1].cylinder.axis.y", "Infinity"}},
      {"cylinder NaN base", [nan](Model& m) { m.bodies[1].shape = Cylinder{{0, 0, nan}, {0, 0, 1}, 5}; },
       {"bodies[1].cylinder.base.z", "NaN"}},
      {"cylinder outside the domain",
       // Along x from 126 (the domain ends at 120): the radius adds nothing along its axis.
       [](Model& m) { m.bodies[1].shape = Cylinder{{126, 0, 0}, {10, 0, 0}, 5}; },
       {"bodies[1]", "coil", "wholly outside", "x range [126, 136]"}},
      {"huge cylinder", [](Model& m) { m.bodies[1].shape = Cylinder{{0, 0, 0}, {0, 0, 10}, 1e12}; },
       {"bodies[1].cylinder.radius", "1e+12", "too large"}},
      {"huge slanted prism", [](Model& m) { CoilOf(m).outline = {{0, 0}, {30, 0}, {-2e9, 25}}; },
       {"bodies[1].prism.outline[2].u", "-2e+09", "too large"}},
      {"huge surface vertex",
       [](Model& m) {
         SurfaceSolid s;
         s.surface.vertices = {0, 0, 0, 1, 0, 0, 0, 5e10, 0};
         s.surface.triangles = {0, 1, 2};
         s.source = "STL file big.stl";
         m.bodies[1].shape = s;
       },
       {"bodies[1].surface.vertices[7] (vertex 2, y)", "5e+10", "too large", "in STL file big.stl"}},
      {"empty surface", [](Model& m) { m.bodies[1].shape = SurfaceSolid{}; }, {"bodies[1].surface", "is empty"}},
      {"surface vertices not triples",
       [](Model& m) {
         SurfaceSolid s;
         s.surface.vertices = {0, 0, 0, 1};
         s.surface.triangles = {0, 0, 0};
         s.source = "STL file a.stl";
         m.bodies[1].shape = s;
       },
       {"bodies[1].surface (STL file a.stl)", "not a multiple of 3"}},
      {"NaN surface vertex",
       [nan](Model& m) {
         SurfaceSolid s;
         s.surface.vertices = {0, 0, 0, 1, 0, 0, 0, nan, 0};
         s.surface.triangles = {0, 1, 2};
         m.bodies[1].shape = s;
       },
       {"bodies[1].surface.vertices[7]", "vertex 2, y", "NaN"}},
      {"surface outside the domain",
       [](Model& m) {
         SurfaceSolid s;
         s.surface.vertices = {0, 0, 130, 1, 0, 130, 0, 1, 130, 0, 0, 131};
         s.surface.triangles = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
         m.bodies[1].shape = s;
       },
       {"bodies[1]", "wholly outside", "z range [130, 131]"}},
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

// The magnitude bound is for bodies meshed as solids only: rectilinear ones keep any range.
TEST(ValidateModel, HugeRectilinearBodiesStayValid) {
  Model m = testing::ECoreModel(true);
  m.domain.box = {{-1e12, -1e12, -1e12}, {1e12, 1e12, 1e12}};
  CoilOf(m).outline = {{-2e11, -36}, {25, -36}, {25, 36}, {-2e11, 36}};
  const Status s = ValidateModel(m);
  EXPECT_TRUE(s.ok()) << s.error().message;
}

// Slanted edges and arcs are valid input since issue 4 (meshed as solids by the pipeline).
TEST(ValidateModel, AcceptsSlantedEdgesArcsCylindersAndSurfaces) {
  struct GoodCase {
    const char* name;
    std::function<void(Model&)> mutate;
  };
  const GoodCase cases[] = {
      {"slanted edge", [](Model& m) { CoilOf(m).outline[2] = {20, 36}; }},
      {"triangle", [](Model& m) { CoilOf(m).outline = {{0, 0}, {30, 0}, {10, 25}}; }},
      {"concave slanted", [](Model& m) { CoilOf(m).outline = {{0, 0}, {40, 0}, {20, 10}, {40, 30}, {0, 30}}; }},
      {"rounded corners",
       [](Model& m) {
         // A racetrack: straight sides joined by quarter arcs (bulge tan(22.5 deg)).
         const double b = std::tan(M_PI / 8);
         CoilOf(m).outline = {{-20, -30}, {20, -30}, {30, -20}, {30, 20}, {20, 30}, {-20, 30}, {-30, 20}, {-30, -20}};
         CoilOf(m).bulge = {0, b, 0, b, 0, b, 0, b};
       }},
      {"circle of two arcs",
       [](Model& m) {
         CoilOf(m).outline = {{-10, 0}, {10, 0}};
         CoilOf(m).bulge = {1, 1};
       }},
      {"half disc of two points",
       [](Model& m) {
         // The arc from (10, 0) to (-10, 0), the straight diameter back.
         CoilOf(m).outline = {{10, 0}, {-10, 0}};
         CoilOf(m).bulge = {1, 0};
       }},
      {"crescent of two points",
       [](Model& m) {
         // Two arcs on the same side of the chord, of different curvature.
         CoilOf(m).outline = {{10, 0}, {-10, 0}};
         CoilOf(m).bulge = {1, -0.5};
       }},
      {"half disc of quarter arcs",
       [](Model& m) {
         CoilOf(m).outline = {{10, 0}, {0, 10}, {-10, 0}};
         CoilOf(m).bulge = {std::tan(M_PI / 8), std::tan(M_PI / 8), 0};
       }},
      {"all-zero bulges", [](Model& m) { CoilOf(m).bulge = {0, 0, 0, 0}; }},
      {"oblique cylinder", [](Model& m) { m.bodies[1].shape = Cylinder{{0, 0, 20}, {10, 20, 30}, 8}; }},
      {"cylinder partly outside", [](Model& m) { m.bodies[1].shape = Cylinder{{110, 0, 0}, {20, 0, 0}, 5}; }},
      {"surface",
       [](Model& m) {
         SurfaceSolid s;
         s.surface.vertices = {0, 0, 0, 10, 0, 0, 0, 10, 0, 0, 0, 10};
         s.surface.triangles = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
         m.bodies[1].shape = s;
       }},
  };
  for (const GoodCase& c : cases) {
    Model m = testing::ECoreModel(true);
    c.mutate(m);
    const Status s = ValidateModel(m);
    EXPECT_TRUE(s.ok()) << c.name << ": " << s.error().message;
  }
}

TEST(BodyBounds, TrueBoundsOfEveryShape) {
  const auto near = [](const Box& b, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
    return (b.min - lo).cwiseAbs().maxCoeff() < 1e-12 && (b.max - hi).cwiseAbs().maxCoeff() < 1e-12;
  };
  // A cylinder along (0, 3, 4) (length 5) of radius 1: the discs span +-sqrt(1 - n_i^2).
  Body cyl{"c", 2, Cylinder{{1, 2, 3}, {0, 3, 4}, 1}};
  EXPECT_TRUE(near(BodyBounds(cyl), {0, 2 - 0.8, 3 - 0.6}, {2, 5 + 0.8, 7 + 0.6}));
  // A prism along X whose (u, v) = (y, z) outline is a half disc of radius 10 above z = 0:
  // the arc from (10, 0) to (-10, 0) counter-clockwise reaches v = 10, not only the chord.
  Prism half;
  half.axis = Axis::kX;
  half.low = -1;
  half.high = 2;
  half.outline = {{10, 0}, {-10, 0}};
  half.bulge = {1, 0};
  EXPECT_TRUE(near(BodyBounds(Body{"h", 2, half}), {-1, -10, 0}, {2, 10, 10}));
  // Clockwise: the arc lies below the chord.
  half.bulge = {-1, 0};
  EXPECT_TRUE(near(BodyBounds(Body{"h", 2, half}), {-1, -10, -10}, {2, 10, 0}));
  // A quarter arc from (10, 0) to (0, 10) about the origin passes no extreme point besides its ends.
  Prism quarter;
  quarter.outline = {{0, 0}, {10, 0}, {0, 10}};
  quarter.bulge = {0, std::tan(M_PI / 8), 0};
  quarter.low = 0;
  quarter.high = 1;
  EXPECT_TRUE(near(BodyBounds(Body{"q", 2, quarter}), {0, 0, 0}, {10, 10, 1}));
  // A major arc (bulge 3, 286 degrees) from (0, 0) to (10, 0) bulging below.
  Prism major;
  major.outline = {{0, 0}, {10, 0}};
  major.bulge = {3, 3};  // two such arcs do not make a valid outline, but bounds only need the shape
  major.low = 0;
  major.high = 1;
  const Box mb = BodyBounds(Body{"m", 2, major});
  const double r = 10 * (1 + 9) / 12.0, off = 10 * (1 - 9) / 12.0;  // radius, centre offset left of the chord
  EXPECT_NEAR(mb.min.y(), off - r, 1e-12);  // the first arc's centre is at (5, off), off < 0
  EXPECT_NEAR(mb.min.x(), 5 - r, 1e-12);
  EXPECT_NEAR(mb.max.x(), 5 + r, 1e-12);
  // A surface: its vertex bounds.
  SurfaceSolid s;
  s.surface.vertices = {0, 0, 0, 10, -1, 0, 0, 10, 3, 0, 0, 10};
  s.surface.triangles = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
  EXPECT_TRUE(near(BodyBounds(Body{"s", 2, s}), {0, -1, 0}, {10, 10, 10}));
}

TEST(BodyFaceCoordinates, ExactFacesOfNonRectilinearBodies) {
  Prism p;
  p.axis = Axis::kZ;
  p.low = 1;
  p.high = 4;
  p.outline = {{0, 0}, {10, 0}, {10, 5}, {0, 10}};  // a slanted top edge
  Body body{"p", 2, p};
  EXPECT_EQ(BodyFaceCoordinates(body, 2), (std::vector<double>{1, 4}));
  EXPECT_EQ(BodyFaceCoordinates(body, 0), (std::vector<double>{0, 10}));  // x = 10 and x = 0 edges
  EXPECT_EQ(BodyFaceCoordinates(body, 1), (std::vector<double>{0}));      // y = 0 only
  Body cyl{"c", 2, Cylinder{{1, 2, 3}, {0, 0, -5}, 1}};
  EXPECT_EQ(BodyFaceCoordinates(cyl, 2), (std::vector<double>{3, -2}));
  EXPECT_TRUE(BodyFaceCoordinates(cyl, 0).empty());
  EXPECT_TRUE(BodyVertices(cyl).empty());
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
