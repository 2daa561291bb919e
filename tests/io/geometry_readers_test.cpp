// The geometry readers on hand-written inputs: ASCII and binary STL (built here), OBJ,
// small DXF texts; and every failure mode they must name (truncation, empty, garbage).
// ezdxf-made DXF files and gmsh-made STL are checked by check_geometry_readers.py.
#include "io/geometry_readers.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include "core/check_surface.h"
#include "core/triangulate_polygon.h"

namespace hexmesh::io {
namespace {

bool Has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

double Volume(TriangleSurface s) {
  auto r = CheckSurface(s, {}, {});
  EXPECT_TRUE(r.ok()) << r.error().message;
  return r.ok() ? r->signed_volume : -1;
}

// A unit cube's 12 outward triangles (vertex v = x + 2y + 4z).
const int kCube[12][3] = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                          {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
double C(int v, int a) { return (v >> a) & 1 ? 1.0 : 0.0; }

std::string AsciiCubeStl(const std::string& name = "cube") {
  std::ostringstream o;
  o << "solid " << name << "\n";
  for (const auto& t : kCube) {
    o << "  facet normal 0 0 0\n    outer loop\n";
    for (int v : t) o << "      vertex " << C(v, 0) << " " << C(v, 1) << " " << C(v, 2) << "\n";
    o << "    endloop\n  endfacet\n";
  }
  o << "endsolid " << name << "\n";
  return o.str();
}

std::string BinaryCubeStl(const std::string& header_start = "binary", double scale = 1.0) {
  std::string b(80, ' ');
  std::memcpy(b.data(), header_start.data(), std::min<std::size_t>(header_start.size(), 80));
  const std::uint32_t n = 12;
  b.append(reinterpret_cast<const char*>(&n), 4);  // little-endian host (x86-64, arm64)
  for (const auto& t : kCube) {
    float f[12] = {0, 0, 0};
    for (int k = 0; k < 3; ++k)
      for (int a = 0; a < 3; ++a) f[3 + 3 * k + a] = static_cast<float>(C(t[k], a) * scale);
    b.append(reinterpret_cast<const char*>(f), sizeof f);
    b.append(2, '\0');
  }
  return b;
}

// ---- STL ----

TEST(ReadStl, AsciiCube) {
  auto r = ReadStl(AsciiCubeStl());
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->surface.triangle_count(), 12u);
  EXPECT_DOUBLE_EQ(Volume(r->surface), 1.0);
}

TEST(ReadStl, BinaryCube) {
  auto r = ReadStl(BinaryCubeStl("binary", 2.0));
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->surface.triangle_count(), 12u);
  EXPECT_DOUBLE_EQ(Volume(r->surface), 8.0);
}

TEST(ReadStl, BinaryWhoseHeaderStartsWithSolid) {
  auto r = ReadStl(BinaryCubeStl("solid exported by a CAD program"));
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->surface.triangle_count(), 12u);
}

TEST(ReadStl, TruncatedBinaryGivesExpectedAndActualSize) {
  std::string b = BinaryCubeStl("solid x");
  b.resize(b.size() - 7);
  auto r = ReadStl(b, "part.stl");
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(Has(r.error().message, "part.stl: truncated or corrupt binary STL")) << r.error().message;
  EXPECT_TRUE(Has(r.error().message, "684 bytes are expected, but the input has 677 bytes")) << r.error().message;
}

TEST(ReadStl, StreamAndFileForms) {
  std::istringstream in(BinaryCubeStl());
  auto r = ReadStl(in);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->surface.triangle_count(), 12u);
  auto f = ReadStlFile("/nonexistent/dir/part.stl");
  ASSERT_FALSE(f.ok());
  EXPECT_TRUE(Has(f.error().message, "cannot read '/nonexistent/dir/part.stl'")) << f.error().message;
}

TEST(ReadStl, NonFiniteBinaryVertexNamesTheTriangle) {
  std::string b = BinaryCubeStl();
  const float nan = std::nanf("");
  std::memcpy(b.data() + 84 + 5 * 50 + 12 + 4, &nan, 4);  // triangle 5, vertex 0, y
  auto r = ReadStl(b);
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(Has(r.error().message, "triangle 5: vertex 0 (0, NaN, 0) is not finite")) << r.error().message;
}

