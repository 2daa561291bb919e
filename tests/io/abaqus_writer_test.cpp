// WriteAbaqusInp: keywords, element sets, and element-face surfaces with the right labels.
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "core/hex_numbering.h"
#include "io/mesh_writers.h"
#include "io/writer_internal.h"
#include "tests/io/grid_mesh.h"

namespace hexmesh::io {
namespace {

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

// Keyword line -> its data lines (comments dropped).
std::vector<std::pair<std::string, std::vector<std::string>>> Blocks(const std::string& text) {
  std::vector<std::pair<std::string, std::vector<std::string>>> blocks;
  for (const std::string& line : Lines(text)) {
    if (line.rfind("**", 0) == 0) continue;
    if (line.rfind("*", 0) == 0) {
      blocks.push_back({line, {}});
    } else {
      EXPECT_FALSE(blocks.empty()) << line;
      if (!blocks.empty()) blocks.back().second.push_back(line);
    }
  }
  return blocks;
}

std::string Write(const HexMesh& mesh) {
  std::ostringstream out;
  Status s = WriteAbaqusInp(out, mesh);
  EXPECT_TRUE(s.ok()) << (s.ok() ? "" : s.error().message);
  return out.str();
}

TEST(AbaqusFaces, CanonicalFacesMapToTheAbaqusLabels) {
  // Abaqus C3D8: S1 = 1-2-3-4 (z = 0), S2 = 5-8-7-6 (z = 1), S3 = 1-5-6-2 (y = 0),
  // S4 = 2-6-7-3 (x = 1), S5 = 3-7-8-4 (y = 1), S6 = 4-8-5-1 (x = 0).
  // Canonical faces are -x, +x, -y, +y, -z, +z.
  EXPECT_EQ(internal::AbaqusFaceNumber(0), 6);
  EXPECT_EQ(internal::AbaqusFaceNumber(1), 4);
  EXPECT_EQ(internal::AbaqusFaceNumber(2), 3);
  EXPECT_EQ(internal::AbaqusFaceNumber(3), 5);
  EXPECT_EQ(internal::AbaqusFaceNumber(4), 1);
  EXPECT_EQ(internal::AbaqusFaceNumber(5), 2);
}

TEST(AbaqusNames, AreSanitized) {
  EXPECT_EQ(internal::AbaqusName("core|air"), "core_air");
  EXPECT_EQ(internal::AbaqusName("copper coil-2"), "copper_coil_2");
  EXPECT_EQ(internal::AbaqusName("1st"), "N_1st");
  EXPECT_EQ(internal::AbaqusName("_x"), "N__x");
  EXPECT_EQ(internal::AbaqusName(""), "N_");
  EXPECT_EQ(internal::AbaqusName("\xc3\xa9t\xc3\xa9"), "N___t__");
  EXPECT_EQ(internal::AbaqusName(std::string(100, 'a')).size(), 80u);
}

TEST(WriteAbaqusInp, TwoHexes) {
  const HexMesh mesh = testing::MakeTwoHexMesh();
  const auto blocks = Blocks(Write(mesh));
  std::map<std::string, std::vector<std::string>> by_keyword;
  for (const auto& [k, lines] : blocks) {
    EXPECT_EQ(by_keyword.count(k), 0u) << "keyword twice: " << k;
    by_keyword[k] = lines;
  }
  ASSERT_EQ(blocks[0].first, "*HEADING");
  ASSERT_EQ(blocks[1].first, "*NODE");
  ASSERT_EQ(blocks[1].second.size(), 12u);
  EXPECT_EQ(blocks[1].second[0], "1, 0, 0, 0");
  EXPECT_EQ(blocks[1].second[11], "12, 2, 1, 1");
  ASSERT_EQ(blocks[2].first, "*ELEMENT, TYPE=C3D8");
  EXPECT_EQ(blocks[2].second,
            (std::vector<std::string>{"1, 1, 2, 5, 4, 7, 8, 11, 10", "2, 2, 3, 6, 5, 8, 9, 12, 11"}));
  EXPECT_EQ(by_keyword["*ELSET, ELSET=core"], std::vector<std::string>{"1"});
  EXPECT_EQ(by_keyword["*ELSET, ELSET=air"], std::vector<std::string>{"2"});
  const std::map<std::string, std::vector<std::string>> surfaces = {
      {"xmin", {"1, S6"}},          {"xmax", {"2, S4"}},          {"ymin", {"1, S3", "2, S3"}},
      {"ymax", {"1, S5", "2, S5"}}, {"zmin", {"1, S1", "2, S1"}}, {"zmax", {"1, S2", "2, S2"}},
      {"core_air", {"1, S4"}}};
  for (const auto& [name, lines] : surfaces) {
    EXPECT_EQ(by_keyword["*SURFACE, TYPE=ELEMENT, NAME=" + name], lines) << name;
  }
  EXPECT_EQ(blocks.size(), 3u + 2u + surfaces.size());
}

TEST(WriteAbaqusInp, InterfaceQuadBelongsToMaterialA) {
  // Material 2 on the left, 1 on the right: the interface tag's material_a (1) owns the
  // quad, which is hex 1's -x face.
  const HexMesh mesh = testing::MakeGridMesh({0, 1, 2}, {0, 1}, {0, 1},
                                             [](int i, int, int) { return 2 - i; },
                                             {{1, "a"}, {2, "b"}});
  const auto blocks = Blocks(Write(mesh));
  bool found = false;
  for (const auto& [k, lines] : blocks) {
    if (k == "*SURFACE, TYPE=ELEMENT, NAME=a_b") {
      EXPECT_EQ(lines, std::vector<std::string>{"2, S6"});
      found = true;
    }
  }
  EXPECT_TRUE(found);
}

TEST(WriteAbaqusInp, ElsetsUseGenerateForRunsAndSixteenPerLineOtherwise) {
  // 40 x 1 x 1: material 1 for i < 20 (one run), material 2 at odd i >= 20 (a stride-2 run)
  // and material 3 everywhere else (no run).
  const HexMesh mesh = testing::MakeGridMesh(
      [] {
        std::vector<double> xs;
        for (int i = 0; i <= 40; ++i) xs.push_back(i);
        return xs;
      }(),
      {0, 1}, {0, 1}, [](int i, int, int) { return i < 20 ? 1 : i % 2 == 1 ? 2 : 3; },
      {{1, "one"}, {2, "two"}, {3, "three"}});
  std::map<std::string, std::vector<std::string>> by_keyword;
  for (const auto& [k, lines] : Blocks(Write(mesh))) by_keyword[k] = lines;
  EXPECT_EQ(by_keyword["*ELSET, ELSET=one, GENERATE"], std::vector<std::string>{"1, 20, 1"});
  EXPECT_EQ(by_keyword["*ELSET, ELSET=two, GENERATE"], std::vector<std::string>{"22, 40, 2"});
  EXPECT_EQ(by_keyword["*ELSET, ELSET=three, GENERATE"], std::vector<std::string>{"21, 39, 2"});

  // Break the run: 25 elements, 16 then 9 per line.
  const HexMesh scattered = testing::MakeGridMesh(
      [] {
        std::vector<double> xs;
        for (int i = 0; i <= 30; ++i) xs.push_back(i);
        return xs;
      }(),
      {0, 1}, {0, 1}, [](int i, int, int) { return i == 3 || i == 7 || i == 11 || i == 20 || i == 25 ? 2 : 1; },
      {{1, "one"}, {2, "two"}});
  by_keyword.clear();
  for (const auto& [k, lines] : Blocks(Write(scattered))) by_keyword[k] = lines;
  const auto& one = by_keyword["*ELSET, ELSET=one"];
  ASSERT_EQ(one.size(), 2u);
  EXPECT_EQ(one[0], "1, 2, 3, 5, 6, 7, 9, 10, 11, 13, 14, 15, 16, 17, 18, 19");
  EXPECT_EQ(one[1], "20, 22, 23, 24, 25, 27, 28, 29, 30");
  EXPECT_EQ(by_keyword["*ELSET, ELSET=two"], std::vector<std::string>{"4, 8, 12, 21, 26"});
}

TEST(WriteAbaqusInp, DuplicateLabelsGetTheIdAppended) {
  HexMesh mesh = testing::MakeTwoHexMesh();
  mesh.regions[0].name = "Core";
  mesh.regions[1].name = "core";
  mesh.boundary_tags[2].name = "CORE";
  std::set<std::string> keywords;
  for (const auto& [k, lines] : Blocks(Write(mesh))) keywords.insert(k);
  EXPECT_EQ(keywords.count("*ELSET, ELSET=Core"), 1u);
  EXPECT_EQ(keywords.count("*ELSET, ELSET=core_2"), 1u);
  EXPECT_EQ(keywords.count("*SURFACE, TYPE=ELEMENT, NAME=CORE_3"), 1u);
}

TEST(WriteAbaqusInp, QuadThatIsNoFaceIsAnInternalError) {
  HexMesh mesh = testing::MakeTwoHexMesh();
  // Quad 0 (hex 0's -x face) rewired onto nodes of two different hexes.
  mesh.quads[0] = 2;
  std::ostringstream out;
  Status s = WriteAbaqusInp(out, mesh);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, ErrorCode::kInternal);
  EXPECT_NE(s.error().message.find("boundary quad 0 (tag 'xmin') is not a face of any hex"),
            std::string::npos)
      << s.error().message;

