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
#include "core/parallel.h"
#include "core/scaled_jacobian_parts.h"

namespace hexmesh {
namespace {

std::array<Eigen::Vector3d, 8> Corners(const HexMesh& mesh, std::size_t h) {
  std::array<Eigen::Vector3d, 8> p;
  for (int c = 0; c < 8; ++c) p[c] = mesh.node(mesh.hexes[8 * h + c]);
  return p;
}

}  // namespace

double ScaledJacobian(const std::array<Eigen::Vector3d, 8>& p) {
  // The 12 edges' unit vectors once, then each corner from them (scaled_jacobian_parts.h).
  Eigen::Vector3d unit[hex::kEdges];
  double length[hex::kEdges];
  for (int i = 0; i < hex::kEdges; ++i)
    if (!sj_parts::EdgeUnit(p, i, &unit[i], &length[i])) return 0.0;  // a collapsed edge: degenerate element
  double worst = 1.0;
  for (int c = 0; c < 8; ++c) worst = std::min(worst, sj_parts::CornerJacobian(p, unit, length, c));
  return worst;
}

bool IsAxisAlignedBox(const std::array<Eigen::Vector3d, 8>& p) {
  return p[1] == Eigen::Vector3d(p[6].x(), p[0].y(), p[0].z()) && p[2] == Eigen::Vector3d(p[6].x(), p[6].y(), p[0].z()) &&
         p[3] == Eigen::Vector3d(p[0].x(), p[6].y(), p[0].z()) && p[4] == Eigen::Vector3d(p[0].x(), p[0].y(), p[6].z()) &&
         p[5] == Eigen::Vector3d(p[6].x(), p[0].y(), p[6].z()) && p[7] == Eigen::Vector3d(p[0].x(), p[6].y(), p[6].z()) &&
         ((p[6] - p[0]).array() > 0).all();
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
                             const Eigen::Vector3d& domain_max, const RunContext* ctx) {
  auto cancelled = [ctx](std::size_t i) { return (i & 0xffff) == 0 && ctx != nullptr && ctx->cancelled(); };
  QualityReport q;
  const std::size_t nn = mesh.node_count(), nh = mesh.hex_count();
  q.nodes = nn;
  q.hexes = nh;
  q.boundary_quads = mesh.quad_count();

  // Per hex: scaled Jacobian, g_i, volume per material. Axis-aligned boxes (plain cells and
  // full splits, most of a tree mesh) take a closed form: SJ 1, volume dx dy dz.
  std::map<int, std::size_t> slot;
  for (const Region& r : mesh.regions) {
    slot[r.material] = q.materials.size();
    q.materials.push_back({r.material, r.name, 0, 0.0});
  }
  for (int m : mesh.hex_material)
    if (slot.emplace(m, q.materials.size()).second) q.materials.push_back({m, "material " + std::to_string(m), 0, 0.0});
  std::vector<std::uint32_t> slot_of(mesh.hex_material.size());
  for (std::size_t h = 0; h < nh; ++h) slot_of[h] = static_cast<std::uint32_t>(slot[mesh.hex_material[h]]);
  struct Partial {
    double sj_min = 1.0, sj_sum = 0.0, g_sum = 0.0;
    std::array<std::uint64_t, 20> histogram{};
    std::uint64_t below_0 = 0, below_0_2 = 0, below_0_5 = 0;
    std::vector<std::uint64_t> hexes;
    std::vector<double> volume;
  };
  std::vector<Partial> parts(4);
  for (auto& p : parts) {
    p.hexes.assign(q.materials.size(), 0);
    p.volume.assign(q.materials.size(), 0.0);
  }
  const int chunks = detail::ParallelChunks(nh, [&](int chunk, std::size_t begin, std::size_t end) {
    Partial& part = parts[chunk];
    for (std::size_t h = begin; h < end; ++h) {
      if (cancelled(h - begin)) return;
      const auto p = Corners(mesh, h);
      double s, g, v;
      const Eigen::Vector3d d = p[6] - p[0];
      if (IsAxisAlignedBox(p)) {
        auto ratio = [](double a, double b) { return std::min(a, b) / std::max(a, b); };
        s = 1.0;
        v = d.x() * d.y() * d.z();
        g = 1.0 - (2 * ratio(d.x(), d.y()) + 2 * ratio(d.x(), d.z()) + 2 * ratio(d.y(), d.z())) / 6.0;
      } else {
        s = ScaledJacobian(p);
        v = HexVolume(p);
        g = GeometricIrregularity(p);
      }
      part.sj_min = std::min(part.sj_min, s);
      part.sj_sum += s;
      ++part.histogram[std::clamp(static_cast<int>(std::floor((s + 1.0) / 0.1)), 0, 19)];
      part.below_0 += s < 0;
      part.below_0_2 += s < 0.2;
      part.below_0_5 += s < 0.5;
      part.g_sum += g;
      ++part.hexes[slot_of[h]];
      part.volume[slot_of[h]] += v;
    }
  });
  auto& sj = q.scaled_jacobian;
  sj.min = nh ? 1.0 : 0.0;
  double sj_sum = 0, g_sum = 0;
  for (int c = 0; c < chunks; ++c) {
    const Partial& part = parts[c];
    sj.min = std::min(sj.min, part.sj_min);
    sj_sum += part.sj_sum;
    g_sum += part.g_sum;
    for (int b = 0; b < 20; ++b) sj.histogram[b] += part.histogram[b];
    sj.below_0 += part.below_0;
    sj.below_0_2 += part.below_0_2;
    sj.below_0_5 += part.below_0_5;
    for (std::size_t m = 0; m < q.materials.size(); ++m) {
      q.materials[m].hexes += part.hexes[m];
      q.materials[m].volume += part.volume[m];
    }
  }
  q.materials.erase(std::remove_if(q.materials.begin(), q.materials.end(), [](const MaterialStats& m) { return m.hexes == 0; }),
                    q.materials.end());
  sj.mean = nh ? sj_sum / static_cast<double>(nh) : 0.0;
  q.eps_g = nh ? g_sum / static_cast<double>(nh) : 0.0;
  std::sort(q.materials.begin(), q.materials.end(),
            [](const MaterialStats& a, const MaterialStats& b) { return a.material < b.material; });

  // eps_t: node degrees in the edge graph, from a node -> hex-corner incidence (CSR) so that
  // each node's neighbours are collected, sorted and counted without a global edge table.
  // The nodes are taken in a few bands, each with its own small CSR, to bound the memory.
  // The corner counts of all nodes are taken once (one pass); each band then fills only its
  // own incidence in one more pass.
  // The same pass notes which corner slots touch each band: nodes are numbered as the cells
  // are built, so a band's hexes lie mostly in one stretch of the hex array, and each band
  // scans only its stretch.
  constexpr std::size_t kBands = 8;
  std::vector<std::uint32_t> corner_count(nn + 1, 0);
  std::array<std::size_t, kBands> slot_begin, slot_end{};
  slot_begin.fill(mesh.hexes.size());
  std::array<std::size_t, kBands + 1> band_start{};
  for (std::size_t band = 0; band <= kBands; ++band) band_start[band] = nn * band / kBands;
  auto band_of = [&](std::uint32_t v) {
    std::size_t band = static_cast<std::size_t>(std::uint64_t{v} * kBands / (nn ? nn : 1));
    while (band + 1 < kBands && v >= band_start[band + 1]) ++band;
    while (band > 0 && v < band_start[band]) --band;
    return band;
  };
  for (std::size_t slot = 0; slot < mesh.hexes.size(); ++slot) {
    const std::uint32_t v = mesh.hexes[slot];
    ++corner_count[v + 1];
    const std::size_t band = band_of(v);
    slot_begin[band] = std::min(slot_begin[band], slot);
    slot_end[band] = slot + 1;
  }
  std::array<double, kBands> dev_part{};
  std::array<std::uint64_t, kBands> inner_part{};
  detail::ParallelTasks(kBands, nn >= 65536 ? 4 : 1, [&](std::size_t band) {
    const std::size_t n0 = band_start[band], n1 = band_start[band + 1];
    std::vector<std::uint32_t> offset(corner_count.begin() + static_cast<std::ptrdiff_t>(n0),
                                      corner_count.begin() + static_cast<std::ptrdiff_t>(n1 + 1));
    offset[0] = 0;
    for (std::size_t n = 0; n + 1 < offset.size(); ++n) offset[n + 1] += offset[n];
    std::vector<std::uint32_t> incident(offset.back());
    std::vector<std::uint32_t> fill(offset.begin(), offset.end() - 1);
    for (std::size_t slot = slot_begin[band]; slot < slot_end[band]; ++slot) {
      const std::uint32_t v = mesh.hexes[slot];
      if (v >= n0 && v < n1) incident[fill[v - n0]++] = static_cast<std::uint32_t>(slot);  // 8 h + corner
    }
    std::vector<std::uint32_t> nbr;
    for (std::size_t n = n0; n < n1; ++n) {
      if (cancelled(n - n0)) return;
      const Eigen::Vector3d x = mesh.node(n);
      bool on_box = false;
      for (int a = 0; a < 3; ++a) on_box = on_box || x[a] == domain_min[a] || x[a] == domain_max[a];
      if (on_box) continue;
      nbr.clear();
      for (std::uint32_t s = offset[n - n0]; s < offset[n - n0 + 1]; ++s) {
        const std::size_t h = incident[s] / 8;
        const int c = static_cast<int>(incident[s] % 8);
        for (int k = 0; k < 3; ++k) nbr.push_back(mesh.hexes[8 * h + hex::kCornerFrame[c][k]]);
      }
      std::sort(nbr.begin(), nbr.end());
      const auto degree = std::unique(nbr.begin(), nbr.end()) - nbr.begin();
      dev_part[band] += std::abs(static_cast<double>(degree) - 6.0);
      ++inner_part[band];
    }
  });
  double dev_sum = 0;
  std::uint64_t inner = 0;
  for (std::size_t band = 0; band < kBands; ++band) {
    dev_sum += dev_part[band];
    inner += inner_part[band];
  }
  q.inner_nodes = inner;
  q.eps_t = inner ? dev_sum / static_cast<double>(inner) : 0.0;
  return q;
}

}  // namespace hexmesh
