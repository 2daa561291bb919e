#include "core/untangle_energy.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Geometry>

#include "core/hex_numbering.h"

namespace hexmesh {
namespace {

Eigen::Vector3d At(const std::vector<double>& xyz, std::uint32_t v) {
  return {xyz[3 * v], xyz[3 * v + 1], xyz[3 * v + 2]};
}

// The term of a corner whose normalized Jacobian is j.
double TermOfJacobian(double j, double below) {
  const double shortfall = below - j;
  return shortfall > 0 ? shortfall * shortfall : 0.0;
}

// The term from a corner's three normalized edges (kCornerFrame order).
double TermOfUnitEdges(const Eigen::Vector3d ed[3], double below) {
  return TermOfJacobian(ed[0].dot(ed[1].cross(ed[2])), below);
}

// The term from a corner's three edges and their lengths.
double TermOfEdges(Eigen::Vector3d ed[3], const double len[3], double below) {
  double mean = 0.0;
  for (int k = 0; k < 3; ++k) mean += len[k] / 3;
  for (int k = 0; k < 3; ++k) ed[k] /= std::max({len[k], 0.1 * mean, 1e-300});
  return TermOfUnitEdges(ed, below);
}

// A corner's normalized Jacobian: the det of its three edges (kCornerFrame order), each over
// its divisor max(length, a tenth of the mean length, 1e-300); and the least divisor. The
// operations of TermOfEdges, in its order, so its term is TermOfJacobian of this to the bit.
double CornerJacobian(const std::vector<double>& xyz, const std::uint32_t* hv, int corner, double* least_divisor) {
  const Eigen::Vector3d o = At(xyz, hv[corner]);
  Eigen::Vector3d ed[3];
  double len[3];
  for (int k = 0; k < 3; ++k) {
    ed[k] = At(xyz, hv[hex::kCornerFrame[corner][k]]) - o;
    len[k] = ed[k].norm();
  }
  double mean = 0.0;
  for (int k = 0; k < 3; ++k) mean += len[k] / 3;
  *least_divisor = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 3; ++k) {
    const double d = std::max({len[k], 0.1 * mean, 1e-300});
    *least_divisor = std::min(*least_divisor, d);
    ed[k] /= d;
  }
  return ed[0].dot(ed[1].cross(ed[2]));
}

bool DependsOn(const std::uint32_t* hv, int c, std::uint32_t v) {
  bool on = hv[c] == v;
  for (int k = 0; k < 3; ++k) on = on || hv[hex::kCornerFrame[c][k]] == v;
  return on;
}

}  // namespace

double UntangleCornerTerm(const std::vector<double>& xyz, const std::uint32_t* hv, int corner, double below) {
  double divisor = 0.0;
  return TermOfJacobian(CornerJacobian(xyz, hv, corner, &divisor), below);
}

double NodeEnergy::Start(std::uint32_t v, const std::uint32_t* first, const std::uint32_t* last) {
  v_ = v;
  start_ = At(xyz_, v);
  at_.resize(static_cast<std::size_t>(last - first));
  double e = 0.0;
  for (std::size_t i = 0; i < at_.size(); ++i) {
    Hex& h = at_[i];
    h.hv = &hexes_[8 * static_cast<std::size_t>(first[i])];
    int at = 0;
    h.corner = -1;
    for (int c = 0; c < 8; ++c)
      if (h.hv[c] == v) ++at, h.corner = c;
    if (at != 1) h.corner = -1;
    h.margin = std::numeric_limits<double>::infinity();
    h.divisor = std::numeric_limits<double>::infinity();
    for (int c = 0; c < 8; ++c) {
      double divisor = 0.0;
      const double j = CornerJacobian(xyz_, h.hv, c, &divisor);
      h.terms[c] = TermOfJacobian(j, below_);
      if (h.corner >= 0 && DependsOn(h.hv, c, v)) {  // v's corner and its three edge neighbours
        h.margin = std::min(h.margin, j - below_);
        h.divisor = std::min(h.divisor, divisor);
      }
    }
    if (h.corner < 0 || !(h.margin > 0) || !std::isfinite(h.margin) || !(h.divisor > 0)) h.margin = -1.0;
    if (h.corner >= 0)
      for (int k = 0; k < 3; ++k) {
        const int n = hex::kCornerFrame[h.corner][k];
        const Eigen::Vector3d o = At(xyz_, h.hv[n]);
        for (int j = 0; j < 3; ++j) {
          if (hex::kCornerFrame[n][j] == h.corner) continue;
          h.edge[k][j] = At(xyz_, h.hv[hex::kCornerFrame[n][j]]) - o;
          h.length[k][j] = h.edge[k][j].norm();
          h.unit[k][j] = h.edge[k][j];
          h.unit[k][j] /= h.length[k][j];
        }
      }
    for (int c = 0; c < 8; ++c) e += h.terms[c];
  }
  return e;
}

double NodeEnergy::Moved() {
  const Eigen::Vector3d o = At(xyz_, v_);
  const double r = (o - start_).norm();
  double e = 0.0;
  for (Hex& h : at_) {
    if (h.corner >= 0 && r < h.divisor && h.margin > 6 * r / (h.divisor - r) + kSlack) {
      // Every term v changes stays 0 (see Hex::margin).
      h.terms[h.corner] = 0.0;
      for (int k = 0; k < 3; ++k) h.terms[hex::kCornerFrame[h.corner][k]] = 0.0;
    } else if (h.corner < 0) {
      for (int c = 0; c < 8; ++c)
        if (DependsOn(h.hv, c, v_)) h.terms[c] = UntangleCornerTerm(xyz_, h.hv, c, below_);
    } else {
      // v's three edges, shared by its corner and (reversed: a - b is -(b - a) and has the
      // same length) by its neighbours'. A reversed zero component may carry the other sign
      // of zero than a fresh difference would; it reaches only products and sums that are 0
      // either way, below - (+-0) is the same shortfall, so every term is the same to the bit.
      Eigen::Vector3d ev[3], ed[3];
      double lv[3], len[3];
      for (int k = 0; k < 3; ++k) {
        ev[k] = At(xyz_, h.hv[hex::kCornerFrame[h.corner][k]]) - o;
        lv[k] = ev[k].norm();
        ed[k] = ev[k];
      }
      h.terms[h.corner] = TermOfEdges(ed, lv, below_);
      for (int k = 0; k < 3; ++k) {
        const int n = hex::kCornerFrame[h.corner][k];
        for (int j = 0; j < 3; ++j) len[j] = hex::kCornerFrame[n][j] == h.corner ? lv[k] : h.length[k][j];
        double mean = 0.0;
        for (int j = 0; j < 3; ++j) mean += len[j] / 3;
        for (int j = 0; j < 3; ++j) {
          const double d = std::max({len[j], 0.1 * mean, 1e-300});
          if (hex::kCornerFrame[n][j] == h.corner) {
            ed[j] = -ev[k];
            ed[j] /= d;
          } else if (d == len[j]) {
            ed[j] = h.unit[k][j];  // the kept edge over its own length, as Start divided it
          } else {
            ed[j] = h.edge[k][j];
            ed[j] /= d;
          }
        }
        h.terms[n] = TermOfUnitEdges(ed, below_);
      }
    }
    for (int c = 0; c < 8; ++c) e += h.terms[c];
  }
  return e;
}

}  // namespace hexmesh
