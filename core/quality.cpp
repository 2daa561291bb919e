// Quality figures. Formulas: eps_t and eps_g from Nagakura et al. 2002 eqs. (1)-(3) (eq. 3
// with the ratio the right way up, see quality.h); scaled Jacobian as in Verdict
// (Stimpson et al., "The Verdict Geometric Quality Library", SAND2007-1751, hex scaled Jacobian).
#include "core/quality.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include <Eigen/Geometry>

#include "core/hex_numbering.h"

namespace hexmesh {
namespace {

std::array<Eigen::Vector3d, 8> Corners(const HexMesh& mesh, std::size_t h) {
  std::array<Eigen::Vector3d, 8> p;
  for (int c = 0; c < 8; ++c) p[c] = mesh.node(mesh.hexes[8 * h + c]);
  return p;
}

}  // namespace

double ScaledJacobian(const std::array<Eigen::Vector3d, 8>& p) {
  double worst = 1.0;
  for (int c = 0; c < 8; ++c) {
    const auto& f = hex::kCornerFrame[c];
    Eigen::Vector3d e[3];
    for (int k = 0; k < 3; ++k) {
      e[k] = p[f[k]] - p[c];
      const double len = e[k].norm();
      if (len == 0) return 0.0;  // a collapsed edge: degenerate element
      e[k] /= len;
    }
    worst = std::min(worst, e[0].dot(e[1].cross(e[2])));
  }
  return worst;
}

double HexVolume(const std::array<Eigen::Vector3d, 8>& p) {
  const double g = 0.5 / std::sqrt(3.0);
  const double pts[2] = {0.5 - g, 0.5 + g};
  double volume = 0;
  for (double w : pts)
    for (double v : pts)
      for (double u : pts) {
        // d/du, d/dv, d/dw of the trilinear map with corners in canonical order.
        Eigen::Vector3d du = Eigen::Vector3d::Zero(), dv = du, dw = du;
        for (int c = 0; c < 8; ++c) {
          const auto& r = hex::kCornerRef[c];
          const double fu = r[0] ? u : 1 - u, fv = r[1] ? v : 1 - v, fw = r[2] ? w : 1 - w;
          const double su = r[0] ? 1 : -1, sv = r[1] ? 1 : -1, sw = r[2] ? 1 : -1;
          du += su * fv * fw * p[c];
          dv += fu * sv * fw * p[c];
          dw += fu * fv * sw * p[c];
        }
        volume += du.dot(dv.cross(dw)) / 8.0;
      }
  return volume;
}

double GeometricIrregularity(const std::array<Eigen::Vector3d, 8>& p) {
  double sum = 0;
  for (const auto& f : hex::kFaceCorners) {
    double lo = std::numeric_limits<double>::infinity(), hi = 0;
    for (int q = 0; q < 4; ++q) {
      const double l = (p[f[q]] - p[f[(q + 1) % 4]]).norm();
      lo = std::min(lo, l);
      hi = std::max(hi, l);
    }
    sum += hi > 0 ? lo / hi : 0.0;
  }
  return 1.0 - sum / 6.0;
}

std::vector<double> ScaledJacobians(const HexMesh& mesh) {
  std::vector<double> out(mesh.hex_count());
  for (std::size_t h = 0; h < out.size(); ++h) out[h] = ScaledJacobian(Corners(mesh, h));
  return out;
}

QualityReport MeasureQuality(const HexMesh& mesh, const Eigen::Vector3d& domain_min,
                             const Eigen::Vector3d& domain_max) {
  QualityReport q;
  const std::size_t nn = mesh.node_count(), nh = mesh.hex_count();
  q.nodes = nn;
  q.hexes = nh;
  q.boundary_quads = mesh.quad_count();

  // Per hex: scaled Jacobian, g_i, volume per material.
  std::map<int, std::size_t> slot;
  for (const Region& r : mesh.regions) {
    slot[r.material] = q.materials.size();
    q.materials.push_back({r.material, r.name, 0, 0.0});
  }
  auto& sj = q.scaled_jacobian;
  sj.min = nh ? 1.0 : 0.0;
  double sj_sum = 0, g_sum = 0;
  for (std::size_t h = 0; h < nh; ++h) {
    const auto p = Corners(mesh, h);
    const double s = ScaledJacobian(p);
    sj.min = std::min(sj.min, s);
    sj_sum += s;
    const int bin = std::clamp(static_cast<int>(std::floor((s + 1.0) / 0.1)), 0, 19);
    ++sj.histogram[bin];
    sj.below_0 += s < 0;
    sj.below_0_2 += s < 0.2;
    sj.below_0_5 += s < 0.5;
    g_sum += GeometricIrregularity(p);
    auto it = slot.find(mesh.hex_material[h]);
    if (it == slot.end()) {
      it = slot.emplace(mesh.hex_material[h], q.materials.size()).first;
      q.materials.push_back({mesh.hex_material[h], "material " + std::to_string(mesh.hex_material[h]), 0, 0.0});
    }
    ++q.materials[it->second].hexes;
    q.materials[it->second].volume += HexVolume(p);
  }
  sj.mean = nh ? sj_sum / static_cast<double>(nh) : 0.0;
  q.eps_g = nh ? g_sum / static_cast<double>(nh) : 0.0;
  std::sort(q.materials.begin(), q.materials.end(),
            [](const MaterialStats& a, const MaterialStats& b) { return a.material < b.material; });

  // eps_t: node degrees in the edge graph, from a node -> hex incidence (CSR) so that each
  // node's neighbours are collected, sorted and counted without a global edge table.
  std::vector<std::uint32_t> offset(nn + 1, 0);
  for (std::uint32_t v : mesh.hexes) ++offset[v + 1];
  for (std::size_t n = 0; n < nn; ++n) offset[n + 1] += offset[n];
  std::vector<std::uint32_t> incident(mesh.hexes.size());
  {
    std::vector<std::uint32_t> fill(offset.begin(), offset.end() - 1);
    for (std::size_t h = 0; h < nh; ++h)
      for (int c = 0; c < 8; ++c) {
        const std::uint32_t v = mesh.hexes[8 * h + c];
        incident[fill[v]++] = static_cast<std::uint32_t>(8 * h + c);  // hex slot
      }
  }
  double dev_sum = 0;
  std::uint64_t inner = 0;
  std::vector<std::uint32_t> nbr;
  for (std::size_t n = 0; n < nn; ++n) {
    const Eigen::Vector3d x = mesh.node(n);
    bool on_box = false;
    for (int a = 0; a < 3; ++a) on_box = on_box || x[a] == domain_min[a] || x[a] == domain_max[a];
    if (on_box) continue;
    nbr.clear();
    for (std::uint32_t s = offset[n]; s < offset[n + 1]; ++s) {
      const std::uint32_t slot_id = incident[s];
      const std::size_t h = slot_id / 8;
      const int c = static_cast<int>(slot_id % 8);
      for (int k = 0; k < 3; ++k) nbr.push_back(mesh.hexes[8 * h + hex::kCornerFrame[c][k]]);
    }
    std::sort(nbr.begin(), nbr.end());
    const auto degree = std::unique(nbr.begin(), nbr.end()) - nbr.begin();
    dev_sum += std::abs(static_cast<double>(degree) - 6.0);
    ++inner;
  }
  q.inner_nodes = inner;
  q.eps_t = inner ? dev_sum / static_cast<double>(inner) : 0.0;
  return q;
}

}  // namespace hexmesh
