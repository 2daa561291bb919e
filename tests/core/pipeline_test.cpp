// The whole pipeline on real models, checked by geometric truths computed independently:
// conformity, exact material volumes, bubbles honoured, positive Jacobians, tagged boundaries.
#include <algorithm>
#include <atomic>
#include <stdexcept>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "core/pipeline.h"
#include "mesh_checks.h"

namespace hexmesh {
namespace {

void ExpectSound(const Model& m, const MeshResult& r, double min_sj) {
  EXPECT_EQ(testing::CheckConformity(r.mesh, m.domain.box), "");
  const auto exact = testing::ExactMaterialVolumes(m);
  const auto got = testing::MeshMaterialVolumes(r.mesh);
  ASSERT_EQ(exact.size(), got.size());
  for (const auto& [mat, v] : exact) {
    EXPECT_NEAR(got.at(mat), v, 1e-9 * v) << "material " << mat;
  }
  // The stats agree with the independent volumes.
  for (const MaterialStats& s : r.quality.materials) EXPECT_NEAR(s.volume, exact.at(s.material), 1e-9 * s.volume);
  std::vector<Bubble> bubbles = m.density.bubbles;
  EXPECT_EQ(testing::CheckBubbles(r.mesh, bubbles), "");
  EXPECT_GT(r.quality.scaled_jacobian.min, min_sj);
  EXPECT_EQ(r.quality.scaled_jacobian.below_0, 0u);
  EXPECT_EQ(r.quality.hexes, r.mesh.hex_count());
}

double QuadArea(const HexMesh& mesh, std::size_t q) {
  const Eigen::Vector3d a = mesh.node(mesh.quads[4 * q]), b = mesh.node(mesh.quads[4 * q + 1]),
                        c = mesh.node(mesh.quads[4 * q + 2]), d = mesh.node(mesh.quads[4 * q + 3]);
  return 0.5 * ((c - a).cross(d - b)).norm();
}

TEST(GenerateMesh, ECoreModelIsSound) {
  const Model m = testing::ECoreModel(false);
  const auto r = GenerateMesh(m, {}, {});
  ASSERT_TRUE(r.ok()) << r.error().message;
  ExpectSound(m, *r, 0.3);  // issue 2's bar (1.9:1 base cells; ImproveQuality lifts them)
  // Regions named by the first body of each material.
  ASSERT_EQ(r->mesh.regions.size(), 3u);
  EXPECT_EQ(r->mesh.regions[0].name, "air");
  EXPECT_EQ(r->mesh.regions[1].name, "ferrite");
  EXPECT_EQ(r->mesh.regions[2].name, "coil");
  // Domain sides: the quads of each side cover its area exactly.
  std::map<int, double> area;
  for (std::size_t q = 0; q < r->mesh.quad_count(); ++q) area[r->mesh.quad_tag[q]] += QuadArea(r->mesh, q);
  EXPECT_NEAR(area[1], 240.0 * 200, 1e-6);  // xmin
  EXPECT_NEAR(area[6], 240.0 * 240, 1e-6);  // zmax
  // The air-coil interface: the coil (x +-25, y +-36, z 20..65) sits in the ferrite's x range
  // (+-40) but sticks out of its y range (+-30); the ferrite starts at z = 20.
  int air_coil = -1, ferrite_coil = -1;
  for (const BoundaryTag& t : r->mesh.boundary_tags) {
    if (t.name == "air|coil") air_coil = t.id;
    if (t.name == "ferrite|coil") ferrite_coil = t.id;
  }
  ASSERT_GT(air_coil, 0);
  ASSERT_GT(ferrite_coil, 0);
  const double y_faces = 2 * 50 * 45.0;        // y = +-36
  const double x_face_ends = 4 * 6 * 45.0;     // x = +-25 where |y| > 30
  const double bottom = 50 * 72.0 - 20 * 60.0;  // z = 20, less the leg (x +-10, y +-30)
  const double top_strips = 2 * 50 * 6.0;      // z = 65 where |y| > 30
  const double sides = y_faces + x_face_ends + bottom;
  const double caps = top_strips;
  EXPECT_NEAR(area[air_coil], sides + caps, 1e-6);
}

TEST(GenerateMesh, ConcavePrismAlongXAndOverrides) {
  Model m;
  m.domain.box = {{0, 0, 0}, {60, 50, 40}};
  m.domain.name = "air";
  Prism l;  // an L in the (y, z) plane, extruded along x
  l.axis = Axis::kX;
  l.low = 10;
  l.high = 50;
  l.outline = {{5, 5}, {40, 5}, {40, 15}, {15, 15}, {15, 35}, {5, 35}};
  m.bodies = {{"iron", 2, l}, {"copper", 3, Box{{20, 0, 0}, {30, 12, 12}}}};
  m.density.base_size = 5;
  m.density.bubbles = {{{30, 10, 10}, 8, 0.6}};
  const auto r = GenerateMesh(m, {}, {});
  ASSERT_TRUE(r.ok()) << r.error().message;
  ExpectSound(m, *r, 0.25);
}

TEST(GenerateMesh, IsDeterministic) {
  const Model m = testing::ECoreModel(false);
  const auto a = GenerateMesh(m, {}, {});
  const auto b = GenerateMesh(m, {}, {});
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->mesh.hexes, b->mesh.hexes);
  EXPECT_EQ(a->mesh.xyz, b->mesh.xyz);
}

TEST(GenerateMesh, DrmEditChangesTheMesh) {
  const Model m = testing::ECoreModel(false);
  const auto rec = RecognizeShapes(m, {}, {});
  GenerateOptions opt;
  opt.drm_edits = rec->drm;
  opt.drm_edits->axes[2].planes[3] = 90;  // the ferrite top moves from 80 to 90
  const auto r = GenerateMesh(m, opt, {});
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(testing::CheckConformity(r->mesh, m.domain.box), "");
  double ferrite = 0;
  for (const auto& s : r->quality.materials)
    if (s.material == 2) ferrite = s.volume;
  // Ferrite: 207000 before; the top slab grows by 10 over the ferrite footprint (80 x 60).
  EXPECT_NEAR(ferrite, 207000 + 10 * 80 * 60, 1e-6);
}

}  // namespace
}  // namespace hexmesh

