// Shape recognition (the divided rectangular model) and the user's DRM edits.
#include <functional>

#include <gtest/gtest.h>

#include "core/pipeline.h"
#include "mesh_checks.h"

namespace hexmesh {
namespace {

TEST(RecognizeShapes, ECorePlanesDivisionsAndBlocks) {
  const Model m = testing::ECoreModel(false);
  const auto r = RecognizeShapes(m, {}, {});
  ASSERT_TRUE(r.ok()) << r.error().message;
  const DividedModel& d = r->drm;
  EXPECT_EQ(d.axes[0].planes, (std::vector<double>{-120, -40, -25, -10, 10, 25, 40, 120}));
  EXPECT_EQ(d.axes[1].planes, (std::vector<double>{-120, -36, -30, 30, 36, 120}));
  EXPECT_EQ(d.axes[2].planes, (std::vector<double>{-80, 20, 65, 80, 120}));
  // ceil(length / 12): 80 -> 7, 15 -> 2, 20 -> 2; 84 -> 7, 6 -> 1, 60 -> 5; 100 -> 9, 45 -> 4.
  EXPECT_EQ(d.axes[0].divisions, (std::vector<int>{7, 2, 2, 2, 2, 2, 7}));
  EXPECT_EQ(d.axes[1].divisions, (std::vector<int>{7, 1, 5, 1, 7}));
  EXPECT_EQ(d.axes[2].divisions, (std::vector<int>{9, 4, 2, 4}));
  ASSERT_EQ(d.block_material.size(), 7u * 5 * 4);
  auto at = [&](int i, int j, int k) { return d.block_material[i + 7 * (j + 5 * k)]; };
  EXPECT_EQ(at(0, 0, 0), 1);  // air
  EXPECT_EQ(at(3, 2, 1), 2);  // the leg overrides the coil
  EXPECT_EQ(at(2, 2, 1), 3);  // coil around the leg
  EXPECT_EQ(at(2, 1, 1), 3);  // coil outside the ferrite, y in [-36, -30]
  EXPECT_EQ(at(1, 2, 1), 2);  // ferrite beside the coil
  EXPECT_EQ(at(2, 2, 2), 2);  // ferrite above the coil
  EXPECT_TRUE(r->lost.empty());
}

TEST(RecognizeShapes, ThinBodyLosesVolumeAndIsNamed) {
  Model m = testing::ECoreModel(false);
  // A 0.2 thick sheet: its two faces are closer than 0.05 * 12 and merge.
  m.bodies.push_back({"sheet", 4, Box{{-50, -50, 90}, {50, 50, 90.2}}});
  const auto r = RecognizeShapes(m, {}, {});
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r->lost.size(), 1u);
  EXPECT_EQ(r->lost[0].body, "sheet");
  EXPECT_NEAR(r->lost[0].exact_volume, 100 * 100 * 0.2, 1e-6);
  EXPECT_EQ(r->lost[0].drm_volume, 0.0);
  EXPECT_GE(r->merged_planes, 1u);
  // With no merging the sheet keeps its volume.
  RecognizeOptions exact;
  exact.merge_tolerance = 0;
  EXPECT_TRUE(RecognizeShapes(m, exact, {})->lost.empty());
}

TEST(ApplyDrmEdits, AcceptsDivisionAndPlaneEdits) {
  const Model m = testing::ECoreModel(false);
  const auto r = RecognizeShapes(m, {}, {});
  DividedModel e = r->drm;
  e.axes[2].divisions[1] = 9;
  e.axes[2].planes[3] = 90;  // push the ferrite top from 80 to 90
  const auto out = ApplyDrmEdits(m, *r, e);
  ASSERT_TRUE(out.ok()) << out.error().message;
  EXPECT_EQ(out->drm.axes[2].divisions[1], 9);
  EXPECT_EQ(out->drm.axes[2].planes[3], 90);
}

// Edits that keep every plane and block material keep the blocks, so the volume lost to them
// is still reported (a lattice retry adds divisions only); a moved plane drops it (the blocks
// are the user's then).
TEST(ApplyDrmEdits, DivisionsOnlyKeepTheLostVolume) {
  Model m = testing::ECoreModel(false);
  m.bodies.push_back({"sheet", 4, Box{{-50, -50, 90}, {50, 50, 90.2}}});
  const auto r = RecognizeShapes(m, {}, {});
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r->lost.size(), 1u);
  DividedModel e = r->drm;
  for (int& n : e.axes[0].divisions) ++n;
  const auto divisions = ApplyDrmEdits(m, *r, e);
  ASSERT_TRUE(divisions.ok()) << divisions.error().message;
  ASSERT_EQ(divisions->lost.size(), 1u);
  EXPECT_EQ(divisions->lost[0].body, "sheet");
  EXPECT_EQ(divisions->lost[0].exact_volume, r->lost[0].exact_volume);
  EXPECT_EQ(divisions->merged_planes, r->merged_planes);
  e.axes[2].planes[1] += 1.0;  // a moved plane
  const auto moved = ApplyDrmEdits(m, *r, e);
  ASSERT_TRUE(moved.ok()) << moved.error().message;
  EXPECT_TRUE(moved->lost.empty());
}

TEST(ApplyDrmEdits, RejectsEditsThatDoNotFit) {
  const Model m = testing::ECoreModel(false);
  const auto r = RecognizeShapes(m, {}, {});
  struct Bad {
    const char* name;
    std::function<void(DividedModel&)> edit;
    const char* words;
  };
  const std::vector<Bad> bad = {
      {"extra plane", [](DividedModel& d) { d.axes[0].planes.push_back(130); d.axes[0].divisions.push_back(1); }, "planes"},
      {"zero divisions", [](DividedModel& d) { d.axes[1].divisions[0] = 0; }, "divisions[0]"},
      {"out of order", [](DividedModel& d) { d.axes[0].planes[2] = -50; }, "out of order"},
      {"moved domain bound", [](DividedModel& d) { d.axes[2].planes[0] = -90; }, "domain bounds"},
      {"unknown material", [](DividedModel& d) { d.block_material[0] = 9; }, "blockMaterial[0]"},
      {"block count", [](DividedModel& d) { d.block_material.pop_back(); }, "blockMaterial"},
  };
  for (const Bad& b : bad) {
    DividedModel e = r->drm;
    b.edit(e);
    const auto out = ApplyDrmEdits(m, *r, e);
    ASSERT_FALSE(out.ok()) << b.name;
    EXPECT_EQ(out.error().code, ErrorCode::kInvalidArgument);
    EXPECT_NE(out.error().message.find(b.words), std::string::npos) << b.name << ": " << out.error().message;
  }
}

}  // namespace
}  // namespace hexmesh
