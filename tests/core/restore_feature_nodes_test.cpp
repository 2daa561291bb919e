// RestoreFeatureNodes on a 4^3 grid of unit cubes. Nodes on the domain box's edges stand for
// the nodes on sharp edges: the improvement stage holds them (they lie on two boundary
// planes), as it holds a tilted cylinder's rim nodes. A "released" node is one moved along
// its edge; its edge point is where it was. Checked: what comes back onto its edge, the
// recomputed scaled Jacobians, and a bit-identical mesh when nothing can come back. And on a
// tilted cylinder, the improvement runs sliding its surface nodes (SurfaceSlides).
#include "core/restore_feature_nodes.h"

#include <algorithm>

#include <gtest/gtest.h>

#include "core/pipeline.h"
#include "core/quality.h"
#include "mesh_checks.h"

namespace hexmesh {
namespace {

HexMesh UnitGrid() {
  Model m;
  m.domain.box = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Constant(4)};
  m.domain.material = 1;
  m.domain.name = "air";
  m.density.base_size = 1;
  GenerateOptions o;
  o.improve.mode = ImproveMode::kOff;
  auto r = GenerateMesh(m, o, {});
  EXPECT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->mesh.hex_count(), 64u);
  return std::move(r->mesh);
}

std::uint32_t NodeAt(const HexMesh& mesh, const Eigen::Vector3d& p) {
  for (std::uint32_t v = 0; v < mesh.node_count(); ++v)
    if ((mesh.node(v) - p).norm() < 1e-12) return v;
  ADD_FAILURE() << "no node at " << p.transpose();
  return 0;
}

double MinSj(const HexMesh& mesh) {
  const std::vector<double> sj = ScaledJacobians(mesh);
  return *std::min_element(sj.begin(), sj.end());
}

// Moves node v to p and returns the released-node record whose edge point is where it was.
ReleasedFeatureNode Release(HexMesh& mesh, std::uint32_t v, const Eigen::Vector3d& p) {
  ReleasedFeatureNode r{v, mesh.node(v)};
  for (int a = 0; a < 3; ++a) mesh.xyz[3 * v + a] = p[a];
  return r;
}

struct Case {
  const char* name;
  double slide;            // along the box edge y = z = 0 from x = 2 (the released position)
  double edge_point;       // where the node belongs on that edge (x)
  bool restored;           // expected back there
  bool boxes;              // then every hex is a box again
};

TEST(RestoreFeatureNodes, BackOntoItsEdgeOnlyWhereTheHexesStayAtTheBar) {
  const Case cases[] = {
      {"back to a cube corner", 2.3, 2.0, true, true},   // every hex a unit cube again
      {"across its neighbour", 2.3, 3.5, false, false},  // past the node at x = 3: hexes invert
      {"close to its neighbour", 2.3, 2.95, true, false},  // one corner of a hex moved: 0.53
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    HexMesh mesh = UnitGrid();
    const std::uint32_t v = NodeAt(mesh, {2, 0, 0});
    ReleasedFeatureNode r = Release(mesh, v, {c.slide, 0, 0});
    r.on_edge = {c.edge_point, 0, 0};
    const HexMesh before = mesh;
    const double min_before = MinSj(mesh);
    ASSERT_GT(min_before, 0.3);
    const auto fig = RestoreFeatureNodes(mesh, {r}, {}, {});
    ASSERT_TRUE(fig.ok()) << fig.error().message;
    EXPECT_EQ(fig->tried, 1u);
    EXPECT_EQ(fig->restored, c.restored ? 1u : 0u);
    const double min_after = MinSj(mesh);  // recomputed, not the figure
    EXPECT_NEAR(fig->min_sj_after, min_after, 1e-12);
    EXPECT_GE(min_after, std::min(0.3, min_before));
    if (c.restored) {
      EXPECT_EQ(mesh.node(v), r.on_edge);
      if (c.boxes) {
        EXPECT_NEAR(min_after, 1.0, 1e-12);
      }
    } else {
      EXPECT_EQ(mesh.xyz, before.xyz) << "nothing kept: the mesh as it was";
    }
    EXPECT_EQ(mesh.hexes, before.hexes);
    EXPECT_EQ(testing::CheckConformity(mesh, {Eigen::Vector3d::Zero(), Eigen::Vector3d::Constant(4)}), "");
  }
}

