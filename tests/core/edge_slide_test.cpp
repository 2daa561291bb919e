// The sharp edges' slides (core/edge_slide.h): the closest point of a piece of a polyline and
// its tangent, computed here by hand for each row, and the on-edge test's tolerance.
#include "core/edge_slide.h"

#include <cmath>

#include <gtest/gtest.h>

namespace hexmesh {
namespace {

// An L-shaped piece of edge: (0,0,0) -> (2,0,0) -> (2,2,0), reach 1.
EdgeSlide LPiece() {
  EdgeSlide e;
  e.node = 7;
  e.anchor = {1, 0, 0};
  e.reach = 1.0;
  e.segments = {{0, 0, 0}, {2, 0, 0}, {2, 0, 0}, {2, 2, 0}};
  return e;
}

struct ClosestRow {
  const char* name;
  Eigen::Vector3d p;
  Eigen::Vector3d on;       // expected closest point
  Eigen::Vector3d tangent;  // expected tangent (the segment's direction)
};

TEST(EdgeSlide, ClosestPointAndTangent) {
  const EdgeSlide e = LPiece();
  const ClosestRow rows[] = {
      {"on the first segment", {0.5, 0, 0}, {0.5, 0, 0}, {1, 0, 0}},
      {"above the first segment", {1.25, 0.3, 0.4}, {1.25, 0, 0}, {1, 0, 0}},
      {"before its start: the end point", {-1, 1, 0}, {0, 0, 0}, {1, 0, 0}},
      {"beside the second segment", {2.5, 1.5, 0}, {2, 1.5, 0}, {0, 1, 0}},
      {"past the second's end", {2, 3, 1}, {2, 2, 0}, {0, 1, 0}},
  };
  for (const ClosestRow& r : rows) {
    Eigen::Vector3d on = Eigen::Vector3d::Zero(), t = Eigen::Vector3d::Zero();
    ASSERT_TRUE(ClosestOnEdge(e, r.p, &on, &t)) << r.name;
    EXPECT_LT((on - r.on).norm(), 1e-15) << r.name;
    EXPECT_LT((t - r.tangent).norm(), 1e-15) << r.name;
    EXPECT_NEAR(t.norm(), 1.0, 1e-15) << r.name;
  }
}

// Feature polylines are not oriented (each segment by its vertex order): the tangent is the
// segment's own, so it flips where a segment runs the other way.
TEST(EdgeSlide, TheTangentIsTheSegmentsOwnDirection) {
  EdgeSlide e = LPiece();
  e.segments = {{2, 0, 0}, {0, 0, 0}, {2, 2, 0}, {2, 0, 0}};  // both reversed
  Eigen::Vector3d on = Eigen::Vector3d::Zero(), t = Eigen::Vector3d::Zero();
  ASSERT_TRUE(ClosestOnEdge(e, {1, 0.5, 0}, &on, &t));
  EXPECT_LT((on - Eigen::Vector3d(1, 0, 0)).norm(), 1e-15);
  EXPECT_LT((t - Eigen::Vector3d(-1, 0, 0)).norm(), 1e-15);
  ASSERT_TRUE(ClosestOnEdge(e, {3, 1, 0}, &on, &t));
  EXPECT_LT((on - Eigen::Vector3d(2, 1, 0)).norm(), 1e-15);
  EXPECT_LT((t - Eigen::Vector3d(0, -1, 0)).norm(), 1e-15);
}

TEST(EdgeSlide, OnTheEdgeWithinAFractionOfTheReach) {
  EdgeSlide e = LPiece();
  EXPECT_TRUE(OnEdge(e, {1.5, 0, 0}));
  EXPECT_TRUE(OnEdge(e, {1.5, 0.5e-9, 0}));   // within 1e-9 of the reach 1
  EXPECT_FALSE(OnEdge(e, {1.5, 2e-9, 0}));
  e.reach = 10.0;  // the tolerance scales with it
  EXPECT_TRUE(OnEdge(e, {1.5, 2e-9, 0}));
  EdgeSlide none;
  Eigen::Vector3d on = Eigen::Vector3d::Zero(), t = Eigen::Vector3d::Zero();
  EXPECT_FALSE(ClosestOnEdge(none, {0, 0, 0}, &on, &t));
  EXPECT_FALSE(OnEdge(none, {0, 0, 0}));
  EdgeSlide degenerate;  // a segment of length 0 is no edge
  degenerate.reach = 1;
  degenerate.segments = {{1, 1, 1}, {1, 1, 1}};
  EXPECT_FALSE(ClosestOnEdge(degenerate, {1, 1, 1}, &on, &t));
}

TEST(EdgeSlide, FoundByNode) {
  std::vector<EdgeSlide> slides(3);
  slides[0].node = 2;
  slides[1].node = 5;
  slides[2].node = 9;
  for (std::uint32_t v : {2u, 5u, 9u}) {
    const EdgeSlide* e = FindEdgeSlide(slides, v);
    ASSERT_NE(e, nullptr) << v;
    EXPECT_EQ(e->node, v);
  }
  for (std::uint32_t v : {0u, 3u, 10u}) EXPECT_EQ(FindEdgeSlide(slides, v), nullptr) << v;
  EXPECT_EQ(FindEdgeSlide({}, 1), nullptr);
}

}  // namespace
}  // namespace hexmesh