namespace hexmesh {
namespace {

// Random small models (fixed seeds): overlapping boxes and L-prisms, bubbles anywhere, odd
// domain proportions. Every mesh must conform, keep exact volumes and honour the bubbles.
TEST(GenerateMesh, RandomModelsAreSound) {
  testing::TestRandom random(12345);
  auto pick = [&](double lo, double hi) { return random.Uniform(lo, hi); };
  for (int trial = 0; trial < 12; ++trial) {
    Model m;
    const Eigen::Vector3d size(pick(20, 60), pick(20, 60), pick(20, 60));
    m.domain.box = {{0, 0, 0}, size};
    m.domain.name = "air";
    const int bodies = 1 + trial % 4;
    for (int b = 0; b < bodies; ++b) {
      Eigen::Vector3d lo, hi;
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::round(pick(-5, size[a] - 5));
        hi[a] = std::max(std::min(lo[a] + std::round(pick(2, size[a] / 2)), size[a] + 3), 1.0);
      }
      if (b % 2 == 0) {
        m.bodies.push_back({"box" + std::to_string(b), 2 + b % 3, Box{lo, hi}});
      } else {
        Prism p;  // an L in the (z, x) plane, extruded along y
        p.axis = Axis::kY;
        p.low = lo.y();
        p.high = hi.y();
        const double z0 = lo.z(), z1 = hi.z(), x0 = lo.x(), x1 = hi.x();
        const double zm = std::round(0.5 * (z0 + z1)), xm = std::round(0.5 * (x0 + x1));
        if (zm <= z0 || zm >= z1 || xm <= x0 || xm >= x1) continue;
        p.outline = {{z0, x0}, {z1, x0}, {z1, xm}, {zm, xm}, {zm, x1}, {z0, x1}};
        m.bodies.push_back({"prism" + std::to_string(b), 2 + b % 3, p});
      }
    }
    m.density.base_size = pick(4, 8);
    m.density.bubbles = {{{pick(0, size.x()), pick(0, size.y()), pick(0, size.z())}, pick(3, 10), pick(0.5, 2)}};
    if (trial % 3 == 0) m.density.vertex_bubbles = {2, m.density.base_size / 3};
    // Without plane merging every body keeps its exact volume; with it, a body whose faces
    // moved must be named in the lost-volume list.
    GenerateOptions exact;
    exact.recognize.merge_tolerance = 0;
    const auto r = GenerateMesh(m, exact, {});
    ASSERT_TRUE(r.ok()) << "trial " << trial << ": " << r.error().message;
    SCOPED_TRACE("trial " + std::to_string(trial));
    // Random planes make thin intervals and so stretched cells: only positivity is asked here.
    ExpectSound(m, *r, 0.0);
    const auto merged = GenerateMesh(m, {}, {});
    ASSERT_TRUE(merged.ok());
    EXPECT_EQ(testing::CheckConformity(merged->mesh, m.domain.box), "");
    if (merged->recognition.lost.empty()) {
      const auto want = testing::ExactMaterialVolumes(m);
      for (const MaterialStats& s : merged->quality.materials) EXPECT_NEAR(s.volume, want.at(s.material), 1e-9 * s.volume);
    }
  }
}

}  // namespace
}  // namespace hexmesh

