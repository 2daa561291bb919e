// ExactMaterialVolumes: visible body volumes from nesting relations (see exact_volumes.h).
#include "core/exact_volumes.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>

#include "core/body_geometry.h"
#include "core/triangulate_polygon.h"

namespace hexmesh {
namespace {

enum class Relation { kDisjoint, kFirstInSecond, kSecondInFirst, kUnknown };

Box SolidOrBodyBounds(const Body& body, const PreparedSolid* solid) {
  return solid != nullptr ? solid->index->bounds() : BodyBounds(body);
}

double Diagonal(const Box& b) { return (b.max - b.min).norm(); }

// p in the closed body: its inside test at p or at one of 8 points 1e-9 diagonals around it.
bool ClosedContains(const Body& body, const PreparedSolid* solid, const Eigen::Vector3d& p) {
  const Box bounds = SolidOrBodyBounds(body, solid);
  const double tol = 1e-9 * Diagonal(bounds);
  if (solid != nullptr) {
    if (solid->index->Contains(p)) return true;
    return solid->index->Closest(p).distance <= tol;
  }
  if (std::holds_alternative<Box>(body.shape)) {
    for (int a = 0; a < 3; ++a)
      if (p[a] < bounds.min[a] || p[a] > bounds.max[a]) return false;
    return true;
  }
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d q = p + tol * Eigen::Vector3d(c & 1 ? 1 : -1, c & 2 ? 1 : -1, c & 4 ? 1 : -1);
    if (BodyContains(body, q)) return true;
  }
  return false;
}

std::vector<Eigen::Vector3d> Vertices(const Body& body, const PreparedSolid* solid) {
  if (solid == nullptr) return BodyVertices(body);
  const TriangleSurface& s = solid->index->surface();
  std::vector<Eigen::Vector3d> out;
  out.reserve(s.vertex_count());
  for (std::size_t v = 0; v < s.vertex_count(); ++v) out.push_back(s.vertex(v));
  return out;
}

// Whether the body is convex, so that its containing all vertices of another body means
// containing that body: boxes, cylinders, and prisms whose outline turns one way with every
// arc bulging outwards. (Surfaces are not checked: nesting in one is left unknown.)
bool IsConvex(const Body& body) {
  if (std::holds_alternative<Box>(body.shape) || std::holds_alternative<Cylinder>(body.shape)) return true;
  const Prism* p = std::get_if<Prism>(&body.shape);
  if (p == nullptr) return false;
  const std::size_t n = p->outline.size();
  if (n < 3) return n == 2;  // two points joined by arcs: a circle or a lens, convex
  const double sign = PolygonSignedArea(p->outline) >= 0 ? 1.0 : -1.0;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d e1 = p->outline[(i + 1) % n] - p->outline[i];
    const Eigen::Vector2d e2 = p->outline[(i + 2) % n] - p->outline[(i + 1) % n];
    if (sign * (e1.x() * e2.y() - e1.y() * e2.x()) < 0) return false;
    if (!p->bulge.empty() && sign * p->bulge[i] < 0) return false;
  }
  return true;
}

bool AllInside(const Body& outer, const PreparedSolid* outer_solid, const Body& inner, const PreparedSolid* inner_solid) {
  if (!IsConvex(outer)) return false;
  for (const Eigen::Vector3d& v : Vertices(inner, inner_solid))
    if (!ClosedContains(outer, outer_solid, v)) return false;
  return true;
}

double RectVolume(const Body& body) {
  std::array<std::vector<double>, 3> planes;
  for (int a = 0; a < 3; ++a) {
    planes[a] = BodyFaceCoordinates(body, a);
    std::sort(planes[a].begin(), planes[a].end());
  }
  return BodyVolumeOnPlanes(body, planes);
}

Relation Relate(const Body& a, const PreparedSolid* sa, const Body& b, const PreparedSolid* sb) {
  const Box ba = SolidOrBodyBounds(a, sa), bb = SolidOrBodyBounds(b, sb);
  for (int k = 0; k < 3; ++k)
    if (ba.max[k] <= bb.min[k] || bb.max[k] <= ba.min[k]) return Relation::kDisjoint;
  if (sa == nullptr && sb == nullptr) {
    // Exact: the volume of a ∩ b on the union of their face planes.
    std::array<std::vector<double>, 3> planes;
    for (int k = 0; k < 3; ++k) {
      planes[k] = BodyFaceCoordinates(a, k);
      for (double v : BodyFaceCoordinates(b, k)) planes[k].push_back(v);
      std::sort(planes[k].begin(), planes[k].end());
      planes[k].erase(std::unique(planes[k].begin(), planes[k].end()), planes[k].end());
    }
    double both = 0.0;
    for (std::size_t z = 0; z + 1 < planes[2].size(); ++z)
      for (std::size_t y = 0; y + 1 < planes[1].size(); ++y)
        for (std::size_t x = 0; x + 1 < planes[0].size(); ++x) {
          const Eigen::Vector3d c(0.5 * (planes[0][x] + planes[0][x + 1]), 0.5 * (planes[1][y] + planes[1][y + 1]),
                                  0.5 * (planes[2][z] + planes[2][z + 1]));
          if (BodyContains(a, c) && BodyContains(b, c))
            both += (planes[0][x + 1] - planes[0][x]) * (planes[1][y + 1] - planes[1][y]) *
                    (planes[2][z + 1] - planes[2][z]);
        }
    const double va = RectVolume(a), vb = RectVolume(b);
    const double tol = 1e-12 * std::max(va, vb);
    if (both <= tol) return Relation::kDisjoint;
    if (std::abs(both - va) <= tol) return Relation::kFirstInSecond;
    if (std::abs(both - vb) <= tol) return Relation::kSecondInFirst;
    return Relation::kUnknown;
  }
  if (AllInside(a, sa, b, sb)) return Relation::kSecondInFirst;
  if (AllInside(b, sb, a, sa)) return Relation::kFirstInSecond;
  return Relation::kUnknown;
}

}  // namespace

