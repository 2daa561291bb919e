// The density field of a request: the explicit bubbles plus the paper's vertex bubbles
// (one of density.vertexBubbles' radius and size at every vertex of every body).
#pragma once

#include <cstddef>
#include <vector>

#include "core/model.h"

namespace hexmesh {

std::vector<Bubble> AllBubbles(const Model& model);

// The requested size at p: the smallest size of the bubbles containing p, or the model's
// base size (model length units). Linear in the bubbles.
double RequestedSizeAt(const Model& model, const std::vector<Bubble>& bubbles, const Eigen::Vector3d& p);

// At most `most` of the bubbles: all of them when they are that few, else every k-th (in
// order) for the smallest k that brings them within it (0: no limit). A budget for
// generated bubbles.
std::vector<Bubble> EveryKthBubble(std::vector<Bubble> bubbles, std::size_t most);

}  // namespace hexmesh