namespace hexmesh {
namespace {

// The hooks: on_planned sees the exact count BuildMesh makes; on_mesh_built sees the very
// mesh that is returned (while the quality is measured), once; its error ends the run.
TEST(GenerateMeshHooks, SeeThePlanAndTheBuiltMesh) {
  const Model m = testing::ECoreModel(false);
  GenerateOptions opt;
  int planned_calls = 0, built_calls = 0;
  std::uint64_t planned = 0;
  std::vector<std::uint32_t> seen_hexes;
  std::vector<double> seen_xyz;
  opt.on_planned = [&](const RefinementFigures& f) {
    ++planned_calls;
    planned = f.estimated_hexes;
  };
  opt.on_mesh_built = [&](const HexMesh& mesh) -> Status {
    ++built_calls;
    seen_hexes.assign(mesh.hexes.begin(), mesh.hexes.end());
    seen_xyz.assign(mesh.xyz.begin(), mesh.xyz.end());
    return {};
  };
  const auto r = GenerateMesh(m, opt, {});
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(planned_calls, 1);
  EXPECT_EQ(built_calls, 1);
  EXPECT_EQ(planned, r->mesh.hex_count());
  EXPECT_TRUE(std::equal(seen_hexes.begin(), seen_hexes.end(), r->mesh.hexes.begin(), r->mesh.hexes.end()));
  EXPECT_TRUE(std::equal(seen_xyz.begin(), seen_xyz.end(), r->mesh.xyz.begin(), r->mesh.xyz.end()));
  // The same mesh and quality as without hooks.
  const auto plain = GenerateMesh(m, {}, {});
  ASSERT_TRUE(plain.ok());
  EXPECT_EQ(plain->quality.hexes, r->quality.hexes);
  EXPECT_EQ(plain->quality.eps_t, r->quality.eps_t);
  EXPECT_EQ(plain->quality.scaled_jacobian.min, r->quality.scaled_jacobian.min);
  std::vector<std::string> stages;
  for (const auto& s : r->quality.stage_seconds) stages.push_back(s.first);
  EXPECT_EQ(stages, (std::vector<std::string>{"recognize", "refine", "build", "improve", "quality"}));
}

TEST(GenerateMeshHooks, HookErrorEndsTheRun) {
  const Model m = testing::ECoreModel(false);
  GenerateOptions opt;
  opt.on_mesh_built = [](const HexMesh&) -> Status { return Error{ErrorCode::kResourceExhausted, "disk full"}; };
  const auto r = GenerateMesh(m, opt, {});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kResourceExhausted);
  EXPECT_EQ(r.error().message, "disk full");
}

TEST(GenerateMeshHooks, HookExceptionIsAnInternalError) {
  const Model m = testing::ECoreModel(false);
  GenerateOptions opt;
  opt.on_mesh_built = [](const HexMesh&) -> Status { throw std::runtime_error("boom"); };
  const auto r = GenerateMesh(m, opt, {});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kInternal);
  EXPECT_NE(r.error().message.find("boom"), std::string::npos);
}

TEST(GenerateMeshHooks, CancelFromTheHookStopsTheQuality) {
  const Model m = testing::ECoreModel(false);
  std::atomic<bool> cancel{false};
  RunContext ctx;
  ctx.cancel = &cancel;
  GenerateOptions opt;
  opt.on_mesh_built = [&](const HexMesh&) -> Status {
    cancel = true;  // e.g. the client went away while the mesh was streamed
    return {};
  };
  const auto r = GenerateMesh(m, opt, ctx);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kCancelled);
}

}  // namespace
}  // namespace hexmesh
