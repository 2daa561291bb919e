// WriteMsh: the ASCII and binary files are parsed back here (a minimal MSH 4.1 reader
// written for the test) and compared with the mesh, element by element.
#include <gtest/gtest.h>

#include <cstring>
#include <map>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "io/mesh_writers.h"
#include "tests/io/grid_mesh.h"

namespace hexmesh::io {
namespace {

struct Entity {
  int dim = 0;
  int tag = 0;
  std::vector<int> physicals;
  std::array<double, 6> box{};
};

struct ElementRecord {
  int dim = 0;
  int entity = 0;
  int type = 0;
  std::vector<std::uint64_t> nodes;
};

struct ParsedMsh {
  std::string header;  // "4.1 0 8"
  std::vector<std::tuple<int, int, std::string>> physical_names;
  std::vector<Entity> entities;
  std::vector<std::tuple<int, int, std::size_t>> node_blocks;  // dim, entity, count
  std::map<std::uint64_t, std::array<double, 3>> nodes;
  std::uint64_t min_node = 0, max_node = 0;
  std::size_t element_blocks = 0;
  std::uint64_t num_elements = 0, min_element = 0, max_element = 0;
  std::map<std::uint64_t, ElementRecord> elements;
  std::vector<std::string> sections;  // in file order
};

// Reads tokens (ASCII) or raw values (binary) from a string.
class Reader {
 public:
  Reader(const std::string& s, bool binary) : s_(s), binary_(binary) {}

  std::string Line() {
    const std::size_t end = s_.find('\n', pos_);
    EXPECT_NE(end, std::string::npos);
    std::string line = s_.substr(pos_, end - pos_);
    pos_ = end + 1;
    return line;
  }
  template <class T>
  T Value() {
    T v{};
    if (binary_) {
      EXPECT_LE(pos_ + sizeof(T), s_.size());
      std::memcpy(&v, s_.data() + pos_, sizeof(T));
      pos_ += sizeof(T);
    } else {
      while (pos_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[pos_]))) ++pos_;
      const std::size_t end = s_.find_first_of(" \n", pos_);
      std::istringstream in(s_.substr(pos_, end - pos_));
      in >> v;
      EXPECT_FALSE(in.fail()) << "bad token at " << pos_;
      pos_ = end;
    }
    return v;
  }
  std::uint64_t Size() { return Value<std::uint64_t>(); }
  int Int() { return binary_ ? Value<std::int32_t>() : static_cast<int>(Value<long>()); }
  double Double() { return Value<double>(); }
  // After a section's data: ASCII ends the last line; binary writes one newline.
  void EndData() {
    if (!binary_) {
      EXPECT_EQ(s_[pos_], '\n');
    } else {
      EXPECT_EQ(s_[pos_], '\n');
    }
    ++pos_;
  }
  bool AtEnd() const { return pos_ >= s_.size(); }

 private:
  const std::string& s_;
  bool binary_;
  std::size_t pos_ = 0;
};

