#include "core/bubbles.h"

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

}  // namespace hexmesh
