#include "mesh_checks.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "core/hex_numbering.h"
#include "core/quality.h"

namespace hexmesh::testing {

namespace {
std::array<Eigen::Vector3d, 8> Corners(const HexMesh& mesh, std::size_t h) {
  std::array<Eigen::Vector3d, 8> p;
  for (int c = 0; c < 8; ++c) p[c] = mesh.node(mesh.hexes[8 * h + c]);
  return p;
}

// Point-in-box/prism written independently of core/body_geometry.
bool Inside(const Body& b, const Eigen::Vector3d& p) {
  if (const Box* box = std::get_if<Box>(&b.shape))
    return (p.array() > box->min.array()).all() && (p.array() < box->max.array()).all();
  const Prism& pr = std::get<Prism>(b.shape);
  const int a = static_cast<int>(pr.axis);
  if (!(p[a] > pr.low && p[a] < pr.high)) return false;
  const double u = p[(a + 1) % 3], v = p[(a + 2) % 3];
  int crossings = 0;
  for (std::size_t i = 0; i < pr.outline.size(); ++i) {
    const auto& s = pr.outline[i];
    const auto& t = pr.outline[(i + 1) % pr.outline.size()];
    if (s.x() == t.x() && ((s.y() <= v && v < t.y()) || (t.y() <= v && v < s.y())) && s.x() > u) ++crossings;
  }
  return crossings % 2 == 1;
}
}  // namespace

std::string CheckConformity(const HexMesh& mesh, const Box& domain) {
  std::map<std::array<std::uint32_t, 4>, int> uses;
  for (std::size_t h = 0; h < mesh.hex_count(); ++h)
    for (const auto& f : hex::kFaceCorners) {
      std::array<std::uint32_t, 4> k;
      for (int q = 0; q < 4; ++q) k[q] = mesh.hexes[8 * h + f[q]];
      std::sort(k.begin(), k.end());
      ++uses[k];
    }
  for (const auto& [k, n] : uses) {
    if (n > 2) return "a face is used by " + std::to_string(n) + " hexes";
    if (n == 1) {
      bool on_box = false;
      for (int a = 0; a < 3 && !on_box; ++a)
        for (double side : {domain.min[a], domain.max[a]}) {
          bool all = true;
          for (std::uint32_t v : k) all = all && mesh.node(v)[a] == side;
          on_box = on_box || all;
        }
      if (!on_box) {
        const Eigen::Vector3d p = mesh.node(k[0]);
        return "a face used once lies inside the domain (a node at " + std::to_string(p.x()) + ", " +
               std::to_string(p.y()) + ", " + std::to_string(p.z()) + ")";
      }
    }
  }
  return "";
}

std::map<int, double> ExactMaterialVolumes(const Model& model) {
  std::array<std::vector<double>, 3> c;
  for (int a = 0; a < 3; ++a) {
    c[a] = {model.domain.box.min[a], model.domain.box.max[a]};
    for (const Body& b : model.bodies) {
      if (const Box* box = std::get_if<Box>(&b.shape)) {
        c[a].push_back(box->min[a]);
        c[a].push_back(box->max[a]);
      } else {
        const Prism& p = std::get<Prism>(b.shape);
        const int ax = static_cast<int>(p.axis);
        if (a == ax) {
          c[a].push_back(p.low);
          c[a].push_back(p.high);
        }
        for (const auto& q : p.outline) {
          if (a == (ax + 1) % 3) c[a].push_back(q.x());
          if (a == (ax + 2) % 3) c[a].push_back(q.y());
        }
      }
    }
    for (double& v : c[a]) v = std::clamp(v, model.domain.box.min[a], model.domain.box.max[a]);
    std::sort(c[a].begin(), c[a].end());
    c[a].erase(std::unique(c[a].begin(), c[a].end()), c[a].end());
  }
  std::map<int, double> vol;
  for (std::size_t k = 0; k + 1 < c[2].size(); ++k)
    for (std::size_t j = 0; j + 1 < c[1].size(); ++j)
      for (std::size_t i = 0; i + 1 < c[0].size(); ++i) {
        const Eigen::Vector3d m(0.5 * (c[0][i] + c[0][i + 1]), 0.5 * (c[1][j] + c[1][j + 1]), 0.5 * (c[2][k] + c[2][k + 1]));
        int mat = model.domain.material;
        for (const Body& b : model.bodies)
          if (Inside(b, m)) mat = b.material;
        vol[mat] += (c[0][i + 1] - c[0][i]) * (c[1][j + 1] - c[1][j]) * (c[2][k + 1] - c[2][k]);
      }
  return vol;
}

std::map<int, double> MeshMaterialVolumes(const HexMesh& mesh) {
  std::map<int, double> vol;
  for (std::size_t h = 0; h < mesh.hex_count(); ++h) vol[mesh.hex_material[h]] += HexVolume(Corners(mesh, h));
  return vol;
}

double LongestEdge(const HexMesh& mesh, std::size_t h) {
  const auto p = Corners(mesh, h);
  double longest = 0;
  for (const auto& e : hex::kEdgeCorners) longest = std::max(longest, (p[e[0]] - p[e[1]]).norm());
  return longest;
}

std::string CheckBubbles(const HexMesh& mesh, const std::vector<Bubble>& bubbles) {
  for (std::size_t h = 0; h < mesh.hex_count(); ++h) {
    const auto p = Corners(mesh, h);
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (const auto& x : p) centroid += x / 8;
    for (std::size_t b = 0; b < bubbles.size(); ++b)
      if ((centroid - bubbles[b].center).norm() <= bubbles[b].radius && LongestEdge(mesh, h) > bubbles[b].size * (1 + 1e-9))
        return "hex " + std::to_string(h) + " in bubble " + std::to_string(b) + " has an edge of " +
               std::to_string(LongestEdge(mesh, h)) + " > " + std::to_string(bubbles[b].size);
  }
  return "";
}

double DistanceFromRims(const Cylinder& c, const Eigen::Vector3d& p) {
  const Eigen::Vector3d u = c.axis.normalized();
  double off = std::numeric_limits<double>::infinity();
  for (const double t_rim : {0.0, c.axis.norm()}) {
    const Eigen::Vector3d d = p - c.base - t_rim * u;
    const double t = d.dot(u);
    off = std::min(off, std::hypot(t, (d - t * u).norm() - c.radius));
  }
  return off;
}

Model ECoreModel(bool vertex_bubbles) {
  Model m;
  m.name = "e-core over a plate";
  m.domain.box = {{-120, -120, -80}, {120, 120, 120}};
  m.domain.material = 1;
  m.domain.name = "air";
  Prism coil;
  coil.axis = Axis::kZ;
  coil.low = 20;
  coil.high = 65;
  coil.outline = {{-25, -36}, {25, -36}, {25, 36}, {-25, 36}};
  m.bodies = {{"ferrite", 2, Box{{-40, -30, 20}, {40, 30, 80}}},
              {"coil", 3, coil},
              {"ferrite", 2, Box{{-10, -30, 20}, {10, 30, 80}}}};
  m.density.base_size = 12;
  m.density.bubbles = {{{0, 0, 10}, 30, 2}};
  if (vertex_bubbles) m.density.vertex_bubbles = {6, 1};
  return m;
}

Model AirBoxWithBubble(double half, double base_size, double bubble_radius, double bubble_size) {
  Model m;
  m.domain.box = {Eigen::Vector3d::Constant(-half), Eigen::Vector3d::Constant(half)};
  m.domain.material = 1;
  m.domain.name = "air";
  m.density.base_size = base_size;
  m.density.bubbles.push_back({{0, 0, 0}, bubble_radius, bubble_size});
  return m;
}

}  // namespace hexmesh::testing