ParsedMsh Parse(const std::string& text, bool binary) {
  ParsedMsh p;
  Reader r(text, binary);
  while (!r.AtEnd()) {
    const std::string section = r.Line();
    EXPECT_EQ(section[0], '$') << section;
    p.sections.push_back(section);
    if (section == "$MeshFormat") {
      p.header = r.Line();
      if (binary) {
        EXPECT_EQ(r.Value<std::int32_t>(), 1);
        r.EndData();
      }
    } else if (section == "$PhysicalNames") {
      const int n = std::stoi(r.Line());
      for (int i = 0; i < n; ++i) {
        std::istringstream line(r.Line());
        int dim = 0, tag = 0;
        std::string name;
        line >> dim >> tag;
        std::getline(line, name);
        p.physical_names.emplace_back(dim, tag, name);
      }
    } else if (section == "$Entities") {
      std::uint64_t counts[4];
      for (auto& c : counts) c = r.Size();
      for (int d = 0; d < 4; ++d) {
        for (std::uint64_t i = 0; i < counts[d]; ++i) {
          Entity e;
          e.dim = d;
          e.tag = r.Int();
          EXPECT_GT(d, 0) << "the writer makes no point entities";
          for (double& v : e.box) v = r.Double();
          const std::uint64_t np = r.Size();
          for (std::uint64_t k = 0; k < np; ++k) e.physicals.push_back(r.Int());
          const std::uint64_t nb = r.Size();
          for (std::uint64_t k = 0; k < nb; ++k) r.Int();
          p.entities.push_back(e);
        }
      }
      r.EndData();
    } else if (section == "$Nodes") {
      const std::uint64_t blocks = r.Size();
      const std::uint64_t total = r.Size();
      p.min_node = r.Size();
      p.max_node = r.Size();
      for (std::uint64_t b = 0; b < blocks; ++b) {
        const int dim = r.Int();
        const int entity = r.Int();
        EXPECT_EQ(r.Int(), 0);  // not parametric
        const std::uint64_t n = r.Size();
        p.node_blocks.emplace_back(dim, entity, n);
        std::vector<std::uint64_t> tags(n);
        for (auto& t : tags) t = r.Size();
        for (auto t : tags) {
          std::array<double, 3> x{};
          for (double& v : x) v = r.Double();
          EXPECT_TRUE(p.nodes.emplace(t, x).second) << "node tag " << t << " twice";
        }
      }
      EXPECT_EQ(p.nodes.size(), total);
      r.EndData();
    } else if (section == "$Elements") {
      p.element_blocks = r.Size();
      p.num_elements = r.Size();
      p.min_element = r.Size();
      p.max_element = r.Size();
      for (std::size_t b = 0; b < p.element_blocks; ++b) {
        ElementRecord proto;
        proto.dim = r.Int();
        proto.entity = r.Int();
        proto.type = r.Int();
        const std::uint64_t n = r.Size();
        const int per = proto.type == 5 ? 8 : proto.type == 3 ? 4 : 0;
        EXPECT_NE(per, 0) << "element type " << proto.type;
        for (std::uint64_t i = 0; i < n; ++i) {
          const std::uint64_t tag = r.Size();
          ElementRecord e = proto;
          for (int c = 0; c < per; ++c) e.nodes.push_back(r.Size());
          EXPECT_TRUE(p.elements.emplace(tag, e).second) << "element tag " << tag << " twice";
        }
      }
      r.EndData();
    } else {
      ADD_FAILURE() << "unexpected section " << section;
      break;
    }
    const std::string end = r.Line();
    EXPECT_EQ(end, "$End" + section.substr(1));
  }
  return p;
}

void ExpectMatchesMesh(const ParsedMsh& p, const HexMesh& mesh) {
  // Physical names: regions then boundary tags.
  ASSERT_EQ(p.physical_names.size(), mesh.regions.size() + mesh.boundary_tags.size());
  for (std::size_t r = 0; r < mesh.regions.size(); ++r) {
    EXPECT_EQ(p.physical_names[r],
              std::make_tuple(3, mesh.regions[r].material, " \"" + mesh.regions[r].name + "\""));
  }
  for (std::size_t t = 0; t < mesh.boundary_tags.size(); ++t) {
    EXPECT_EQ(p.physical_names[mesh.regions.size() + t],
              std::make_tuple(2, mesh.boundary_tags[t].id, " \"" + mesh.boundary_tags[t].name + "\""));
  }
  // Entities: one surface per tag, one volume per region, physical = own tag.
  std::map<std::pair<int, int>, Entity> entities;
  for (const Entity& e : p.entities) entities[{e.dim, e.tag}] = e;
  EXPECT_EQ(entities.size(), mesh.regions.size() + mesh.boundary_tags.size());
  for (const Region& r : mesh.regions) {
    ASSERT_EQ(entities.count({3, r.material}), 1u);
    EXPECT_EQ(entities[std::make_pair(3, r.material)].physicals, std::vector<int>{r.material});
  }
  for (const BoundaryTag& t : mesh.boundary_tags) {
    ASSERT_EQ(entities.count({2, t.id}), 1u);
    EXPECT_EQ(entities[std::make_pair(2, t.id)].physicals, std::vector<int>{t.id});
  }
  // Nodes: tags 1..N, bit-exact coordinates, one block on a volume.
  ASSERT_EQ(p.nodes.size(), mesh.node_count());
  ASSERT_EQ(p.node_blocks.size(), 1u);
  EXPECT_EQ(std::get<0>(p.node_blocks[0]), 3);
  EXPECT_EQ(p.min_node, 1u);
  EXPECT_EQ(p.max_node, mesh.node_count());
  for (std::size_t i = 0; i < mesh.node_count(); ++i) {
    const auto& x = p.nodes.at(i + 1);
    for (int a = 0; a < 3; ++a) EXPECT_EQ(x[a], mesh.xyz[3 * i + a]) << "node " << i;
  }
  // Elements: hex h has tag h + 1 on the volume of its material; quad q tag H + q + 1 on
  // the surface of its tag.
  const std::size_t hexes = mesh.hex_count();
  ASSERT_EQ(p.elements.size(), hexes + mesh.quad_count());
  EXPECT_EQ(p.num_elements, hexes + mesh.quad_count());
  EXPECT_EQ(p.min_element, 1u);
  EXPECT_EQ(p.max_element, hexes + mesh.quad_count());
  for (std::size_t h = 0; h < hexes; ++h) {
    const ElementRecord& e = p.elements.at(h + 1);
    EXPECT_EQ(e.type, 5);
    EXPECT_EQ(e.dim, 3);
    EXPECT_EQ(e.entity, mesh.hex_material[h]);
    for (int c = 0; c < 8; ++c) EXPECT_EQ(e.nodes[c], mesh.hexes[8 * h + c] + 1u);
  }
  for (std::size_t q = 0; q < mesh.quad_count(); ++q) {
    const ElementRecord& e = p.elements.at(hexes + q + 1);
    EXPECT_EQ(e.type, 3);
    EXPECT_EQ(e.dim, 2);
    EXPECT_EQ(e.entity, mesh.quad_tag[q]);
    for (int c = 0; c < 4; ++c) EXPECT_EQ(e.nodes[c], mesh.quads[4 * q + c] + 1u);
  }
}