// Two released nodes far apart, one that can come back and one that cannot: the first try
// (both) fails at the second's hexes, which are dropped; the next try keeps the first.
TEST(RestoreFeatureNodes, TheNodesAtThePoorHexesStayReleasedAndTheOthersComeBack) {
  HexMesh mesh = UnitGrid();
  const std::uint32_t a = NodeAt(mesh, {1, 0, 0}), b = NodeAt(mesh, {2, 4, 4});
  ReleasedFeatureNode ra = Release(mesh, a, {1.3, 0, 0});
  ReleasedFeatureNode rb = Release(mesh, b, {2.2, 4, 4});
  rb.on_edge = {3.0, 4, 4};  // onto the node at x = 3: its hexes collapse
  const Eigen::Vector3d b_released = mesh.node(b);
  const auto fig = RestoreFeatureNodes(mesh, {ra, rb}, {}, {});
  ASSERT_TRUE(fig.ok()) << fig.error().message;
  EXPECT_EQ(fig->tried, 2u);
  EXPECT_EQ(fig->restored, 1u);
  EXPECT_GE(fig->rounds, 2);
  EXPECT_EQ(mesh.node(a), ra.on_edge);
  EXPECT_EQ(mesh.node(b), b_released);
  EXPECT_GE(MinSj(mesh), 0.3);
}

// A tilted cylinder (bench/tilted_cylinders.py --random 12 --seed 23, case 7) fitted by the
// first retry's settings alone (untangling below 0.6, pillows), which let two rim nodes go,
// then improved. With the cylinder's surface nodes held in place the improvement runs put
// one back; sliding on the cylinder they put back both, and the hexes stay at the bar. The
// surface nodes stay on the surface.
TEST(RestoreFeatureNodes, SlidingSurfaceNodesPutBackMoreRimNodes) {
  Model m = testing::AirBoxWithBubble(40, 4, 36, 1.34);
  Cylinder c;
  c.base = {0.46, 5.25, 20.78};
  c.axis = {12.48, -7.53, -27.3};
  c.radius = 9.82;
  m.bodies.push_back({"iron", 2, c});
  const GenerateOptions o;
  auto recognized = RecognizeShapes(m, o.recognize, {});
  ASSERT_TRUE(recognized.ok()) << recognized.error().message;
  auto planned = PlanRefinement(m, *recognized, o.refine, kDefaultMaxElements, {});
  ASSERT_TRUE(planned.ok()) << planned.error().message;
  auto mesh = BuildMesh(m, *planned, {});
  ASSERT_TRUE(mesh.ok()) << mesh.error().message;
  auto fit = FitBoundaries(*mesh, m, recognized->solids, WithAttempt(o.fit, o.fit.retries.front()), {});
  ASSERT_TRUE(fit.ok()) << fit.error().message;
  ASSERT_EQ(fit->released_nodes.size(), 2u);
  SurfaceSlides slides = SurfaceSlidesOf(*fit, recognized->solids);
  slides.edges.clear();  // the surfaces' nodes alone (the rims' slides: RimNodesSlideAlongTheRims)
  ASSERT_TRUE(ImproveQuality(*mesh, o.improve, {}, &slides).ok());
  RestoreOptions ro;
  ro.improve = o.improve;
  HexMesh fixed = *mesh, sliding = *mesh;
  const auto held = RestoreFeatureNodes(fixed, fit->released_nodes, ro, {});
  const auto slid = RestoreFeatureNodes(sliding, fit->released_nodes, ro, {}, &slides);
  ASSERT_TRUE(held.ok()) << held.error().message;
  ASSERT_TRUE(slid.ok()) << slid.error().message;
  EXPECT_EQ(held->restored, 1u);
  EXPECT_EQ(slid->restored, 2u);
  for (const ReleasedFeatureNode& r : fit->released_nodes) EXPECT_EQ(sliding.node(r.node), r.on_edge);
  EXPECT_GE(MinSj(sliding), 0.3);  // recomputed
  EXPECT_EQ(sliding.hexes, mesh->hexes);
  // The cylinder's surface nodes, moved or not, on the cylinder (its wall or caps).
  const Eigen::Vector3d u = c.axis.normalized();
  double farthest = 0.0;
  for (std::uint32_t v : slides.nodes) {
    const Eigen::Vector3d d = sliding.node(v) - c.base;
    const double t = d.dot(u), radial = (d - t * u).norm();
    const double off_wall = std::abs(radial - c.radius), off_cap = std::min(std::abs(t), std::abs(t - c.axis.norm()));
    farthest = std::max(farthest, std::min(off_wall, off_cap));
  }
  EXPECT_LT(farthest, 0.05);  // the tessellation's chords (r 9.82, bubble size 1.34)
}

TEST(RestoreFeatureNodes, NothingToDoAndBadInput) {
  HexMesh mesh = UnitGrid();
  const HexMesh before = mesh;
  auto none = RestoreFeatureNodes(mesh, {}, {}, {});
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(none->rounds, 0);
  EXPECT_EQ(mesh.xyz, before.xyz);
  auto bad = RestoreFeatureNodes(mesh, {{static_cast<std::uint32_t>(mesh.node_count()), Eigen::Vector3d::Zero()}}, {}, {});
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().code, ErrorCode::kInvalidArgument);
  RestoreOptions negative;
  negative.max_rounds = -1;
  EXPECT_FALSE(RestoreFeatureNodes(mesh, {}, negative, {}).ok());
  EXPECT_EQ(mesh.xyz, before.xyz);
}

}  // namespace
}  // namespace hexmesh