struct BadInput {
  std::string name, data, part;
};
void PrintTo(const BadInput& b, std::ostream* os) { *os << b.name; }
class ReadStlBad : public ::testing::TestWithParam<BadInput> {};
TEST_P(ReadStlBad, Names) {
  auto r = ReadStl(GetParam().data, "in.stl");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(Has(r.error().message, GetParam().part)) << r.error().message;
}
INSTANTIATE_TEST_SUITE_P(
    Inputs, ReadStlBad,
    ::testing::Values(
        BadInput{"empty", "", "in.stl: empty input"},
        BadInput{"garbage", "hello world, not a mesh", "too short for a binary STL"},
        BadInput{"long_garbage", std::string(300, 'x'), "truncated or corrupt binary STL"},
        BadInput{"bad_number", "solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 zero 0\n",
                 "line 5: vertex: invalid number 'zero'"},
        BadInput{"unterminated", "solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n",
                 "expected 'vertex' or 'endloop', found the end of the file"},
        BadInput{"no_facets", "solid a\nendsolid a\n", "ASCII STL with no facets"},
        BadInput{"two_vertex_loop", "solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nendloop\n",
                 "line 2: facet with 2 vertices"},
        BadInput{"infinite", "solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0 inf\n", "is not finite"},
        BadInput{"empty_binary", std::string(80, 'b') + std::string(4, '\0'), "binary STL with no triangles"}),
    [](const auto& info) { return info.param.name; });

TEST(ReadStl, OpenSurfaceIsCaughtByTheCheck) {
  std::string s = AsciiCubeStl();
  const std::size_t cut = s.find("  facet");  // remove the first facet
  s.erase(cut, s.find("  facet", cut + 1) - cut);
  auto r = ReadStl(s);
  ASSERT_TRUE(r.ok()) << r.error().message;
  auto c = CheckSurface(r->surface, {}, {});
  ASSERT_FALSE(c.ok());
  EXPECT_TRUE(Has(c.error().message, "not closed")) << c.error().message;
}

// ---- OBJ ----

std::string ObjCube(bool negative, bool quads) {
  std::ostringstream o;
  o << "# a cube\nmtllib x.mtl\no cube\n";
  for (int v = 0; v < 8; ++v) o << "v " << C(v, 0) << " " << C(v, 1) << " " << C(v, 2) << "\n";
  o << "vt 0 0\nvn 0 0 1\n";
  const auto ref = [&](int v) { return negative ? std::to_string(v - 8) : std::to_string(v + 1); };
  if (quads) {
    // Quads as pairs of the cube's triangles (a, b, c) + (a, c, d).
    for (int f = 0; f < 12; f += 2)
      o << "f " << ref(kCube[f][0]) << "/1/1 " << ref(kCube[f][1]) << "/1/1 " << ref(kCube[f][2]) << "/1/1 "
        << ref(kCube[f + 1][2]) << "/1/1\n";
  } else {
    for (const auto& t : kCube) o << "f " << ref(t[0]) << "//1 " << ref(t[1]) << " " << ref(t[2]) << "/1\n";
  }
  return o.str();
}

TEST(ReadObj, TrianglesQuadsAndNegativeIndices) {
  for (bool negative : {false, true})
    for (bool quads : {false, true}) {
      auto r = ReadObj(ObjCube(negative, quads));
      ASSERT_TRUE(r.ok()) << r.error().message;
      EXPECT_EQ(r->surface.triangle_count(), 12u);
      EXPECT_DOUBLE_EQ(Volume(r->surface), 1.0);
      EXPECT_TRUE(r->warnings.empty());
    }
}

TEST(ReadObj, ConcavePolygonIsEarClipped) {
  // An L-shaped prism: the L outline as one 6-gon on top and bottom, quads around.
  const double L[6][2] = {{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}};
  std::ostringstream o;
  for (int z = 0; z < 2; ++z)
    for (const auto& p : L) o << "v " << p[0] << " " << p[1] << " " << z << "\n";
  o << "f 6 5 4 3 2 1\n";   // bottom, facing -z
  o << "f 7 8 9 10 11 12\n";  // top
  for (int i = 0; i < 6; ++i) {
    const int j = (i + 1) % 6;
    o << "f " << i + 1 << " " << j + 1 << " " << j + 7 << " " << i + 7 << "\n";
  }
  o << "l 1 2\n";
  auto r = ReadObj(o.str());
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_DOUBLE_EQ(Volume(r->surface), 3.0);
  ASSERT_EQ(r->warnings.size(), 1u);
  EXPECT_TRUE(Has(r->warnings[0], "'l' x1")) << r->warnings[0];
}