  // The interface quad with a material_a that owns no hex there.
  HexMesh wrong = testing::MakeTwoHexMesh();
  wrong.boundary_tags[6].material_a = 2;
  wrong.boundary_tags[6].material_b = 1;
  wrong.hex_material[1] = 1;
  wrong.regions.pop_back();
  out.str("");
  s = WriteAbaqusInp(out, wrong);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("of material 2"), std::string::npos) << s.error().message;
}

TEST(QuadOwners, EveryQuadOfAGridIsFound) {
  const HexMesh mesh = testing::MakeGridMesh({0, 1, 2, 3}, {0, 1, 2}, {0, 1, 2},
                                             [](int i, int j, int k) { return 1 + (i + j + k) % 2; },
                                             {{1, "a"}, {2, "b"}});
  auto owners = internal::FindQuadOwners(mesh);
  ASSERT_TRUE(owners.ok()) << owners.error().message;
  ASSERT_EQ(owners->size(), mesh.quad_count());
  for (std::size_t q = 0; q < mesh.quad_count(); ++q) {
    const auto& o = (*owners)[q];
    // The grid builder writes every quad as its owner's face, corner for corner.
    for (int c = 0; c < 4; ++c) {
      EXPECT_EQ(mesh.quads[4 * q + c], mesh.hexes[8 * o.hex + hex::kFaceCorners[o.face][c]]);
    }
    if (mesh.quad_tag[q] > 6) EXPECT_EQ(mesh.hex_material[o.hex], 1);
  }
}

}  // namespace
}  // namespace hexmesh::io
