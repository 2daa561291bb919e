// Each transition template alone: volumes sum to the cell's, every hex has a positive (and
// good) scaled Jacobian, the template conforms inside, and every face pattern depends only on
// the marks of that face's corners, so neighbouring cells always agree.
#include "core/transition_templates.h"

#include <algorithm>
#include <map>
#include <set>

#include <gtest/gtest.h>

#include "core/hex_numbering.h"
#include "core/quality.h"

namespace hexmesh {
namespace {

std::array<Eigen::Vector3d, 8> Points(const LocalHex& h) {
  std::array<Eigen::Vector3d, 8> p;
  for (int c = 0; c < 8; ++c) p[c] = Eigen::Vector3d(h.corner[c][0], h.corner[c][1], h.corner[c][2]) / kTemplateGrid;
  return p;
}

std::vector<int> LegalMasks() {
  std::vector<int> out;
  for (int m = 0; m < 256; ++m)
    if (ClassifyCornerMask(static_cast<std::uint8_t>(m)) != TemplateKind::kIllegal) out.push_back(m);
  return out;
}

TEST(TransitionTemplates, ClassifiesThe28LegalPatterns) {
  std::map<TemplateKind, int> count;
  for (int m = 0; m < 256; ++m) ++count[ClassifyCornerMask(static_cast<std::uint8_t>(m))];
  EXPECT_EQ(count[TemplateKind::kPlain], 1);
  EXPECT_EQ(count[TemplateKind::kVertex], 8);
  EXPECT_EQ(count[TemplateKind::kEdge], 12);
  EXPECT_EQ(count[TemplateKind::kFace], 6);
  EXPECT_EQ(count[TemplateKind::kFull], 1);
  EXPECT_EQ(count[TemplateKind::kIllegal], 256 - 28);
  // Spot checks: corners 0,1 share an edge; 0,2 are a face diagonal; 0,6 a body diagonal.
  EXPECT_EQ(ClassifyCornerMask(0x03), TemplateKind::kEdge);
  EXPECT_EQ(ClassifyCornerMask(0x05), TemplateKind::kIllegal);
  EXPECT_EQ(ClassifyCornerMask(0x41), TemplateKind::kIllegal);
  EXPECT_EQ(ClassifyCornerMask(0x33), TemplateKind::kFace);
}

TEST(TransitionTemplates, HexCountsPerKind) {
  const std::map<TemplateKind, int> expected = {{TemplateKind::kPlain, 1}, {TemplateKind::kVertex, 4},
                                                {TemplateKind::kEdge, 11}, {TemplateKind::kFace, 22},
                                                {TemplateKind::kFull, 27}};
  for (int m : LegalMasks()) EXPECT_EQ(TemplateHexCount(m), expected.at(ClassifyCornerMask(m))) << "mask " << m;
  EXPECT_TRUE(TemplateHexes(0x05).empty());
  // The indexed form holds the same hexes; the mesh builder keeps at most 64 nodes per cell.
  for (int m : LegalMasks()) {
    const TemplateMesh& t = TemplateIndexedMesh(m);
    ASSERT_EQ(t.hexes.size(), TemplateHexes(m).size());
    EXPECT_LE(t.nodes.size(), 64u);
    for (std::size_t h = 0; h < t.hexes.size(); ++h)
      for (int c = 0; c < 8; ++c) EXPECT_EQ(t.nodes[t.hexes[h][c]], TemplateHexes(m)[h].corner[c]);
  }
}

TEST(TransitionTemplates, VolumesSumToTheCellAndJacobiansArePositive) {
  for (int m : LegalMasks()) {
    double volume = 0;
    for (const LocalHex& h : TemplateHexes(m)) {
      const auto p = Points(h);
      EXPECT_GT(ScaledJacobian(p), 0.47) << "mask " << m;
      volume += HexVolume(p);
    }
    EXPECT_NEAR(volume, 1.0, 1e-12) << "mask " << m;
  }
}

using Face2 = std::vector<std::array<int, 2>>;  // a quad's corners projected on its plane, sorted

// Faces of the template's hexes: interior ones must be shared by exactly two hexes, the rest
// lie on the cell's boundary. Returns the boundary quads per cell face (0..5 = -x,+x,...).
std::array<std::set<Face2>, 6> BoundaryQuads(int mask) {
  std::map<std::vector<std::array<int, 3>>, int> uses;
  for (const LocalHex& h : TemplateHexes(mask))
    for (const auto& f : hex::kFaceCorners) {
      std::vector<std::array<int, 3>> k;
      for (int c : f) k.push_back(h.corner[c]);
      std::sort(k.begin(), k.end());
      ++uses[k];
    }
  std::array<std::set<Face2>, 6> out;
  for (const auto& [k, n] : uses) {
    EXPECT_LE(n, 2) << "mask " << mask;
    if (n == 2) continue;
    int side = -1;
    for (int a = 0; a < 3; ++a)
      for (int s = 0; s < 2; ++s) {
        bool all = true;
        for (const auto& p : k) all = all && p[a] == s * kTemplateGrid;
        if (all) side = 2 * a + s;
      }
    EXPECT_GE(side, 0) << "mask " << mask << ": an inner face is used once";
    if (side < 0) continue;
    Face2 q;
    for (const auto& p : k) q.push_back({p[(side / 2 + 1) % 3], p[(side / 2 + 2) % 3]});
    std::sort(q.begin(), q.end());
    out[side].insert(q);
  }
  return out;
}

TEST(TransitionTemplates, FacePatternsDependOnlyOnTheFaceMarks) {
  // Key: the face's axis and which of its corners (in face-plane coordinates) are marked. Two
  // cells sharing a face see the same key, so they must produce the same quads.
  std::map<std::pair<int, std::set<std::array<int, 2>>>, std::set<Face2>> seen;
  for (int m : LegalMasks()) {
    const auto quads = BoundaryQuads(m);
    for (int side = 0; side < 6; ++side) {
      const int a = side / 2;
      std::set<std::array<int, 2>> marks;
      for (int c : hex::kFaceCorners[side])
        if (m & (1 << c)) marks.insert({hex::kCornerRef[c][(a + 1) % 3], hex::kCornerRef[c][(a + 2) % 3]});
      const auto key = std::make_pair(a, marks);
      auto [it, fresh] = seen.emplace(key, quads[side]);
      if (!fresh) {
        EXPECT_EQ(it->second, quads[side]) << "mask " << m << " side " << side;
      }
      // Unmarked faces stay whole; fully marked faces split 3 x 3.
      if (marks.empty()) {
        EXPECT_EQ(quads[side].size(), 1u) << "mask " << m << " side " << side;
      }
      if (marks.size() == 4) {
        EXPECT_EQ(quads[side].size(), 9u) << "mask " << m << " side " << side;
      }
      if (marks.size() == 1) {
        EXPECT_EQ(quads[side].size(), 3u) << "mask " << m << " side " << side;
      }
      if (marks.size() == 2) {
        EXPECT_EQ(quads[side].size(), 7u) << "mask " << m << " side " << side;
      }
    }
  }
}

}  // namespace
}  // namespace hexmesh
