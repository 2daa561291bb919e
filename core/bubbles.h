// The density field of a request: the explicit bubbles plus the paper's vertex bubbles
// (one of density.vertexBubbles' radius and size at every vertex of every body).
#pragma once

#include <vector>

#include "core/model.h"

namespace hexmesh {

std::vector<Bubble> AllBubbles(const Model& model);

}  // namespace hexmesh
