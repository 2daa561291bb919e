// Geometric checks shared by the core tests: conformity, boundary faces on the domain box,
// exact per-material volumes of axis-aligned models, bubbles honoured.
#pragma once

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

}  // namespace hexmesh::testing
