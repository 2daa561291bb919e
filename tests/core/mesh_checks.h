// Geometric checks shared by the core tests: conformity, boundary faces on the domain box,
// exact per-material volumes of axis-aligned models, bubbles honoured.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/hex_mesh.h"
#include "core/model.h"

namespace hexmesh::testing {

// Every face is used by at most 2 hexes and every face used once lies on the domain box.
// Returns a description of the first violation, or "" when the mesh conforms.
std::string CheckConformity(const HexMesh& mesh, const Box& domain);

// Exact volume per material of an axis-aligned model, by classifying the blocks of the grid of
// all body face coordinates (independent of the core's own recognition).
std::map<int, double> ExactMaterialVolumes(const Model& model);

// Volume per material of the mesh (sum of trilinear hex volumes).
std::map<int, double> MeshMaterialVolumes(const HexMesh& mesh);

// The first hex whose centroid lies in a bubble with an edge longer than its size, or "".
std::string CheckBubbles(const HexMesh& mesh, const std::vector<Bubble>& bubbles);

// Longest edge of hex h.
double LongestEdge(const HexMesh& mesh, std::size_t h);

Model ECoreModel(bool vertex_bubbles);

// The distance of p from the nearer of cylinder c's two rims (the circles where its wall meets
// its caps).
double DistanceFromRims(const Cylinder& c, const Eigen::Vector3d& p);

// An air box (material 1, "air") from -half to half on every axis, of base size `base_size`,
// with one bubble at the origin of `bubble_radius` and `bubble_size` (model length units).
Model AirBoxWithBubble(double half, double base_size, double bubble_radius, double bubble_size);

// A fixed-seed generator for the random-model tests (Knuth's MMIX LCG, the top 53 bits as a
// double in [0, 1)), so every run and machine sees the same models.
class TestRandom {
 public:
  explicit TestRandom(std::uint64_t seed) : state_(seed) {}
  double Uniform(double lo, double hi) {
    state_ = state_ * 6364136223846793005ULL + 1442695040888963407ULL;
    return lo + (hi - lo) * (static_cast<double>(state_ >> 11) / static_cast<double>(1ULL << 53));
  }

 private:
  std::uint64_t state_;
};

}  // namespace hexmesh::testing
