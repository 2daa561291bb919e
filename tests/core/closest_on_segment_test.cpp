// The closest point of a segment (core/closest_on_segment.h), each row's answer worked out by
// hand: the foot of the perpendicular inside the segment, and the end points themselves (bit
// for bit) past either end.
#include "core/closest_on_segment.h"

#include <cmath>
#include <limits>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

namespace hexmesh {
namespace {

struct SegmentRow {
  const char* name;
  Eigen::Vector3d p, a, b;
  Eigen::Vector3d expected;
  bool exact;  // the answer must equal `expected` bit for bit (an end point)
};

TEST(ClosestOnSegment, FootOfThePerpendicularOrTheNearerEnd) {
  const Eigen::Vector3d a(0.1, 0.2, 0.3), b(1.7, -0.9, 2.3);
  const SegmentRow rows[] = {
      {"the foot along x", {0.5, 3, -2}, {0, 0, 0}, {2, 0, 0}, {0.5, 0, 0}, false},
      {"the foot of a diagonal", {2, 0, 0}, {0, 0, 0}, {2, 2, 0}, {1, 1, 0}, false},
      {"the foot in 3D", {1, 1, 1}, {0, 0, 0}, {3, 0, 3}, {1, 0, 1}, false},
      {"before the start", {-4, 1, 0}, a, b, a, true},
      {"past the end: b itself", b + (b - a) * 0.3 + Eigen::Vector3d(0.01, 0.02, 0), a, b, b, true},
      {"exactly at the end", b, a, b, b, true},
      {"a segment of no length", {5, 5, 5}, a, a, a, true},
  };
  for (const SegmentRow& r : rows) {
    SCOPED_TRACE(r.name);
    const Eigen::Vector3d q = ClosestOnSegment(r.p, r.a, r.b);
    if (r.exact) {
      EXPECT_EQ(q.x(), r.expected.x());
      EXPECT_EQ(q.y(), r.expected.y());
      EXPECT_EQ(q.z(), r.expected.z());
    } else {
      EXPECT_LT((q - r.expected).norm(), 1e-14);
    }
    // The answer is on the segment and no farther from p than either end (the closest point
    // of a segment is its foot when that is inside, else the nearer end).
    EXPECT_LE((q - r.p).norm(), (r.a - r.p).norm() + 1e-14);
    EXPECT_LE((q - r.p).norm(), (r.b - r.p).norm() + 1e-14);
  }
}

TEST(ClosestOnSegment, TheResidualIsPerpendicularInside) {
  const Eigen::Vector3d a(-1, 2, 0.5), b(3, -1, 4), p(1, 3, 3);  // t = 13.75 / 37.25
  const Eigen::Vector3d q = ClosestOnSegment(p, a, b);
  EXPECT_NEAR((p - q).dot(b - a), 0.0, 1e-12);
  // Collinear with a and b, between them.
  EXPECT_LT((q - a).cross(b - a).norm(), 1e-12);
  EXPECT_GT((q - a).dot(b - a), 0.0);
  EXPECT_LT((q - a).norm(), (b - a).norm());
}

TEST(ClosestOnSegment, NotFiniteGivesTheStart) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const Eigen::Vector3d a(1, 2, 3);
  const Eigen::Vector3d q = ClosestOnSegment({0, 0, 0}, a, {nan, 0, 0});
  EXPECT_EQ(q, a);
}

}  // namespace
}  // namespace hexmesh
