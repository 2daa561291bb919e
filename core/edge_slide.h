// A node on a sharp edge of a fitted solid that the improvement stage may slide along the edge
// (one degree of freedom), like the curved surfaces' nodes slide on their surfaces (SurfaceSlides).
//
// Why: held where the fit put them, the rim nodes of an obliquely met edge pin the hexes around
// them: some stay below the bar with the nodes on the edge, so the fit lets those nodes go
// (FeatureNodes::kReleaseWherePoor) and the edge is rounded there. The fit's own untangling
// already moves them along their edges (Fitter::UntangleRounds); the max-min ascent then can too.
//
// The edge is carried as its own segments near the node (the piece of the solid's tessellated
// feature polyline through the node's place, up to the edge's corners), so a step needs no
// search of the whole surface and the slide cannot run onto another edge or round a corner:
// a place farther than `reach` from `anchor` is refused, and the piece within kEdgeWindow local
// sizes of the anchor is kept. A step starts on the edge within reach of the anchor and moves
// at most 0.2 of the node's shortest hex edge (ImproveQuality's line search), so the piece holds
// the closest point of the edge to it (within 2 * reach + that step of the anchor).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "core/closest_on_segment.h"

namespace hexmesh {

inline constexpr double kEdgeWindow = 2.5;

struct EdgeSlide {
  std::uint32_t node = 0;
  Eigen::Vector3d anchor = Eigen::Vector3d::Zero();  // its place on the edge when the fit ended (length units)
  // How far from anchor it may go (length units): the fit's local size there, or half the way
  // to the nearest corner of the piece when that is less.
  double reach = 0.0;
  // The piece of the edge near the anchor (within kEdgeWindow local sizes): ends 2k and 2k + 1.
  std::vector<Eigen::Vector3d> segments;
};

// The point of the slide's segments closest to p, and the unit tangent of that segment (its
// sign is the segment's). False when the slide has no segment. Where the closest point is a
// vertex two segments share, both give it exactly (ClosestOnSegment), and the tangent is the
// first stored segment's.
inline bool ClosestOnEdge(const EdgeSlide& e, const Eigen::Vector3d& p, Eigen::Vector3d* on, Eigen::Vector3d* tangent) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k + 1 < e.segments.size(); k += 2) {
    const Eigen::Vector3d& a = e.segments[k];
    const Eigen::Vector3d d = e.segments[k + 1] - a;
    const double dd = d.squaredNorm();
    if (!(dd > 0)) continue;
    const Eigen::Vector3d x = ClosestOnSegment(p, a, e.segments[k + 1]);
    const double dist = (x - p).squaredNorm();
    if (dist < best) {
      best = dist;
      *on = x;
      *tangent = d / std::sqrt(dd);
    }
  }
  return best < std::numeric_limits<double>::infinity();
}

// The slide of `node` in `slides` (sorted by node), or null.
inline const EdgeSlide* FindEdgeSlide(const std::vector<EdgeSlide>& slides, std::uint32_t node) {
  const auto it = std::lower_bound(slides.begin(), slides.end(), node,
                                   [](const EdgeSlide& e, std::uint32_t v) { return e.node < v; });
  return it != slides.end() && it->node == node ? &*it : nullptr;
}

// Whether p is on the slide's edge: within kOnEdgeTolerance of its reach from the closest point.
inline constexpr double kOnEdgeTolerance = 1e-9;
inline bool OnEdge(const EdgeSlide& e, const Eigen::Vector3d& p) {
  Eigen::Vector3d on = Eigen::Vector3d::Zero(), t = Eigen::Vector3d::Zero();
  return ClosestOnEdge(e, p, &on, &t) && (on - p).norm() <= kOnEdgeTolerance * e.reach;
}

}  // namespace hexmesh
