// Mesh quality figures: the paper's eps_t and eps_g (Nagakura et al. 2002, eqs. 1-3, with
// eq. 3 corrected), Verdict's hex scaled Jacobian, and per-material counts and volumes.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "core/hex_mesh.h"
#include "core/run_context.h"

namespace hexmesh {

// Verdict's hex scaled Jacobian: min over the 8 corners of det(e1, e2, e3) of the three
// normalized edge vectors leaving the corner (hex::kCornerFrame). 1 for a box, <= 0 when
// inverted. Corners in canonical order.
double ScaledJacobian(const std::array<Eigen::Vector3d, 8>& corners);

// True when the corners (canonical order) are an axis-aligned box with positive extents, corner
// 0 its minimum and 6 its maximum: the plain cells and full splits that make most of a tree
// mesh. Their scaled Jacobian is exactly 1 and their volume dx dy dz (closed forms).
bool IsAxisAlignedBox(const std::array<Eigen::Vector3d, 8>& corners);

// Volume of the trilinear hex: the integral of det J over the reference cube. det J has
// degree <= 2 in each reference coordinate, so 2 x 2 x 2 Gauss points integrate it exactly.
double HexVolume(const std::array<Eigen::Vector3d, 8>& corners);

// g_i = 1 - (1/6) * sum over faces of l_min / l_max of the face's 4 edges (0 for a cube).
// The paper prints l_max / l_min, which makes g_i negative for every element.
double GeometricIrregularity(const std::array<Eigen::Vector3d, 8>& corners);

struct ScaledJacobianStats {
  double min = 0.0;
  double mean = 0.0;
  // 20 bins of width 0.1 over [-1, 1]: bin b counts values in [-1 + 0.1 b, -1 + 0.1 (b + 1)),
  // the last bin includes 1.
  std::array<std::uint64_t, 20> histogram{};
  std::uint64_t below_0 = 0;
  std::uint64_t below_0_2 = 0;
  std::uint64_t below_0_5 = 0;
};

struct MaterialStats {
  int material = 0;
  std::string name;
  std::uint64_t hexes = 0;
  double volume = 0.0;
};

struct QualityReport {
  std::uint64_t nodes = 0;
  std::uint64_t hexes = 0;
  std::uint64_t boundary_quads = 0;
  std::uint64_t inner_nodes = 0;  // nodes not on the domain box (eps_t's n)
  double eps_t = 0.0;  // (1/n) sum |delta_i - 6| over inner nodes, delta_i = edge-neighbours
  double eps_g = 0.0;  // mean g_i over all hexes
  ScaledJacobianStats scaled_jacobian;
  std::vector<MaterialStats> materials;
  // Wall-clock seconds per pipeline stage, in pipeline order.
  std::vector<std::pair<std::string, double>> stage_seconds;
  // Human-readable warnings, e.g. a body that lost volume in shape recognition.
  std::vector<std::string> warnings;
};

// Per-hex scaled Jacobian, in hex order.
std::vector<double> ScaledJacobians(const HexMesh& mesh);

// All figures but stage_seconds and warnings. `domain_min`/`domain_max` bound the domain box:
// a node is inner when it is not on that box (exact comparison: nodes lie on the lattice).
// With `ctx`, its cancel flag is polled every 64Ki hexes or nodes; once raised the report is
// left incomplete and the caller is expected to check ctx->cancelled().
QualityReport MeasureQuality(const HexMesh& mesh, const Eigen::Vector3d& domain_min,
                             const Eigen::Vector3d& domain_max, const RunContext* ctx = nullptr);

}  // namespace hexmesh
