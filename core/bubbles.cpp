#include "core/bubbles.h"

#include <algorithm>

#include "core/body_geometry.h"

namespace hexmesh {

std::vector<Bubble> AllBubbles(const Model& model) {
  std::vector<Bubble> out = model.density.bubbles;
  const VertexBubbles& vb = model.density.vertex_bubbles;
  if (vb.radius > 0 && vb.size > 0) {
    for (const Body& body : model.bodies)
      for (const Eigen::Vector3d& v : BodyVertices(body)) out.push_back({v, vb.radius, vb.size});
  }
  return out;
}

double RequestedSizeAt(const Model& model, const std::vector<Bubble>& bubbles, const Eigen::Vector3d& p) {
  double h = model.density.base_size;
  for (const Bubble& b : bubbles)
    if ((p - b.center).norm() <= b.radius) h = std::min(h, b.size);
  return h;
}

std::vector<Bubble> EveryKthBubble(std::vector<Bubble> bubbles, std::size_t most) {
  if (bubbles.size() <= most || most == 0) return bubbles;
  const std::size_t step = (bubbles.size() + most - 1) / most;
  std::vector<Bubble> thinned;
  for (std::size_t i = 0; i < bubbles.size(); i += step) thinned.push_back(bubbles[i]);
  return thinned;
}

}  // namespace hexmesh