TEST(ReadObj, LineContinuation) {
  auto r = ReadObj("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 \\\n 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n");
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_NEAR(Volume(r->surface), 1.0 / 6, 1e-15);
}

class ReadObjBad : public ::testing::TestWithParam<BadInput> {};
TEST_P(ReadObjBad, Names) {
  auto r = ReadObj(GetParam().data, "in.obj");
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(Has(r.error().message, GetParam().part)) << r.error().message;
}
INSTANTIATE_TEST_SUITE_P(
    Inputs, ReadObjBad,
    ::testing::Values(BadInput{"empty", "", "in.obj: no faces"},
                      BadInput{"garbage", "\x01\x02garbage\nmore", "no faces"},
                      BadInput{"index_out_of_range", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",
                               "line 4: face: vertex reference '4' is out of range (3 vertices so far)"},
                      BadInput{"negative_out_of_range", "v 0 0 0\nf -1 -2 -3\n", "line 2: face: vertex reference '-2'"},
                      BadInput{"zero_index", "v 0 0 0\nf 0 1 1\n", "invalid vertex reference '0'"},
                      BadInput{"bad_number", "v 0 0 x\n", "line 1: 'v': invalid number 'x'"},
                      BadInput{"nan", "v 0 0 nan\n", "is not finite"},
                      BadInput{"short_face", "v 0 0 0\nv 1 0 0\nf 1 2\n", "line 3: a face needs at least 3 vertices"},
                      BadInput{"short_vertex", "v 0 0\n", "'v' needs 3 coordinates"}),
    [](const auto& info) { return info.param.name; });

// ---- DXF (hand-written; ezdxf files in check_geometry_readers.py) ----

std::string Dxf(const std::string& header, const std::string& entities) {
  return "0\nSECTION\n2\nHEADER\n" + header + "0\nENDSEC\n0\nSECTION\n2\nENTITIES\n" + entities +
         "0\nENDSEC\n0\nEOF\n";
}

std::string Face(const double c[4][3], const std::string& layer = "BODY") {
  std::ostringstream o;
  o << "0\n3DFACE\n8\n" << layer << "\n";
  for (int k = 0; k < 4; ++k)
    for (int a = 0; a < 3; ++a) o << (10 * (a + 1) + k) << "\n" << c[k][a] << "\n";
  return o.str();
}

std::string CubeFaces(const std::string& layer, double size = 1) {
  std::string s;
  for (int f = 0; f < 12; f += 2) {
    double c[4][3];
    const int v[4] = {kCube[f][0], kCube[f][1], kCube[f][2], kCube[f + 1][2]};
    for (int k = 0; k < 4; ++k)
      for (int a = 0; a < 3; ++a) c[k][a] = C(v[k], a) * size;
    s += Face(c, layer);
  }
  return s;
}

TEST(ReadDxf, FaceCubeWithInsunitsAndLayers) {
  const std::string d = Dxf("9\n$INSUNITS\n70\n6\n", CubeFaces("BODY") + CubeFaces("OTHER", 2) +
                                                         "0\nTEXT\n8\nBODY\n1\nhello\n0\nTEXT\n8\nBODY\n1\nx\n");
  DxfOptions o;
  auto r = ReadDxf(d, o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->layers.size(), 2u);
  EXPECT_EQ(r->insunits, 6);
  EXPECT_DOUBLE_EQ(r->scale, 1000.0);  // m -> mm
  EXPECT_EQ(r->layers[0].name, "BODY");
  EXPECT_EQ(r->layers[0].entities, 6u);
  EXPECT_NEAR(Volume(r->layers[0].surface), 1e9, 1e-3);
  EXPECT_NEAR(Volume(r->layers[1].surface), 8e9, 1e-3);
  ASSERT_EQ(r->warnings.size(), 1u);
  EXPECT_EQ(r->warnings[0], "unsupported DXF entities ignored: TEXT x2");

  o.layer = "other";  // case-insensitive
  o.scale = 0.5;
  r = ReadDxf(d, o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->layers.size(), 1u);
  EXPECT_DOUBLE_EQ(Volume(r->layers[0].surface), 1.0);
  EXPECT_TRUE(r->warnings.empty());

  o.layer = "MISSING";
  r = ReadDxf(d, o);
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(Has(r.error().message, "no supported entity")) << r.error().message;
  EXPECT_TRUE(Has(r.error().message, "on layer 'MISSING'")) << r.error().message;
}

