// WriteVtu: the XML header and the raw appended arrays, checked byte by byte.
#include <gtest/gtest.h>

#include <cstring>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "io/mesh_writers.h"
#include "tests/io/grid_mesh.h"

namespace hexmesh::io {
namespace {

struct Array {
  std::string type, name;
  int components = 1;
  std::uint64_t offset = 0;
};

std::vector<Array> DataArrays(const std::string& xml) {
  std::vector<Array> arrays;
  const std::regex tag(
      "<DataArray type=\"(\\w+)\" Name=\"(\\w+)\"(?: NumberOfComponents=\"(\\d+)\")? "
      "format=\"appended\" offset=\"(\\d+)\"/>");
  for (auto it = std::sregex_iterator(xml.begin(), xml.end(), tag); it != std::sregex_iterator();
       ++it) {
    Array a;
    a.type = (*it)[1];
    a.name = (*it)[2];
    a.components = (*it)[3].matched ? std::stoi((*it)[3]) : 1;
    a.offset = std::stoull((*it)[4]);
    arrays.push_back(a);
  }
  return arrays;
}

template <class T>
std::vector<T> Block(const std::string& data, std::uint64_t offset) {
  std::uint64_t bytes = 0;
  EXPECT_LE(offset + 8, data.size());
  std::memcpy(&bytes, data.data() + offset, 8);
  EXPECT_EQ(bytes % sizeof(T), 0u);
  EXPECT_LE(offset + 8 + bytes, data.size());
  std::vector<T> v(bytes / sizeof(T));
  std::memcpy(v.data(), data.data() + offset + 8, bytes);
  return v;
}

TEST(WriteVtu, TwoHexesHeaderAndAppendedArrays) {
  const HexMesh mesh = testing::MakeTwoHexMesh();
  const std::vector<double> sj = {1.0, 0.25};
  std::ostringstream out;
  Status s = WriteVtu(out, mesh, sj);
  ASSERT_TRUE(s.ok()) << s.error().message;
  const std::string file = out.str();

  const std::string start = "<AppendedData encoding=\"raw\">\n   _";
  const std::size_t at = file.find(start);
  ASSERT_NE(at, std::string::npos);
  const std::string xml = file.substr(0, at);
  EXPECT_EQ(xml.rfind("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" "
                      "byte_order=\"LittleEndian\" header_type=\"UInt64\">",
                      0),
            0u);
  EXPECT_NE(xml.find("<Piece NumberOfPoints=\"12\" NumberOfCells=\"2\">"), std::string::npos);

  const std::vector<Array> arrays = DataArrays(xml);
  ASSERT_EQ(arrays.size(), 6u);
  const std::vector<std::pair<std::string, std::string>> expected = {
      {"Float64", "Points"}, {"Int64", "connectivity"}, {"Int64", "offsets"},
      {"UInt8", "types"},    {"Int32", "material"},     {"Float64", "scaled_jacobian"}};
  for (std::size_t i = 0; i < arrays.size(); ++i) {
    EXPECT_EQ(arrays[i].type, expected[i].first);
    EXPECT_EQ(arrays[i].name, expected[i].second);
  }
  EXPECT_EQ(arrays[0].components, 3);

  const std::string tail = "\n  </AppendedData>\n</VTKFile>\n";
  ASSERT_EQ(file.substr(file.size() - tail.size()), tail);
  const std::string data =
      file.substr(at + start.size(), file.size() - tail.size() - at - start.size());
  // Blocks are back to back, in the order of the tags.
  std::uint64_t next = 0;
  const std::uint64_t sizes[] = {12 * 3 * 8, 16 * 8, 2 * 8, 2, 2 * 4, 2 * 8};
  for (std::size_t i = 0; i < arrays.size(); ++i) {
    EXPECT_EQ(arrays[i].offset, next) << arrays[i].name;
    next += 8 + sizes[i];
  }
  EXPECT_EQ(next, data.size());

  EXPECT_EQ(Block<double>(data, arrays[0].offset), mesh.xyz);
  const auto conn = Block<std::int64_t>(data, arrays[1].offset);
  ASSERT_EQ(conn.size(), 16u);
  for (std::size_t i = 0; i < 16; ++i) EXPECT_EQ(conn[i], mesh.hexes[i]);
  EXPECT_EQ(Block<std::int64_t>(data, arrays[2].offset), (std::vector<std::int64_t>{8, 16}));
  EXPECT_EQ(Block<std::uint8_t>(data, arrays[3].offset), (std::vector<std::uint8_t>{12, 12}));
  EXPECT_EQ(Block<std::int32_t>(data, arrays[4].offset), (std::vector<std::int32_t>{1, 2}));
  EXPECT_EQ(Block<double>(data, arrays[5].offset), sj);
}

TEST(WriteVtu, LargerGridArraysHaveOneEntryPerHex) {
  const HexMesh mesh = testing::MakeGridMesh(
      {0, 1, 2, 3, 4, 5}, {0, 1, 2, 3}, {0, 2, 4, 6, 8}, [](int i, int, int) { return 1 + i % 3; },
      {});
  std::vector<double> sj(mesh.hex_count(), 1.0);
  std::ostringstream out;
  ASSERT_TRUE(WriteVtu(out, mesh, sj).ok());
  const std::string file = out.str();
  EXPECT_NE(file.find("NumberOfPoints=\"120\" NumberOfCells=\"60\""), std::string::npos);
  // The large arrays go through the chunked path: check the offsets' last value.
  const std::size_t at = file.find("   _") + 4;
  const auto arrays = DataArrays(file.substr(0, at));
  ASSERT_EQ(arrays.size(), 6u);
  const std::string data = file.substr(at);
  const auto offsets = Block<std::int64_t>(data, arrays[2].offset);
  ASSERT_EQ(offsets.size(), 60u);
  EXPECT_EQ(offsets.back(), 480);
}

TEST(WriteVtu, ScaledJacobianOfTheWrongSizeIsRejected) {
  std::ostringstream out;
  Status s = WriteVtu(out, testing::MakeTwoHexMesh(), {1.0});
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(s.error().message.find("1 values for 2 hexes"), std::string::npos);
  EXPECT_TRUE(out.str().empty());
}

TEST(WriteVtu, BrokenMeshIsAnInternalError) {
  HexMesh mesh = testing::MakeTwoHexMesh();
  mesh.hexes[0] = 1000;
  std::ostringstream out;
  Status s = WriteVtu(out, mesh, {1.0, 1.0});
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, ErrorCode::kInternal);
}

}  // namespace
}  // namespace hexmesh::io