std::string Write(const HexMesh& mesh, MshEncoding encoding) {
  std::ostringstream out;
  Status s = WriteMsh(out, mesh, encoding);
  EXPECT_TRUE(s.ok()) << (s.ok() ? "" : s.error().message);
  return out.str();
}

TEST(WriteMsh, AsciiTwoHexesHasTheExpectedSections) {
  const HexMesh mesh = testing::MakeTwoHexMesh();
  ASSERT_EQ(mesh.hex_count(), 2u);
  ASSERT_EQ(mesh.quad_count(), 11u);
  const std::string text = Write(mesh, MshEncoding::kAscii);
  EXPECT_EQ(text.rfind("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$PhysicalNames\n9\n3 1 \"core\"\n", 0), 0u)
      << text.substr(0, 200);
  EXPECT_NE(text.find("\n2 7 \"core|air\"\n"), std::string::npos);
  EXPECT_NE(text.find("$Entities\n0 0 7 2\n"), std::string::npos);
  EXPECT_NE(text.find("$Nodes\n1 12 1 12\n3 1 0 12\n1\n2\n"), std::string::npos);
  EXPECT_NE(text.find("$Elements\n9 13 1 13\n3 1 5 1\n1 1 2 5 4 7 8 11 10\n3 2 5 1\n2 2 3 6 5 8 9 12 11\n"),
            std::string::npos)
      << text;
  // ymin has the quads of both hexes (quads 1 and 6 -> elements 4 and 9).
  EXPECT_NE(text.find("\n2 3 3 2\n4 "), std::string::npos);
  EXPECT_NE(text.find("\n9 "), std::string::npos);
  // Hex 0's volume entity spans [0,1]^3.
  EXPECT_NE(text.find("\n1 0 0 0 1 1 1 1 1 0\n"), std::string::npos);
  EXPECT_EQ(text.substr(text.size() - 13), "$EndElements\n");
  const ParsedMsh parsed = Parse(text, false);
  EXPECT_EQ(parsed.header, "4.1 0 8");
  EXPECT_EQ(parsed.sections, (std::vector<std::string>{"$MeshFormat", "$PhysicalNames", "$Entities",
                                                       "$Nodes", "$Elements"}));
  ExpectMatchesMesh(parsed, mesh);
}

TEST(WriteMsh, BinaryTwoHexesParsesBackToTheMesh) {
  const HexMesh mesh = testing::MakeTwoHexMesh();
  const std::string bytes = Write(mesh, MshEncoding::kBinary);
  EXPECT_EQ(bytes.rfind("$MeshFormat\n4.1 1 8\n", 0), 0u);
  const ParsedMsh parsed = Parse(bytes, true);
  EXPECT_EQ(parsed.header, "4.1 1 8");
  ExpectMatchesMesh(parsed, mesh);
}

TEST(WriteMsh, GridWithThreeMaterialsRoundTripsInBothEncodings) {
  const HexMesh mesh = testing::MakeGridMesh(
      {0, 0.5, 1.25, 2, 3.5}, {-1, 0, 1e-3, 2}, {10, 10.1, 11},
      [](int i, int j, int k) { return i < 2 ? 1 : (j + k) % 2 == 0 ? 3 : 7; },
      {{1, "iron"}, {3, "copper coil"}, {7, "air"}});
  for (MshEncoding e : {MshEncoding::kAscii, MshEncoding::kBinary}) {
    SCOPED_TRACE(e == MshEncoding::kAscii ? "ascii" : "binary");
    const ParsedMsh parsed = Parse(Write(mesh, e), e == MshEncoding::kBinary);
    ExpectMatchesMesh(parsed, mesh);
    // The volume entities' bounding boxes.
    for (const Entity& ent : parsed.entities) {
      if (ent.dim == 3 && ent.tag == 1) {
        EXPECT_EQ(ent.box, (std::array<double, 6>{0, -1, 10, 1.25, 2, 11}));
      }
    }
  }
}