TEST(ReadDxf, LwPolylineWithThicknessAndBulge) {
  // A 2 x 1 rectangle whose right side is a half circle (bulge 1 from (2, 0) to (2, 1)),
  // at elevation 5, thickness 3: area 2 + pi / 8.
  const std::string e =
      "0\nLWPOLYLINE\n5\n2A\n8\nCOIL\n90\n4\n70\n1\n38\n5\n39\n3\n10\n0\n20\n0\n10\n2\n20\n0\n42\n1\n10\n2\n20\n1\n"
      "10\n0\n20\n1\n";
  DxfOptions o;
  o.chord_tolerance = 1e-4;
  auto r = ReadDxf(Dxf("", e), o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->layers.size(), 1u);
  const double exact = 3 * (2 + M_PI / 8);
  const double v = Volume(r->layers[0].surface);
  EXPECT_LE(v, exact);
  EXPECT_GE(v, exact - 3 * (M_PI / 2) * 1e-4);  // arc length x tolerance x height
  ASSERT_EQ(r->warnings.size(), 1u);
  EXPECT_TRUE(Has(r->warnings[0], "no $INSUNITS")) << r->warnings[0];
}

TEST(ReadDxf, CircleWithThicknessAlongX) {
  // Extrusion +X: the OCS z axis is world x; radius 2, thickness 4.
  const std::string e = "0\nCIRCLE\n8\nCORE\n10\n0\n20\n0\n30\n1\n40\n2\n39\n4\n210\n1\n220\n0\n230\n0\n";
  DxfOptions o;
  o.chord_tolerance = 1e-3;
  auto r = ReadDxf(Dxf("9\n$INSUNITS\n70\n4\n", e), o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  TriangleSurface s = r->layers[0].surface;
  auto c = CheckSurface(s, {}, {});
  ASSERT_TRUE(c.ok()) << c.error().message;
  const double exact = M_PI * 4 * 4;
  EXPECT_LE(c->signed_volume, exact);
  EXPECT_GE(c->signed_volume, exact - 4 * (2 * M_PI * 2) * 1e-3);
  EXPECT_NEAR(c->bbox_min.x(), 1.0, 1e-12);
  EXPECT_NEAR(c->bbox_max.x(), 5.0, 1e-12);
}

// A fine circle (4096 chords): the caps are ear-clipped shortest diagonal first, not as a
// fan of slivers, so CheckSurface stays fast (a fan took ~1 minute here).
TEST(ReadDxf, FineCylinderChecksQuickly) {
  const std::string e = "0\nCIRCLE\n8\nC\n10\n0\n20\n0\n30\n0\n40\n1000\n39\n5\n";
  DxfOptions o;
  o.chord_tolerance = 3e-4;  // 4056 chords
  auto r = ReadDxf(Dxf("", e), o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->layers[0].surface.triangle_count(), 4 * 4056u - 4);
  const double v = Volume(r->layers[0].surface);
  EXPECT_LE(v, 5 * M_PI * 1e6);
  EXPECT_GE(v, 5 * M_PI * 1e6 - 5 * 2 * M_PI * 1000 * 3e-4);
  EXPECT_EQ(r->warnings.size(), 1u);  // no $INSUNITS only
  // A tolerance that would need more than max_arc_segments chords: capped, with a warning.
  o.chord_tolerance = 1e-5;
  r = ReadDxf(Dxf("", e), o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->layers[0].surface.triangle_count(), 4 * 4096u - 4);
  ASSERT_EQ(r->warnings.size(), 2u);
  EXPECT_TRUE(Has(r->warnings[1], "more than 4096 chords")) << r->warnings[1];
}

std::string Lw(const std::vector<std::pair<double, double>>& pts, double thickness, const std::string& layer = "P") {
  std::ostringstream o;
  o << "0\nLWPOLYLINE\n8\n" << layer << "\n90\n" << pts.size() << "\n70\n1\n39\n" << thickness << "\n";
  for (const auto& [x, y] : pts) o << "10\n" << x << "\n20\n" << y << "\n";
  return o.str();
}

// Nested outlines with the same extrusion, elevation and thickness: even-odd holes. A 10 x 10
// plate with a 4 x 4 square hole holding a 2 x 2 island, and a circular hole (r = 1).
TEST(ReadDxf, NestedOutlinesAreHoles) {
  const std::string e = Lw({{0, 0}, {10, 0}, {10, 10}, {0, 10}}, 2) + Lw({{1, 1}, {1, 5}, {5, 5}, {5, 1}}, 2) +
                        Lw({{2, 2}, {4, 2}, {4, 4}, {2, 4}}, 2) +
                        "0\nCIRCLE\n8\nP\n10\n7.5\n20\n7.5\n30\n0\n40\n1\n39\n2\n" +
                        Lw({{20, 0}, {21, 0}, {21, 1}, {20, 1}}, 3);  // another thickness: its own body
  DxfOptions o;
  o.chord_tolerance = 1e-4;
  auto r = ReadDxf(Dxf("", e), o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->layers.size(), 1u);
  TriangleSurface s = r->layers[0].surface;
  auto c = CheckSurface(s, {}, {});
  ASSERT_TRUE(c.ok()) << c.error().message;
  const double exact = 2 * (100 - 16 + 4 - M_PI) + 3;
  EXPECT_GE(c->signed_volume, exact);  // the inscribed circle polygon cuts less
  EXPECT_LE(c->signed_volume, exact + 2 * 2 * M_PI * 1e-4);
}

// Many holes, several with the same rightmost x (their bridges must not cross), circles
// among them, and the outer outline given clockwise.
TEST(ReadDxf, GridOfHoles) {
  std::string e = Lw({{0, 0}, {0, 40}, {40, 40}, {40, 0}}, 1);
  double exact = 1600;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      const double x = 4 + 12 * i, y = 4 + 12 * j;
      if ((i + j) % 2 == 0) {
        e += Lw({{x, y}, {x + 8, y}, {x + 8, y + 8}, {x, y + 8}}, 1);
        exact -= 64;
      } else {
        std::ostringstream c;
        c << "0\nCIRCLE\n8\nP\n10\n" << x + 4 << "\n20\n" << y + 4 << "\n30\n0\n40\n3\n39\n1\n";
        e += c.str();
        exact -= M_PI * 9;
      }
    }
  DxfOptions o;
  o.chord_tolerance = 1e-3;
  auto r = ReadDxf(Dxf("", e), o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_TRUE(r->warnings.size() == 1) << r->warnings.back();  // no $INSUNITS only: no fan
  TriangleSurface s = r->layers[0].surface;
  auto c = CheckSurface(s, {}, {});
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_GE(c->signed_volume, exact);
  EXPECT_LE(c->signed_volume, exact + 4 * 2 * M_PI * 3 * 1e-3);
}

TEST(TriangulatePolygon, ConcaveWithCollinearPoints) {
  // A comb: concave, with collinear runs along the base.
  std::vector<Eigen::Vector2d> comb;
  for (int k = 0; k <= 10; ++k) comb.emplace_back(k, 0);
  for (int k = 10; k >= 0; --k) {
    comb.emplace_back(k, k % 2 ? 5.0 : 1.0);
  }
  std::vector<std::array<std::uint32_t, 3>> tris;
  ASSERT_TRUE(TriangulatePolygon(comb, tris));
  EXPECT_EQ(tris.size(), comb.size() - 2);
  double area = 0;
  for (const auto& t : tris) {
    const Eigen::Vector2d a = comb[t[0]], b = comb[t[1]], c = comb[t[2]];
    const double ar = 0.5 * ((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x());
    EXPECT_GE(ar, 0);  // counterclockwise like the polygon; collinear ones have zero area
    area += ar;
  }
  EXPECT_NEAR(area, PolygonSignedArea(comb), 1e-12);
  // A clockwise input gives clockwise triangles.
  std::vector<Eigen::Vector2d> cw(comb.rbegin(), comb.rend());
  tris.clear();
  ASSERT_TRUE(TriangulatePolygon(cw, tris));
  for (const auto& t : tris) {
    const Eigen::Vector2d a = cw[t[0]], b = cw[t[1]], c = cw[t[2]];
    EXPECT_LE((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x(), 0);
  }
  // A self-crossing bow tie (not simple: ear clipping does not detect every such case, the
  // surface check then does): still n - 2 triangles, no crash.
  std::vector<Eigen::Vector2d> bow = {{0, 0}, {2, 2}, {2, 0}, {0, 2}};
  tris.clear();
  TriangulatePolygon(bow, tris);
  EXPECT_EQ(tris.size(), 2u);
}

TEST(ReadDxf, PolyfaceTetrahedron) {
  std::ostringstream e;
  e << "0\nPOLYLINE\n8\nP\n66\n1\n70\n64\n71\n4\n72\n4\n";
  const double p[4][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  for (const auto& q : p) e << "0\nVERTEX\n8\nP\n10\n" << q[0] << "\n20\n" << q[1] << "\n30\n" << q[2] << "\n70\n192\n";
  const int f[4][3] = {{1, 3, 2}, {1, 2, 4}, {2, 3, 4}, {1, 4, -3}};
  for (const auto& t : f) e << "0\nVERTEX\n8\nP\n70\n128\n71\n" << t[0] << "\n72\n" << t[1] << "\n73\n" << t[2] << "\n";
  e << "0\nSEQEND\n";
  auto r = ReadDxf(Dxf("", e.str()), {});
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_NEAR(Volume(r->layers[0].surface), 1.0 / 6, 1e-15);
}

// A DXF with a BLOCKS section before its ENTITIES.
std::string DxfWithBlocks(const std::string& blocks, const std::string& entities) {
  return "0\nSECTION\n2\nBLOCKS\n" + blocks + "0\nENDSEC\n0\nSECTION\n2\nENTITIES\n" + entities +
         "0\nENDSEC\n0\nEOF\n";
}

std::string Block(const std::string& name, const std::string& base, const std::string& entities) {
  return "0\nBLOCK\n2\n" + name + "\n" + base + entities + "0\nENDBLK\n";
}

// Block U: the unit cube of 3DFACEs on layer 0 (so on the INSERT's layer); block W: U twice,
// the second 2 along x.
const std::string kUnitBlocks = Block("U", "10\n0\n20\n0\n30\n0\n", CubeFaces("0")) +
                                Block("W", "", "0\nINSERT\n2\nU\n0\nINSERT\n2\nU\n10\n2\n");

// A MESH entity on layer 0 with `n` vertices (on a line) and one triangle of the first three.
std::string ManyVertexMesh(int n) {
  std::string m = "0\nMESH\n8\n0\n92\n" + std::to_string(n) + "\n";
  for (int i = 0; i < n; ++i) m += "10\n" + std::to_string(i) + "\n20\n" + std::to_string(i * i % 7) + "\n30\n0\n";
  return m + "93\n4\n90\n3\n90\n0\n90\n1\n90\n2\n";
}

TEST(ReadDxf, BlocksNestedManyWaysAreReadOnce) {
  // B0 the unit cube; Bk two INSERTs of B(k-1), at 0 and 2^k along x: 2^12 cubes apart.
  std::string blocks = Block("B0", "", CubeFaces("0"));
  for (int k = 1; k <= 12; ++k)
    blocks += Block("B" + std::to_string(k), "",
                    "0\nINSERT\n2\nB" + std::to_string(k - 1) + "\n0\nINSERT\n2\nB" + std::to_string(k - 1) +
                        "\n10\n" + std::to_string(1 << k) + "\n");
  auto r = ReadDxf(DxfWithBlocks(blocks, "0\nINSERT\n8\nA\n2\nB12\n"), {});
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->layers.size(), 1u);
  EXPECT_EQ(r->layers[0].surface.triangle_count(), 12u << 12);
  EXPECT_NEAR(Volume(r->layers[0].surface), 1 << 12, 1e-9);
  // Four INSERTs of the block below, 16 deep, of nothing but LINEs: 4^16 reads if each
  // INSERT read its block again; once per block, it ends at once, saying what it found.
  blocks = Block("E0", "", "0\nLINE\n10\n0\n11\n1\n");
  for (int k = 1; k < 16; ++k) {
    std::string four;
    for (int j = 0; j < 4; ++j) four += "0\nINSERT\n2\nE" + std::to_string(k - 1) + "\n";
    blocks += Block("E" + std::to_string(k), "", four);
  }
  r = ReadDxf(DxfWithBlocks(blocks, "0\nINSERT\n2\nE15\n"), {});
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(Has(r.error().message, "no supported entity")) << r.error().message;
  EXPECT_TRUE(Has(r.error().message, "found LINE x")) << r.error().message;
}

TEST(ReadDxf, InsertsThatPlaceNothingAreSkippedWithAWarning) {
  // Beside a body: an undefined block, a zero scale, no rows; and a block never inserted
  // whose base point is not a number (blocks are read only where inserted).
  const std::string blocks = kUnitBlocks + Block("BAD", "10\nabc\n", CubeFaces("0"));
  const std::string entities = CubeFaces("A") + "0\nINSERT\n5\n2B\n8\nA\n2\nNOPE\n" +
                               "0\nINSERT\n8\nA\n2\nU\n43\n0\n0\nINSERT\n8\nA\n2\nU\n71\n0\n";
  auto r = ReadDxf(DxfWithBlocks(blocks, entities), {});
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->layers.size(), 1u);
  EXPECT_NEAR(Volume(r->layers[0].surface), 1, 1e-12);
  std::string all;
  for (const std::string& w : r->warnings) all += w + "\n";
  EXPECT_TRUE(Has(all, "INSERT entity (handle 2B, line")) << all;
  EXPECT_TRUE(Has(all, "block 'NOPE' is not defined in the BLOCKS section: skipped")) << all;
  EXPECT_TRUE(Has(all, "a scale factor (41/42/43) is zero: 1, 1, 0: skipped")) << all;
  EXPECT_TRUE(Has(all, "MINSERT of 1 columns x 0 rows: skipped")) << all;
  // Inserted, the bad base point is an error naming the block's line.
  r = ReadDxf(DxfWithBlocks(blocks, "0\nINSERT\n2\nBAD\n"), {});
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(Has(r.error().message, "BLOCK entity")) << r.error().message;
  EXPECT_TRUE(Has(r.error().message, "invalid or non-finite number 'abc'")) << r.error().message;
}

TEST(ReadDxf, InsertsPlaceBlocksScaledTurnedMirroredAndInGrids) {
  // On layer A: U scaled (2, -3, 0.5) (mirrored: volume 3, its triangles turned so the
  // surface stays outward), turned 90 degrees, at (10, 0, 0); a MINSERT of 3 columns x 2 rows
  // of U 5 and 7 apart. On B: W at (0, 0, 20), so U twice. On C a cube of 3DFACEs. The
  // layer filter then keeps only B.
  const std::string entities =
      "0\nINSERT\n8\nA\n2\nU\n10\n10\n20\n0\n30\n0\n41\n2\n42\n-3\n43\n0.5\n50\n90\n"
      "0\nINSERT\n8\nA\n2\nu\n10\n0\n20\n100\n70\n3\n71\n2\n44\n5\n45\n7\n"
      "0\nINSERT\n8\nB\n2\nW\n30\n20\n" + CubeFaces("C");
  auto r = ReadDxf(DxfWithBlocks(kUnitBlocks, entities), {});
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->layers.size(), 3u);
  EXPECT_EQ(r->layers[0].name, "A");
  EXPECT_EQ(r->layers[1].name, "B");
  EXPECT_NEAR(Volume(r->layers[0].surface), 3 + 6, 1e-12);  // positive: outward
  EXPECT_NEAR(Volume(r->layers[1].surface), 2, 1e-12);
  EXPECT_EQ(r->layers[0].surface.triangle_count(), 7u * 12);
  // The scaled copy: (x, y, z) -> (2x, -3y, z/2) turned 90 degrees -> (3y, 2x, z/2) + (10, 0, 0).
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (std::size_t v = 0; v < 8; ++v) {
    lo = lo.cwiseMin(r->layers[0].surface.vertex(v));
    hi = hi.cwiseMax(r->layers[0].surface.vertex(v));
  }
  EXPECT_LT((lo - Eigen::Vector3d(10, 0, 0)).norm(), 1e-12) << lo.transpose();
  EXPECT_LT((hi - Eigen::Vector3d(13, 2, 0.5)).norm(), 1e-12) << hi.transpose();
  // The grid's last copy: column 2, row 1 -> (10, 107, 0).
  const std::size_t last = r->layers[0].surface.vertex_count() - 8;
  lo = Eigen::Vector3d::Constant(1e300);
  for (std::size_t v = last; v < last + 8; ++v) lo = lo.cwiseMin(r->layers[0].surface.vertex(v));
  EXPECT_LT((lo - Eigen::Vector3d(10, 107, 0)).norm(), 1e-12) << lo.transpose();

  DxfOptions only_b;
  only_b.layer = "b";
  r = ReadDxf(DxfWithBlocks(kUnitBlocks, entities), only_b);
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->layers.size(), 1u);
  EXPECT_NEAR(Volume(r->layers[0].surface), 2, 1e-12);
}