double BodyExactVolume(const Body& body, const PreparedSolid* solid) {
  if (solid != nullptr) return solid->exact_volume;
  return RectVolume(body);
}

std::vector<ExactVolume> ExactMaterialVolumes(const Model& model, const PreparedSolids& solids) {
  const std::size_t n = model.bodies.size();
  auto solid = [&](std::size_t i) { return i < solids.by_body.size() ? solids.by_body[i].get() : nullptr; };
  // A body that reaches out of the domain is meshed clipped to it; its clipped volume is not
  // derived here, so its material and the domain's are unknown.
  std::vector<char> sticks_out(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const Box b = SolidOrBodyBounds(model.bodies[i], solid(i));
    for (int a = 0; a < 3; ++a)
      if (b.min[a] < model.domain.box.min[a] || b.max[a] > model.domain.box.max[a]) sticks_out[i] = 1;
  }
  // inside[i][j]: body j lies inside body i.
  std::vector<std::vector<Relation>> rel(n, std::vector<Relation>(n, Relation::kDisjoint));
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j) {
      rel[i][j] = Relate(model.bodies[i], solid(i), model.bodies[j], solid(j));
      rel[j][i] = rel[i][j] == Relation::kFirstInSecond   ? Relation::kSecondInFirst
                  : rel[i][j] == Relation::kSecondInFirst ? Relation::kFirstInSecond
                                                          : rel[i][j];
    }
  auto inside = [&](std::size_t inner, std::size_t outer) { return rel[outer][inner] == Relation::kSecondInFirst; };
  std::map<int, ExactVolume> out;
  out[model.domain.material] = {model.domain.material, 0.0, true};
  for (const Body& b : model.bodies) out.emplace(b.material, ExactVolume{b.material, 0.0, true});
  // Subtracts the maximal members of `set` (those not inside another member); they must be
  // pairwise disjoint, else the result is unknown.
  auto subtract_maximal = [&](const std::vector<std::size_t>& set, double& volume) {
    std::vector<std::size_t> maximal;
    for (std::size_t j : set) {
      bool covered = false;
      for (std::size_t k : set)
        if (k != j && inside(j, k) && !(inside(k, j) && k > j)) covered = true;
      if (!covered) maximal.push_back(j);
    }
    for (std::size_t x = 0; x < maximal.size(); ++x)
      for (std::size_t y = x + 1; y < maximal.size(); ++y)
        if (rel[maximal[x]][maximal[y]] != Relation::kDisjoint) return false;
    for (std::size_t j : maximal) volume -= BodyExactVolume(model.bodies[j], solid(j));
    return true;
  };
  for (std::size_t i = 0; i < n; ++i) {
    const Body& body = model.bodies[i];
    ExactVolume& ev = out[body.material];
    double visible = BodyExactVolume(body, solid(i));
    std::vector<std::size_t> later_inside;
    bool hidden = false, known = true;
    for (std::size_t j = i + 1; j < n; ++j) {
      switch (rel[i][j]) {
        case Relation::kDisjoint: break;
        case Relation::kSecondInFirst: later_inside.push_back(j); break;
        case Relation::kFirstInSecond: hidden = true; break;
        case Relation::kUnknown: known = false; break;
      }
    }
    if (hidden) continue;  // a later body covers it whole
    if (sticks_out[i]) known = false;
    if (!known || !subtract_maximal(later_inside, visible)) {
      ev.known = false;
      continue;
    }
    ev.volume += visible;
  }
  {
    const Box& d = model.domain.box;
    double visible = (d.max - d.min).prod();
    std::vector<std::size_t> all(n);
    for (std::size_t i = 0; i < n; ++i) all[i] = i;
    ExactVolume& ev = out[model.domain.material];
    bool clipped = false;
    for (char c : sticks_out) clipped = clipped || c;
    if (clipped || !subtract_maximal(all, visible)) ev.known = false;
    else ev.volume += visible;
  }
  std::vector<ExactVolume> result;
  for (auto& [m, v] : out) {
    if (!v.known) v.volume = 0.0;
    result.push_back(v);
  }
  return result;
}

}  // namespace hexmesh