// Big enough (> 100k nodes and hexes) that the ASCII sections are formatted in parallel
// blocks: the text must still parse back to the mesh, in order, with irregular doubles.
TEST(WriteMsh, BigGridRoundTripsInBothEncodings) {
  std::vector<double> xs, ys, zs;
  for (int i = 0; i <= 80; ++i) xs.push_back(i / 7.0);
  for (int i = 0; i <= 50; ++i) ys.push_back(-1.0 + i * 0.013);
  for (int i = 0; i <= 30; ++i) zs.push_back(1e3 + i / 3.0);
  const HexMesh mesh = testing::MakeGridMesh(
      xs, ys, zs, [](int i, int j, int k) { return (i + 2 * j + 3 * k) % 5 == 0 ? 2 : 1; }, {{1, "air"}, {2, "iron"}});
  ASSERT_GT(mesh.hex_count(), 100000u);
  for (MshEncoding e : {MshEncoding::kAscii, MshEncoding::kBinary}) {
    SCOPED_TRACE(e == MshEncoding::kAscii ? "ascii" : "binary");
    ExpectMatchesMesh(Parse(Write(mesh, e), e == MshEncoding::kBinary), mesh);
  }
}

TEST(WriteMsh, DoublesAreWrittenExactly) {
  HexMesh mesh = testing::MakeTwoHexMesh();
  mesh.xyz[0] = 0.1;
  mesh.xyz[1] = 1.0 / 3.0;
  mesh.xyz[2] = -2.5e-17;
  const ParsedMsh parsed = Parse(Write(mesh, MshEncoding::kAscii), false);
  EXPECT_EQ(parsed.nodes.at(1)[0], 0.1);
  EXPECT_EQ(parsed.nodes.at(1)[1], 1.0 / 3.0);
  EXPECT_EQ(parsed.nodes.at(1)[2], -2.5e-17);
}

TEST(WriteMsh, EmptyNamesGetDefaults) {
  HexMesh mesh = testing::MakeTwoHexMesh();
  mesh.regions[1].name.clear();
  mesh.boundary_tags[6].name = "say \"hi\"";
  const std::string text = Write(mesh, MshEncoding::kAscii);
  EXPECT_NE(text.find("\n3 2 \"material_2\"\n"), std::string::npos);
  EXPECT_NE(text.find("\n2 7 \"say 'hi'\"\n"), std::string::npos);
}

TEST(WriteMsh, EmptyMeshIsValid) {
  const ParsedMsh parsed = Parse(Write(HexMesh{}, MshEncoding::kAscii), false);
  EXPECT_TRUE(parsed.nodes.empty());
  EXPECT_TRUE(parsed.elements.empty());
}

TEST(WriteMsh, BrokenMeshesAreInternalErrors) {
  struct Case {
    const char* what;
    std::function<void(HexMesh&)> breaks;
    const char* message;
  };
  const std::vector<Case> cases = {
      {"node out of range", [](HexMesh& m) { m.hexes[13] = 12; }, "hex 1 uses node 12 of 12"},
      {"quad node out of range", [](HexMesh& m) { m.quads[3] = 99; }, "quad 0 uses node 99"},
      {"short connectivity", [](HexMesh& m) { m.hexes.pop_back(); }, "hex connectivity has 15 entries"},
      {"material without region", [](HexMesh& m) { m.hex_material[1] = 5; }, "hex 1 has material 5"},
      {"tag not listed", [](HexMesh& m) { m.quad_tag[4] = 70; }, "quad 4 has tag 70"},
      {"duplicate region", [](HexMesh& m) { m.regions[1].material = 1; }, "listed twice"},
      {"tag id 0", [](HexMesh& m) { m.boundary_tags[0].id = 0; }, "boundary tag id 0"},
      {"NaN coordinate", [](HexMesh& m) { m.xyz[7] = std::nan(""); }, "node 2 has a non-finite"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    HexMesh mesh = testing::MakeTwoHexMesh();
    c.breaks(mesh);
    std::ostringstream out;
    Status s = WriteMsh(out, mesh, MshEncoding::kAscii);
    ASSERT_FALSE(s.ok());
    EXPECT_EQ(s.error().code, ErrorCode::kInternal);
    EXPECT_NE(s.error().message.find(c.message), std::string::npos) << s.error().message;
    EXPECT_TRUE(out.str().empty()) << "nothing is written for a broken mesh";
  }
}

TEST(WriteMsh, FailedStreamIsAnError) {
  std::ostringstream out;
  out.setstate(std::ios::badbit);
  Status s = WriteMsh(out, testing::MakeTwoHexMesh(), MshEncoding::kBinary);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message, "output stream failed");
}

}  // namespace
}  // namespace hexmesh::io