TEST(ReadDxf, MalformedUnsupportedEntityIsCountedNotAnError) {
  const std::string d = Dxf("", CubeFaces("A") + "0\nTEXT\n39\nabc\n210\n0\n220\n0\n230\n0\n");
  auto r = ReadDxf(d, {});
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->warnings.size(), 2u);
  EXPECT_EQ(r->warnings[1], "unsupported DXF entities ignored: TEXT x1");
}

class ReadDxfBad : public ::testing::TestWithParam<BadInput> {};
TEST_P(ReadDxfBad, Names) {
  auto r = ReadDxf(GetParam().data, {}, "in.dxf");
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(Has(r.error().message, GetParam().part)) << r.error().message;
}
INSTANTIATE_TEST_SUITE_P(
    Inputs, ReadDxfBad,
    ::testing::Values(
        BadInput{"empty", "", "in.dxf: empty input"},
        BadInput{"garbage", "hello\nworld\n", "line 1: expected a DXF group code, found 'hello'"},
        BadInput{"odd_lines", "0\nSECTION\n2\n", "line 3: group code 2 has no value line"},
        BadInput{"no_entities", "0\nSECTION\n2\nHEADER\n0\nENDSEC\n0\nEOF\n", "no ENTITIES section"},
        BadInput{"only_unsupported", Dxf("", "0\nLINE\n10\n0\n20\n0\n11\n1\n21\n1\n0\nCIRCLE\n40\n1\n"),
                 "no supported entity (3DFACE"},
        BadInput{"bad_number", Dxf("", "0\n3DFACE\n5\nFF\n10\nabc\n"),
                 "3DFACE entity (handle FF, line 11): line 15: group 10: invalid or non-finite number 'abc'"},
        BadInput{"nan", Dxf("", "0\n3DFACE\n10\nnan\n"), "invalid or non-finite number 'nan'"},
        BadInput{"zero_radius", Dxf("", "0\nCIRCLE\n40\n0\n39\n1\n"), "the radius (40) must be > 0"},
        BadInput{"flat_outline", Dxf("", "0\nLWPOLYLINE\n70\n1\n39\n1\n10\n0\n20\n0\n10\n1\n20\n0\n10\n2\n20\n0\n"),
                 "LWPOLYLINE entity (line 11): the outline encloses no area"},
        BadInput{"insert_undefined", DxfWithBlocks(kUnitBlocks, "0\nINSERT\n5\n1F\n2\nV\n"),
                 "INSERT entity (handle 1F, line 207): block 'V' is not defined in the BLOCKS section"},
        BadInput{"insert_unnamed", DxfWithBlocks(kUnitBlocks, "0\nINSERT\n10\n1\n"), "no block name (group 2)"},
        BadInput{"insert_itself", DxfWithBlocks(Block("L", "", "0\nINSERT\n2\nM\n") + Block("M", "", "0\nINSERT\n2\nL\n"),
                                                "0\nINSERT\n2\nL\n"),
                 "block 'L' inserts itself (through the blocks L > M)"},
        BadInput{"insert_zero_scale", DxfWithBlocks(kUnitBlocks, "0\nINSERT\n2\nU\n42\n0\n"),
                 "a scale factor (41/42/43) is zero"},
        BadInput{"insert_negative_rows", DxfWithBlocks(kUnitBlocks, "0\nINSERT\n2\nU\n71\n-1\n"),
                 "MINSERT of 1 columns x -1 rows"},
        BadInput{"insert_too_many_copies", DxfWithBlocks(kUnitBlocks, "0\nINSERT\n2\nU\n70\n1000\n71\n1000\n"),
                 "MINSERT of 1000 columns x 1000 rows: more than 100000 copies"},
        // 100,000 copies of W (24 triangles): 2.4M triangles, then 10 of those: over 20M, refused
        // before they are made.
        BadInput{"insert_too_many_triangles",
                 DxfWithBlocks(kUnitBlocks + Block("G", "", "0\nINSERT\n2\nW\n70\n1000\n71\n100\n"),
                               "0\nINSERT\n2\nG\n70\n10\n"),
                 "the INSERTs would make more than 20000000 triangles or 60000000 vertices (10 copies of 2400000 "
                 "triangles, 4800000 vertices of block 'G')"},
        // A MESH of one triangle and 1,000 vertices, 100,000 times: 100M vertices.
        BadInput{"insert_too_many_vertices", DxfWithBlocks(Block("V", "", ManyVertexMesh(1000)), "0\nINSERT\n2\nV\n70\n1000\n71\n100\n"),
                 "(100000 copies of 1 triangles, 1000 vertices of block 'V')"},
        BadInput{"insert_non_finite", DxfWithBlocks(kUnitBlocks, "0\nINSERT\n2\nU\n70\n3\n44\n1e308\n"),
                 "copy (column 2, row 0) of block 'U' lands outside the finite range"},
        BadInput{"binary_truncated", std::string("AutoCAD Binary DXF\r\n\x1a\0", 22) + std::string("\0\0SECT", 6),
                 "unterminated string"}),
    [](const auto& info) { return info.param.name; });

}  // namespace
}  // namespace hexmesh::io
