// Unit tests of the conversion layer: JSON -> MeshRequest -> Model, DRM round trips, the
// quality report and the error -> gRPC status mapping.
#include <cctype>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <ostream>
#include <sstream>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "convert/grpc_status.h"
#include "convert/json.h"
#include "convert/model_from_proto.h"
#include "convert/quality_to_proto.h"
#include "core/pipeline.h"

namespace hexmesh::convert {
namespace {

constexpr const char* kEcore = R"({"name": "e-core over a plate",
 "domain": {"box": {"min": {"x": -120, "y": -120, "z": -80}, "max": {"x": 120, "y": 120, "z": 120}}, "material": 1, "name": "air"},
 "bodies": [
  {"name": "ferrite", "material": 2, "box": {"min": {"x": -40, "y": -30, "z": 20}, "max": {"x": 40, "y": 30, "z": 80}}},
  {"name": "coil", "material": 3, "prism": {"axis": "Z", "low": 20, "high": 65, "outline": [{"u": -25, "v": -36}, {"u": 25, "v": -36}, {"u": 25, "v": 36}, {"u": -25, "v": 36}]}},
  {"name": "ferrite", "material": 2, "box": {"min": {"x": -10, "y": -30, "z": 20}, "max": {"x": 10, "y": 30, "z": 80}}}],
 "density": {"baseSize": 12, "bubbles": [{"center": {"x": 0, "y": 0, "z": 10}, "radius": 30, "size": 2}], "vertexBubbles": {"radius": 6, "size": 1}, "maxElements": 20000000}})";

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Replaces the first occurrence of `from` in kEcore by `to`.
std::string Ecore(const std::string& from, const std::string& to) {
  std::string s = kEcore;
  const std::size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

// The coil of kEcore (bodies[1]), to be replaced by other shapes.
constexpr const char* kCoilPrism =
    R"("prism": {"axis": "Z", "low": 20, "high": 65, "outline": [{"u": -25, "v": -36}, {"u": 25, "v": -36}, {"u": 25, "v": 36}, {"u": -25, "v": 36}]})";

// kEcore with the coil's shape replaced by `shape` (e.g. "\"cylinder\": {...}").
std::string WithCoil(const std::string& shape) { return Ecore(kCoilPrism, shape); }

std::string Base64(std::string_view bytes) {
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = (static_cast<unsigned char>(bytes[i]) << 16) | (static_cast<unsigned char>(bytes[i + 1]) << 8) |
                       static_cast<unsigned char>(bytes[i + 2]);
    for (int k = 3; k >= 0; --k) out += kAlphabet[(v >> (6 * k)) & 63];
  }
  if (i + 1 == bytes.size()) {
    const unsigned v = static_cast<unsigned char>(bytes[i]) << 16;
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += "==";
  } else if (i + 2 == bytes.size()) {
    const unsigned v = (static_cast<unsigned char>(bytes[i]) << 16) | (static_cast<unsigned char>(bytes[i + 1]) << 8);
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += '=';
  }
  return out;
}

// A tetrahedron with corners 0, s e_x, s e_y, s e_z, outward, as flat arrays.
const double kTetVertices[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
const std::uint32_t kTetTriangles[12] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};

std::string TetSurfaceJson() {
  return R"("surface": {"vertices": [0, 0, 0, 10, 0, 0, 0, 10, 0, 0, 0, 10], "triangles": [0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3]})";
}

void PutU32(std::string& s, std::uint32_t v) {
  for (int k = 0; k < 4; ++k) s += static_cast<char>((v >> (8 * k)) & 0xff);
}
void PutF32(std::string& s, float f) {
  std::uint32_t v;
  std::memcpy(&v, &f, 4);
  PutU32(s, v);
}

// The tetrahedron as a binary STL (normals zero: readers take the vertex order).
std::string TetBinaryStl() {
  std::string s(80, ' ');
  PutU32(s, 4);
  for (int t = 0; t < 4; ++t) {
    for (int k = 0; k < 3; ++k) PutF32(s, 0.0f);
    for (int c = 0; c < 3; ++c)
      for (int a = 0; a < 3; ++a) PutF32(s, static_cast<float>(kTetVertices[3 * kTetTriangles[3 * t + c] + a]));
    s += std::string(2, '\0');
  }
  return s;
}

std::string TetAsciiStl() {
  std::ostringstream o;
  o << "solid tet\n";
  for (int t = 0; t < 4; ++t) {
    o << " facet normal 0 0 0\n  outer loop\n";
    for (int c = 0; c < 3; ++c) {
      const double* v = &kTetVertices[3 * kTetTriangles[3 * t + c]];
      o << "   vertex " << v[0] << " " << v[1] << " " << v[2] << "\n";
    }
    o << "  endloop\n endfacet\n";
  }
  o << "endsolid tet\n";
  return o.str();
}

std::string TetObj() {
  return "# a tetrahedron\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\nl 1 2\n";
}

std::string Dxf(const std::string& entities) {
  return "0\nSECTION\n2\nHEADER\n9\n$INSUNITS\n70\n4\n0\nENDSEC\n0\nSECTION\n2\nENTITIES\n" + entities +
         "0\nENDSEC\n0\nEOF\n";
}

// A closed LWPOLYLINE square [u0, u0 + size]^2 with thickness 10 on `layer` (a box body).
std::string DxfSquare(const std::string& layer, double u0, double size) {
  std::ostringstream o;
  o << "0\nLWPOLYLINE\n8\n" << layer << "\n90\n4\n70\n1\n38\n0\n39\n10\n";
  const double c[4][2] = {{u0, u0}, {u0 + size, u0}, {u0 + size, u0 + size}, {u0, u0 + size}};
  for (const auto& p : c) o << "10\n" << p[0] << "\n20\n" << p[1] << "\n";
  return o.str();
}

// Two layers, COIL and PLATE, and a TEXT (unsupported: a warning).
std::string TwoLayerDxf() {
  return Dxf(DxfSquare("COIL", 0, 10) + DxfSquare("PLATE", 20, 5) + "0\nTEXT\n8\nCOIL\n1\nlabel\n");
}

std::string FileJson(const std::string& format, const std::string& path, std::string_view data,
                     const std::string& extra = "") {
  std::string s = "\"file\": {\"format\": \"" + format + "\"";
  if (!path.empty()) s += ", \"path\": \"" + path + "\"";
  if (!data.empty()) s += ", \"data\": \"" + Base64(data) + "\"";
  return s + extra + "}";
}

double SignedVolume(const TriangleSurface& t) {
  double v = 0;
  for (std::size_t i = 0; i < t.triangle_count(); ++i) {
    const Eigen::Vector3d a = t.vertex(t.triangles[3 * i]), b = t.vertex(t.triangles[3 * i + 1]),
                          c = t.vertex(t.triangles[3 * i + 2]);
    v += a.dot(b.cross(c)) / 6.0;
  }
  return v;
}

struct Converted {
  Model model;
  std::vector<std::string> warnings;
};

Converted Convert(const std::string& json) {
  auto request = ParseMeshRequestJson(json);
  EXPECT_TRUE(request.ok()) << request.error().message;
  if (!request.ok()) return {};
  Converted out;
  auto model = ModelFromProto(*request, &out.warnings);
  EXPECT_TRUE(model.ok()) << model.error().message;
  if (model.ok()) out.model = std::move(*model);
  return out;
}

const SurfaceSolid* CoilSurface(const Converted& c) {
  if (c.model.bodies.size() != 3) return nullptr;
  return std::get_if<SurfaceSolid>(&c.model.bodies[1].shape);
}

TEST(ParseMeshRequestJson, EcoreExampleParses) {
  auto request = ParseMeshRequestJson(kEcore);
  ASSERT_TRUE(request.ok()) << request.error().message;
  EXPECT_EQ(request->name(), "e-core over a plate");
  EXPECT_EQ(request->bodies_size(), 3);
  EXPECT_EQ(request->bodies(1).prism().axis(), v1::Prism::Z);
  EXPECT_EQ(request->density().max_elements(), 20000000u);
  EXPECT_EQ(request->density().base_size(), 12.0);

  auto model = ModelFromProto(*request);
  ASSERT_TRUE(model.ok()) << model.error().message;
  EXPECT_EQ(model->name, "e-core over a plate");
  EXPECT_EQ(model->domain.material, 1);
  EXPECT_EQ(model->domain.name, "air");
  EXPECT_EQ(model->domain.box.min, Eigen::Vector3d(-120, -120, -80));
  EXPECT_EQ(model->domain.box.max, Eigen::Vector3d(120, 120, 120));
  ASSERT_EQ(model->bodies.size(), 3u);
  EXPECT_EQ(model->bodies[0].name, "ferrite");
  EXPECT_EQ(model->bodies[0].material, 2);
  ASSERT_TRUE(std::holds_alternative<Box>(model->bodies[0].shape));
  EXPECT_EQ(std::get<Box>(model->bodies[0].shape).max, Eigen::Vector3d(40, 30, 80));
  ASSERT_TRUE(std::holds_alternative<Prism>(model->bodies[1].shape));
  const Prism& coil = std::get<Prism>(model->bodies[1].shape);
  EXPECT_EQ(coil.axis, Axis::kZ);
  EXPECT_EQ(coil.low, 20.0);
  EXPECT_EQ(coil.high, 65.0);
  ASSERT_EQ(coil.outline.size(), 4u);
  EXPECT_EQ(coil.outline[2], Eigen::Vector2d(25, 36));
  EXPECT_EQ(model->density.base_size, 12.0);
  ASSERT_EQ(model->density.bubbles.size(), 1u);
  EXPECT_EQ(model->density.bubbles[0].center, Eigen::Vector3d(0, 0, 10));
  EXPECT_EQ(model->density.bubbles[0].radius, 30.0);
  EXPECT_EQ(model->density.bubbles[0].size, 2.0);
  EXPECT_EQ(model->density.vertex_bubbles.radius, 6.0);
  EXPECT_EQ(model->density.vertex_bubbles.size, 1.0);
  EXPECT_EQ(model->density.max_elements, 20000000u);
  EXPECT_EQ(model->density.curvature_size, 0.0);  // absent: off
}

TEST(ParseMeshRequestJson, ExampleFilesParseAndConvert) {
  for (const char* name : {"ecore.json", "plate_hole.json"}) {
    const std::string text = ReadFile(std::string(HEXMESH_EXAMPLES_DIR) + "/" + name);
    ASSERT_FALSE(text.empty()) << name;
    auto request = ParseMeshRequestJson(text);
    ASSERT_TRUE(request.ok()) << name << ": " << request.error().message;
    auto model = ModelFromProto(*request);
    ASSERT_TRUE(model.ok()) << name << ": " << model.error().message;
    const Status valid = ValidateModel(*model);  // the core's semantic checks
    EXPECT_TRUE(valid.ok()) << name << ": " << valid.error().message;
  }
}

TEST(ParseMeshRequestJson, ExampleFileIsTheDocumentedRequest) {
  auto file = ParseMeshRequestJson(ReadFile(std::string(HEXMESH_EXAMPLES_DIR) + "/ecore.json"));
  auto inline_request = ParseMeshRequestJson(kEcore);
  ASSERT_TRUE(file.ok() && inline_request.ok());
  EXPECT_EQ(file->SerializeAsString(), inline_request->SerializeAsString());
}

TEST(ParseMeshRequestJson, SixtyFourBitIntegersAsNumberOrString) {
  for (const char* value : {"20000000", "\"20000000\"", "2e7"}) {
    auto request = ParseMeshRequestJson(Ecore("\"maxElements\": 20000000", std::string("\"maxElements\": ") + value));
    ASSERT_TRUE(request.ok()) << value << ": " << request.error().message;
    EXPECT_EQ(request->density().max_elements(), 20000000u) << value;
  }
}

TEST(ParseMeshRequestJson, CurvatureSizeReachesTheModel) {
  Converted c = Convert(Ecore("\"maxElements\": 20000000", "\"maxElements\": 20000000, \"curvatureSize\": 0.15"));
  EXPECT_EQ(c.model.density.curvature_size, 0.15);
  EXPECT_TRUE(ValidateModel(c.model).ok());
  c = Convert(Ecore("\"maxElements\": 20000000", "\"maxElements\": 20000000, \"curvatureSize\": 2"));
  const Status s = ValidateModel(c.model);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("density.curvatureSize"), std::string::npos) << s.error().message;
}

TEST(ParseMeshRequestJson, SnakeCaseNamesAccepted) {
  auto request = ParseMeshRequestJson(Ecore("\"baseSize\"", "\"base_size\""));
  ASSERT_TRUE(request.ok()) << request.error().message;
  EXPECT_EQ(request->density().base_size(), 12.0);
}

TEST(ImproveOptionsFromProto, TheRequestsTargetOrTheDefault) {
  ImproveOptions defaults;
  defaults.target_min_sj = 0.35;
  defaults.max_sweeps = 7;
  struct Case {
    const char* quality;  // JSON of MeshRequest.quality, or "" for none
    bool ok;
    double target;        // when ok
  };
  const Case cases[] = {
      {"", true, 0.35},                           // unset: the default
      {R"("quality": {})", true, 0.35},           // 0: the default
      {R"("quality": {"targetMinSj": 0.45})", true, 0.45},
      {R"("quality": {"target_min_sj": 0.6})", true, 0.6},
      {R"("quality": {"targetMinSj": 0.05})", true, 0.05},
      {R"("quality": {"targetMinSj": 0.61})", false, 0},
      {R"("quality": {"targetMinSj": 0.01})", false, 0},
      {R"("quality": {"targetMinSj": -0.5})", false, 0},
      {R"("quality": {"targetMinSj": "NaN"})", false, 0},
      {R"("quality": {"targetMinSj": "Infinity"})", false, 0},
  };
  for (const Case& c : cases) {
    const std::string json = *c.quality == 0 ? Ecore("", "") : Ecore("\"name\": \"e-core over a plate\",", std::string("\"name\": \"e-core over a plate\", ") + c.quality + ",");
    auto request = ParseMeshRequestJson(json);
    ASSERT_TRUE(request.ok()) << c.quality << ": " << request.error().message;
    auto options = ImproveOptionsFromProto(*request, defaults);
    ASSERT_EQ(options.ok(), c.ok) << c.quality;
    if (c.ok) {
      EXPECT_EQ(options->target_min_sj, c.target) << c.quality;
      EXPECT_EQ(options->max_sweeps, 7) << "the other options are the caller's";
    } else {
      EXPECT_EQ(options.error().code, ErrorCode::kInvalidArgument);
      EXPECT_NE(options.error().message.find("quality.targetMinSj"), std::string::npos) << options.error().message;
      EXPECT_EQ(ToGrpcStatus(options.error()).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    }
  }
}

TEST(ImproveOptionsFromProto, ThePolishAndItsTargetOrTheDefaults) {
  ImproveOptions defaults;
  defaults.target_min_sj = 0.35;
  defaults.polish_target = 0.5;
  defaults.polish = Polish::kWithCurvedSurfaces;
  struct Case {
    const char* quality;  // JSON of MeshRequest.quality
    Polish polish;        // when the request is accepted
    double polish_target;
    const char* error;    // the field the message names, or nullptr: accepted
  };
  const Case cases[] = {
      {R"({})", Polish::kWithCurvedSurfaces, 0.5, nullptr},
      {R"({"polish": "POLISH_DEFAULT"})", Polish::kWithCurvedSurfaces, 0.5, nullptr},
      {R"({"polish": "POLISH_OFF"})", Polish::kOff, 0.5, nullptr},
      {R"({"polish": "POLISH_ALWAYS"})", Polish::kAlways, 0.5, nullptr},
      {R"({"polish": "POLISH_ALWAYS", "polishTargetMinSj": 0.55})", Polish::kAlways, 0.55, nullptr},
      {R"({"targetMinSj": 0.45, "polishTargetMinSj": 0.46})", Polish::kWithCurvedSurfaces, 0.46, nullptr},
      // Not above the target: the polish would do nothing.
      {R"({"targetMinSj": 0.45, "polishTargetMinSj": 0.45})", Polish::kOff, 0, "quality.polishTargetMinSj"},
      {R"({"polishTargetMinSj": 0.3})", Polish::kOff, 0, "quality.polishTargetMinSj"},
      // ... unless the polish is off.
      {R"({"polish": "POLISH_OFF", "polishTargetMinSj": 0.3})", Polish::kOff, 0.3, nullptr},
      {R"({"polishTargetMinSj": 0.7})", Polish::kOff, 0, "quality.polishTargetMinSj"},
      {R"({"polishTargetMinSj": "NaN"})", Polish::kOff, 0, "quality.polishTargetMinSj"},
      {R"({"polish": 7})", Polish::kOff, 0, "quality.polish"},
      // Asked for, with the default polish target not above the target: it could not run.
      {R"({"polish": "POLISH_ALWAYS", "targetMinSj": 0.55})", Polish::kOff, 0, "quality.polishTargetMinSj"},
      {R"({"polish": "POLISH_ALWAYS", "targetMinSj": 0.55, "polishTargetMinSj": 0.6})", Polish::kAlways, 0.6, nullptr},
      // Not asked for: the default polish just does not apply.
      {R"({"targetMinSj": 0.55})", Polish::kWithCurvedSurfaces, 0.5, nullptr},
  };
  for (const Case& c : cases) {
    const std::string json = Ecore("\"name\": \"e-core over a plate\",",
                                   std::string("\"name\": \"e-core over a plate\", \"quality\": ") + c.quality + ",");
    auto request = ParseMeshRequestJson(json);
    ASSERT_TRUE(request.ok()) << c.quality << ": " << request.error().message;
    auto options = ImproveOptionsFromProto(*request, defaults);
    ASSERT_EQ(options.ok(), c.error == nullptr) << c.quality;
    if (options.ok()) {
      EXPECT_EQ(options->polish, c.polish) << c.quality;
      EXPECT_EQ(options->polish_target, c.polish_target) << c.quality;
    } else {
      EXPECT_EQ(options.error().code, ErrorCode::kInvalidArgument);
      EXPECT_EQ(options.error().message.rfind(std::string(c.error) + ":", 0), 0u) << options.error().message;
    }
  }
}

// ---- the shapes of issue 4: accepted and converted ----

TEST(NewShapes, PrismBulgeIsKeptAndAllZeroLeavesItEmpty) {
  Converted c = Convert(Ecore("{\"u\": 25, \"v\": -36}", "{\"u\": 25, \"v\": -36, \"bulge\": 0.4142}"));
  ASSERT_EQ(c.model.bodies.size(), 3u);
  const Prism& coil = std::get<Prism>(c.model.bodies[1].shape);
  ASSERT_EQ(coil.bulge.size(), 4u);
  EXPECT_EQ(coil.bulge, (std::vector<double>{0, 0.4142, 0, 0}));
  EXPECT_TRUE(ValidateModel(c.model).ok());

  c = Convert(Ecore("{\"u\": 25, \"v\": -36}", "{\"u\": 25, \"v\": -36, \"bulge\": 0}"));
  ASSERT_EQ(c.model.bodies.size(), 3u);
  EXPECT_TRUE(std::get<Prism>(c.model.bodies[1].shape).bulge.empty());
}

TEST(NewShapes, SlantedPrismOutlineIsAccepted) {
  Converted c = Convert(Ecore("{\"u\": 25, \"v\": 36}", "{\"u\": 10, \"v\": 36}"));
  ASSERT_EQ(c.model.bodies.size(), 3u);
  const Status valid = ValidateModel(c.model);
  EXPECT_TRUE(valid.ok()) << valid.error().message;
}

TEST(NewShapes, Cylinder) {
  Converted c = Convert(WithCoil(
      R"("cylinder": {"base": {"x": 1, "y": 2, "z": 20}, "axis": {"x": 0, "y": 30, "z": 40}, "radius": 7.5})"));
  ASSERT_EQ(c.model.bodies.size(), 3u);
  const Cylinder* cyl = std::get_if<Cylinder>(&c.model.bodies[1].shape);
  ASSERT_NE(cyl, nullptr);
  EXPECT_EQ(cyl->base, Eigen::Vector3d(1, 2, 20));
  EXPECT_EQ(cyl->axis, Eigen::Vector3d(0, 30, 40));
  EXPECT_EQ(cyl->radius, 7.5);
  EXPECT_EQ(c.model.bodies[1].name, "coil");
  EXPECT_EQ(c.model.bodies[1].material, 3);
  EXPECT_TRUE(c.warnings.empty());
  const Status valid = ValidateModel(c.model);
  EXPECT_TRUE(valid.ok()) << valid.error().message;
}

TEST(NewShapes, InlineSurface) {
  Converted c = Convert(WithCoil(TetSurfaceJson()));
  const SurfaceSolid* s = CoilSurface(c);
  ASSERT_NE(s, nullptr);
  EXPECT_EQ(s->source, "inline surface");
  EXPECT_EQ(s->surface.vertex_count(), 4u);
  EXPECT_EQ(s->surface.triangle_count(), 4u);
  EXPECT_EQ(s->surface.vertex(3), Eigen::Vector3d(0, 0, 10));
  EXPECT_NEAR(SignedVolume(s->surface), 1000.0 / 6.0, 1e-9);
  EXPECT_TRUE(ValidateModel(c.model).ok());
}

// Every file format, from the bytes in `data` (base64 in JSON); `path` only names it.
TEST(NewShapes, FilesOfEachFormat) {
  struct FileCase {
    const char* format;
    std::string data;
    std::string extra;
    std::string source;
    double volume;
    std::size_t warnings;
  };
  const FileCase cases[] = {
      {"stl", TetBinaryStl(), ", \"scale\": 2", "STL file tet.stl", 8.0 / 6.0, 0},
      {"STL", TetAsciiStl(), "", "STL file tet.stl", 1.0 / 6.0, 0},  // format case-insensitive
      {"obj", TetObj(), ", \"scale\": 10", "OBJ file tet.stl", 1000.0 / 6.0, 1},  // the 'l' line: a warning
      {"dxf", TwoLayerDxf(), ", \"layer\": \"coil\"", "DXF file tet.stl, layer COIL", 1000.0, 1},  // TEXT
      {"Dxf", TwoLayerDxf(), ", \"scale\": 2", "DXF file tet.stl", 8 * (1000.0 + 250.0), 2},  // + merged
  };
  for (const FileCase& f : cases) {
    SCOPED_TRACE(std::string(f.format) + f.extra);
    Converted c = Convert(WithCoil(FileJson(f.format, "tet.stl", f.data, f.extra)));
    const SurfaceSolid* s = CoilSurface(c);
    ASSERT_NE(s, nullptr);
    EXPECT_EQ(s->source, f.source);
    EXPECT_NEAR(std::abs(SignedVolume(s->surface)), f.volume, 1e-6 * f.volume);
    ASSERT_EQ(c.warnings.size(), f.warnings);
    for (const std::string& w : c.warnings) EXPECT_EQ(w.rfind("bodies[1] (coil): " + f.source.substr(0, 3), 0), 0u) << w;
    const Status valid = ValidateModel(c.model);
    EXPECT_TRUE(valid.ok()) << valid.error().message;
  }
}

TEST(NewShapes, ReaderWarningsNameBodyFileAndWhat) {
  Converted c = Convert(WithCoil(FileJson("dxf", "layers.dxf", TwoLayerDxf())));
  ASSERT_EQ(c.warnings.size(), 2u);
  EXPECT_EQ(c.warnings[0], "bodies[1] (coil): DXF file layers.dxf: unsupported DXF entities ignored: TEXT x1");
  EXPECT_NE(c.warnings[1].find("\"COIL\", \"PLATE\" were merged into one body"), std::string::npos) << c.warnings[1];
  // Without a path the data is named by its format.
  c = Convert(WithCoil(FileJson("obj", "", TetObj())));
  ASSERT_EQ(c.warnings.size(), 1u);
  EXPECT_EQ(c.warnings[0].rfind("bodies[1] (coil): OBJ data: ", 0), 0u) << c.warnings[0];
  // Appended, never cleared.
  auto request = ParseMeshRequestJson(WithCoil(FileJson("obj", "", TetObj())));
  ASSERT_TRUE(request.ok());
  std::vector<std::string> warnings = {"earlier"};
  ASSERT_TRUE(ModelFromProto(*request, &warnings).ok());
  EXPECT_EQ(warnings.size(), 2u);
  EXPECT_TRUE(ModelFromProto(*request).ok());  // warnings are optional
}

// NaN in an inline surface: the conversion copies it (protobuf JSON reads "NaN"); the core's
// ValidateModel rejects it, naming the field (before any meshing). In a file, the readers
// reject non-finite coordinates themselves (ReadStl, ReadObj: at conversion).
TEST(NewShapes, NaNInAnInlineSurfaceIsCaughtByValidateModel) {
  std::string surface = TetSurfaceJson();
  surface.replace(surface.find("10, 0, 0,"), 2, "\"NaN\"");
  Converted c = Convert(WithCoil(surface));
  ASSERT_NE(CoilSurface(c), nullptr);
  const Status valid = ValidateModel(c.model);
  ASSERT_FALSE(valid.ok());
  EXPECT_NE(valid.error().message.find("bodies[1].surface.vertices[3]"), std::string::npos) << valid.error().message;
  EXPECT_NE(valid.error().message.find("NaN"), std::string::npos) << valid.error().message;

  auto request = ParseMeshRequestJson(WithCoil(FileJson("obj", "nan.obj", "v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")));
  ASSERT_TRUE(request.ok());
  auto model = ModelFromProto(*request);
  ASSERT_FALSE(model.ok());
  EXPECT_NE(model.error().message.find("bodies[1] (coil): OBJ file nan.obj: line 1"), std::string::npos)
      << model.error().message;
}

struct RejectCase {
  const char* label;
  std::string json;
  std::string expected;  // substrings the message must contain, '|'-separated
};

void PrintTo(const RejectCase& c, std::ostream* os) { *os << c.label; }

class Rejects : public ::testing::TestWithParam<RejectCase> {};

// Parses and converts; returns the first error message ("" when both succeed).
std::string FirstError(const std::string& json) {
  auto request = ParseMeshRequestJson(json);
  if (!request.ok()) {
    EXPECT_EQ(request.error().code, ErrorCode::kInvalidArgument);
    return request.error().message;
  }
  auto model = ModelFromProto(*request);
  if (!model.ok()) {
    EXPECT_EQ(model.error().code, ErrorCode::kInvalidArgument);
    return model.error().message;
  }
  return "";
}

TEST_P(Rejects, WithTheFieldNamed) {
  const RejectCase& c = GetParam();
  const std::string message = FirstError(c.json);
  ASSERT_FALSE(message.empty()) << c.label << " was accepted";
  std::string expected = c.expected;
  std::size_t start = 0;
  while (start <= expected.size()) {
    const std::size_t bar = expected.find('|', start);
    const std::string part = expected.substr(start, bar == std::string::npos ? std::string::npos : bar - start);
    EXPECT_NE(message.find(part), std::string::npos) << c.label << ": \"" << message << "\" lacks \"" << part << "\"";
    if (bar == std::string::npos) break;
    start = bar + 1;
  }
}

INSTANTIATE_TEST_SUITE_P(
    Table, Rejects,
    ::testing::Values(
        RejectCase{"unknown top-level field", Ecore("\"name\":", "\"nmae\":"), "nmae|unknown field"},
        RejectCase{"unknown nested field", Ecore("\"radius\": 30", "\"radius\": 30, \"sharpness\": 2"),
                   "density.bubbles[0].sharpness|unknown field"},
        RejectCase{"bad JSON: trailing comma", Ecore("\"material\": 1, \"name\": \"air\"}", "\"material\": 1, \"name\": \"air\",}"),
                   "invalid JSON at line 2, column|trailing comma"},
        RejectCase{"bad JSON: unquoted key", Ecore("{\"name\": \"coil\"", "{name: \"coil\""),
                   "invalid JSON at line 5|quoted field name"},
        RejectCase{"bad JSON: truncated", std::string(kEcore).substr(0, 100), "invalid JSON"},
        RejectCase{"not an object", "[1, 2]", "JSON object"},
        RejectCase{"wrong value type", Ecore("\"baseSize\": 12", "\"baseSize\": \"twelve\""), "density.base_size"},
        RejectCase{"unknown axis name", Ecore("\"axis\": \"Z\"", "\"axis\": \"W\""), "bodies[1].prism.axis|W"},
        RejectCase{"unspecified axis", Ecore("\"axis\": \"Z\"", "\"axis\": \"AXIS_UNSPECIFIED\""), "bodies[1].prism.axis|X"},
        RejectCase{"missing axis", Ecore("\"axis\": \"Z\", ", ""), "bodies[1].prism.axis"},
        RejectCase{"no shape", Ecore("\"name\": \"coil\", \"material\": 3, \"prism\"", "\"name\": \"coil\", \"material\": 3, \"prisms\""),
                   "bodies[1].prisms|unknown field"},
        RejectCase{"shape oneof not set", Ecore("{\"name\": \"coil\"", "{\"name\": \"c\"}, {\"name\": \"coil\""),
                   "bodies[1]|shape|box|prism|cylinder|surface|file"},
        RejectCase{"two shapes", Ecore("\"material\": 3, \"prism\"", "\"material\": 3, \"box\": {}, \"prism\""), "bodies[1]|shape"},
        RejectCase{"no domain", "{\"density\": {\"baseSize\": 1}}", "domain"},
        RejectCase{"no domain box", Ecore("\"domain\": {\"box\"", "\"domain\": {\"bx\""), "domain.bx|unknown field"},
        RejectCase{"box without max", Ecore(", \"max\": {\"x\": 40, \"y\": 30, \"z\": 80}", ""), "bodies[0].box.max|not set"},
        RejectCase{"unknown field instead of density", Ecore(",\n \"density\"", ", \"_density\""), "_density: unknown field"},
        RejectCase{"no density", R"({"domain": {"box": {"min": {}, "max": {"x": 1, "y": 1, "z": 1}}, "material": 1}})",
                   "density: not set"},
        RejectCase{"negative budget", Ecore("\"maxElements\": 20000000", "\"maxElements\": -1"), "density.max_elements|-1"},
        // The shapes of issue 4.
        RejectCase{"cylinder without base", WithCoil(R"("cylinder": {"axis": {"z": 1}, "radius": 1})"),
                   "bodies[1].cylinder.base: not set"},
        RejectCase{"cylinder without axis", WithCoil(R"("cylinder": {"base": {"z": 1}, "radius": 1})"),
                   "bodies[1].cylinder.axis: not set"},
        RejectCase{"surface index out of range",
                   WithCoil(R"("surface": {"vertices": [0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1], "triangles": [0, 2, 1, 0, 1, 3, 0, 12, 2]})"),
                   "bodies[1].surface.triangles[7]: vertex index 12 is out of range (4 vertices)"},
        RejectCase{"surface vertices not triples", WithCoil(R"("surface": {"vertices": [0, 0, 0, 1], "triangles": [0, 0, 0]})"),
                   "bodies[1].surface.vertices: 4 numbers, not a multiple of 3"},
        RejectCase{"surface triangles not triples",
                   WithCoil(R"("surface": {"vertices": [0, 0, 0, 1, 0, 0, 0, 1, 0], "triangles": [0, 1]})"),
                   "bodies[1].surface.triangles: 2 indices, not a multiple of 3"},
        RejectCase{"bad format", WithCoil(FileJson("step", "coil.step", "ISO-10303-21;")),
                   "bodies[1].file.format: \"step\" is not supported|\"dxf\", \"stl\" or \"obj\""},
        RejectCase{"no format", WithCoil(FileJson("", "coil.stl", TetAsciiStl())),
                   "bodies[1].file.format: not set|\"dxf\", \"stl\" or \"obj\""},
        RejectCase{"path without data", WithCoil(FileJson("stl", "x.stl", "")),
                   "bodies[1].file: path \"x.stl\" is not read by the server; send the file's bytes in data (the "
                   "hexmesh CLI does this)"},
        RejectCase{"neither path nor data", WithCoil(FileJson("stl", "", "")), "bodies[1].file.data: not set"},
        RejectCase{"negative scale", WithCoil(FileJson("stl", "coil.stl", TetAsciiStl(), ", \"scale\": -2")),
                   "bodies[1].file.scale|-2"},
        RejectCase{"layer of an STL", WithCoil(FileJson("stl", "coil.stl", TetAsciiStl(), ", \"layer\": \"A\"")),
                   "bodies[1].file.layer|only DXF"},
        RejectCase{"truncated binary STL", WithCoil(FileJson("stl", "coil.stl", TetBinaryStl().substr(0, 150))),
                   "bodies[1] (coil): STL file coil.stl: truncated or corrupt binary STL|150 bytes"},
        RejectCase{"blank STL", WithCoil(FileJson("stl", "coil.stl", "\n")), "bodies[1] (coil): STL file coil.stl|not an STL file"},
        RejectCase{"blank DXF", WithCoil(FileJson("dxf", "coil.dxf", " \n \n")),
                   "bodies[1] (coil): DXF file coil.dxf: empty input"},
        RejectCase{"OBJ without faces", WithCoil(FileJson("obj", "coil.obj", "v 0 0 0\n")),
                   "bodies[1] (coil): OBJ file coil.obj: no faces"},
        RejectCase{"DXF without supported entities",
                   WithCoil(FileJson("dxf", "coil.dxf", Dxf("0\nLINE\n8\nCOIL\n10\n0\n20\n0\n11\n1\n21\n1\n"))),
                   "bodies[1] (coil): DXF file coil.dxf: no supported entity|LINE x1"},
        RejectCase{"DXF layer not there", WithCoil(FileJson("dxf", "coil.dxf", TwoLayerDxf(), ", \"layer\": \"COILS\"")),
                   "bodies[1] (coil): DXF file coil.dxf: no supported entity|layer 'COILS'|"
                   "the layers with supported entities are \"COIL\" (1 entity), \"PLATE\" (1 entity)"},
        RejectCase{"unknown field in file", WithCoil(R"("file": {"format": "stl", "units": "mm"})"),
                   "bodies[1].file.units|unknown field"}),
    [](const ::testing::TestParamInfo<RejectCase>& info) {
      std::string name;
      for (const char* p = info.param.label; *p != '\0'; ++p) name += std::isalnum(static_cast<unsigned char>(*p)) ? *p : '_';
      return name;
    });

TEST(DrmJson, RoundTripThroughCoreTypes) {
  DividedModel drm;
  drm.axes[0] = {{-120, -40, 40, 120}, {7, 7, 7}};
  drm.axes[1] = {{-120, 0.5, 120}, {10, 10}};
  drm.axes[2] = {{-80, 120}, {17}};
  drm.block_material = {1, 2, 1, 1, 3, 1};

  const std::string json = ToJson(DrmToProto(drm));
  EXPECT_NE(json.find("\"blockMaterial\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"divisions\""), std::string::npos) << json;

  auto parsed = ParseDividedModelJson(json);
  ASSERT_TRUE(parsed.ok()) << parsed.error().message;
  auto back = DrmFromProto(*parsed);
  ASSERT_TRUE(back.ok()) << back.error().message;
  for (int a = 0; a < 3; ++a) {
    EXPECT_EQ(back->axes[a].planes, drm.axes[a].planes) << a;
    EXPECT_EQ(back->axes[a].divisions, drm.axes[a].divisions) << a;
  }
  EXPECT_EQ(back->block_material, drm.block_material);
}

TEST(ToJson, ScalarArraysStayOnOneLineAndEverythingRoundTrips) {
  DividedModel drm;
  drm.axes[0] = {{-120, -40, 40, 120}, {7, 7, 7}};
  drm.axes[1] = {{0, 1}, {1}};
  drm.axes[2] = {{0, 1}, {1}};
  drm.block_material.assign(300, 12345);  // long: wrapped over several lines
  const std::string json = ToJson(DrmToProto(drm));
  EXPECT_NE(json.find("\"planes\": [-120, -40, 40, 120]"), std::string::npos) << json;
  EXPECT_NE(json.find("\"divisions\": [7, 7, 7]"), std::string::npos) << json;
  std::size_t line_start = 0;
  while (line_start < json.size()) {
    const std::size_t nl = json.find('\n', line_start);
    EXPECT_LE(nl - line_start, 100u) << json.substr(line_start, nl - line_start);
    line_start = nl + 1;
  }
  auto parsed = ParseDividedModelJson(json);
  ASSERT_TRUE(parsed.ok()) << parsed.error().message << "\n" << json;
  EXPECT_EQ(parsed->block_material_size(), 300);

  // Strings with JSON punctuation and escapes survive the re-indenting.
  auto request = ParseMeshRequestJson(kEcore);
  ASSERT_TRUE(request.ok());
  request->set_name("a [b] {c}, \"d\": \\e \u00e9");
  request->mutable_bodies(0)->set_name("]\n[");
  const std::string again = ToJson(*request);
  auto reparsed = ParseMeshRequestJson(again);
  ASSERT_TRUE(reparsed.ok()) << reparsed.error().message << "\n" << again;
  EXPECT_EQ(reparsed->SerializeAsString(), request->SerializeAsString()) << again;
  EXPECT_EQ(ToJson(v1::DividedModel()), "{\n  \"axes\": [],\n  \"blockMaterial\": []\n}\n");
}

TEST(DrmJson, ReadsSnakeCaseToo) {
  auto parsed = ParseDividedModelJson(
      R"({"axes": [{"planes": [0, 1], "divisions": [2]}, {"planes": [0, 1], "divisions": [1]},
                   {"planes": [0, 1], "divisions": [1]}], "block_material": [4]})");
  ASSERT_TRUE(parsed.ok()) << parsed.error().message;
  ASSERT_EQ(parsed->block_material_size(), 1);
  EXPECT_EQ(parsed->block_material(0), 4);
}

TEST(DrmJson, RejectsWrongAxisCountAndUnknownFields) {
  auto parsed = ParseDividedModelJson(R"({"axes": [{"planes": [0, 1], "divisions": [2]}], "blockMaterial": [1]})");
  ASSERT_TRUE(parsed.ok());
  auto drm = DrmFromProto(*parsed);
  ASSERT_FALSE(drm.ok());
  EXPECT_NE(drm.error().message.find("drm.axes"), std::string::npos) << drm.error().message;

  auto bad = ParseDividedModelJson(R"({"axes": [], "blockMaterials": [1]})");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("blockMaterials"), std::string::npos) << bad.error().message;
}

TEST(QualityToProto, CopiesEveryFigureAndPrintsSnakeCaseNumbers) {
  QualityReport q;
  q.nodes = 27;
  q.hexes = 8;
  q.boundary_quads = 24;
  q.inner_nodes = 1;
  q.eps_t = 0.0;
  q.eps_g = 0.125;
  q.scaled_jacobian.min = 1.0;
  q.scaled_jacobian.mean = 1.0;
  q.scaled_jacobian.histogram[19] = 8;
  q.scaled_jacobian.below_0_5 = 0;
  q.materials = {{1, "air", 6, 6.0}, {2, "iron", 2, 2.0}};
  q.stage_seconds = {{"validate", 0.001}, {"build", 0.5}};
  q.warnings = {"body 'coil' lost 1% of its volume"};
  RefinementFigures ref;
  ref.base_cells = {2, 2, 2};
  ref.leaves = 8;
  ref.leaves_per_level = {8};
  ref.closure_refinements = 0;
  ref.cap_side_refinements = 3;
  ref.thin_cell_refinements = 11;
  ref.thin_templates_kept = 12;
  ref.thin_cell_hexes_refused = 13;
  LostVolume lost{"coil", 1, 100.0, 99.0};

  const v1::QualityReport p = QualityToProto(q, "cube", {lost}, ref);
  EXPECT_EQ(p.name(), "cube");
  EXPECT_EQ(p.nodes(), 27u);
  EXPECT_EQ(p.hexes(), 8u);
  EXPECT_EQ(p.boundary_quads(), 24u);
  EXPECT_EQ(p.inner_nodes(), 1u);
  EXPECT_EQ(p.eps_g(), 0.125);
  ASSERT_EQ(p.scaled_jacobian().histogram_size(), 20);
  EXPECT_EQ(p.scaled_jacobian().histogram(19), 8u);
  ASSERT_EQ(p.materials_size(), 2);
  EXPECT_EQ(p.materials(1).name(), "iron");
  EXPECT_EQ(p.materials(1).hexes(), 2u);
  ASSERT_EQ(p.stage_seconds_size(), 2);
  EXPECT_EQ(p.stage_seconds(1).stage(), "build");
  ASSERT_EQ(p.warnings_size(), 1);
  ASSERT_EQ(p.lost_volume_size(), 1);
  EXPECT_EQ(p.lost_volume(0).body(), "coil");
  EXPECT_EQ(p.lost_volume(0).drm_volume(), 99.0);
  ASSERT_EQ(p.refinement().base_cells_size(), 3);
  EXPECT_EQ(p.refinement().leaves(), 8u);
  EXPECT_EQ(p.refinement().cap_side_refinements(), 3u);
  EXPECT_EQ(p.refinement().thin_cell_refinements(), 11u);
  EXPECT_EQ(p.refinement().thin_templates_kept(), 12u);
  EXPECT_EQ(p.refinement().thin_cell_hexes_refused(), 13u);

  const std::string json = ToJson(p, JsonNames::kProtoNames);
  for (const char* key : {"\"boundary_quads\": 24", "\"inner_nodes\": 1", "\"eps_t\": 0", "\"below_0_2\": 0",
                          "\"scaled_jacobian\"", "\"stage_seconds\"", "\"lost_volume\"", "\"exact_volume\": 100",
                          "\"closure_refinements\": 0", "\"leaves_per_level\""}) {
    EXPECT_NE(json.find(key), std::string::npos) << key << " not in\n" << json;
  }
  EXPECT_EQ(json.find("boundaryQuads"), std::string::npos) << json;
}

TEST(QualityToProto, FitFiguresAndInputWarnings) {
  MeshResult result;
  result.quality.warnings = {"core warning"};
  FitFigures& f = result.fit;
  f.solids = 2;
  f.hexes_relabelled = 10;
  f.hexes_unpinched = 3;
  f.attempts = 2;
  f.features_held = false;
  f.feature_nodes_released = 5;
  f.feature_corners_cut = 7;
  result.restore.restored = 6;
  f.interface_quads = 20;
  f.interface_nodes = 30;
  f.feature_nodes = 4;
  f.padding_hexes = 40;
  f.max_distance_relative = 0.004;
  f.max_distance = 0.01;
  f.max_tessellation_deviation = 0.001;
  f.min_sj_after_fit = 0.42;
  f.inverted_after_fit = 0;
  f.volumes = {{1, "air", 1000.0, 1001.0, 0.001, true}, {3, "coil", 0.0, 12.0, 0.0, false}};
  f.seconds = 0.25;

  const v1::QualityReport p = QualityToProto(result, "fitted", {"reader warning"});
  ASSERT_TRUE(p.has_fit());
  const v1::FitStats& pf = p.fit();
  EXPECT_EQ(pf.solids(), 2u);
  EXPECT_EQ(pf.hexes_relabelled(), 10u);
  EXPECT_EQ(pf.hexes_unpinched(), 3u);
  EXPECT_EQ(pf.attempts(), 2u);
  EXPECT_FALSE(pf.features_held());
  EXPECT_EQ(pf.feature_nodes_released(), 5u);
  EXPECT_EQ(pf.feature_corners_cut(), 7u);
  EXPECT_EQ(pf.feature_nodes_restored(), 6u);
  EXPECT_EQ(pf.interface_quads(), 20u);
  EXPECT_EQ(pf.interface_nodes(), 30u);
  EXPECT_EQ(pf.feature_nodes(), 4u);
  EXPECT_EQ(pf.padding_hexes(), 40u);
  EXPECT_EQ(pf.max_distance_relative(), 0.004);
  EXPECT_EQ(pf.max_distance(), 0.01);
  EXPECT_EQ(pf.max_tessellation_deviation(), 0.001);
  EXPECT_EQ(pf.min_sj_after_fit(), 0.42);
  EXPECT_EQ(pf.inverted_after_fit(), 0u);
  ASSERT_EQ(pf.volumes_size(), 2);
  EXPECT_EQ(pf.volumes(0).name(), "air");
  EXPECT_EQ(pf.volumes(0).exact_volume(), 1000.0);
  EXPECT_EQ(pf.volumes(0).mesh_volume(), 1001.0);
  EXPECT_EQ(pf.volumes(0).relative_error(), 0.001);
  EXPECT_TRUE(pf.volumes(0).exact_known());
  EXPECT_EQ(pf.volumes(1).material(), 3);
  EXPECT_FALSE(pf.volumes(1).exact_known());
  EXPECT_EQ(pf.seconds(), 0.25);
  // The conversion's warnings come first.
  ASSERT_EQ(p.warnings_size(), 2);
  EXPECT_EQ(p.warnings(0), "reader warning");
  EXPECT_EQ(p.warnings(1), "core warning");

  const std::string json = ToJson(p, JsonNames::kProtoNames);
  for (const char* key : {"\"fit\"", "\"max_distance_relative\": 0.004", "\"padding_hexes\": 40",
                          "\"exact_known\": false", "\"relative_error\": 0.001"})
    EXPECT_NE(json.find(key), std::string::npos) << key << " not in\n" << json;
}

TEST(ToGrpcStatus, MapsEveryCode) {
  struct Case {
    ErrorCode code;
    grpc::StatusCode expected;
  };
  for (const Case& c : {Case{ErrorCode::kInvalidArgument, grpc::StatusCode::INVALID_ARGUMENT},
                        Case{ErrorCode::kResourceExhausted, grpc::StatusCode::RESOURCE_EXHAUSTED},
                        Case{ErrorCode::kCancelled, grpc::StatusCode::CANCELLED},
                        Case{ErrorCode::kInternal, grpc::StatusCode::INTERNAL}}) {
    const grpc::Status s = ToGrpcStatus(Error{c.code, "the message"});
    EXPECT_EQ(s.error_code(), c.expected);
    EXPECT_EQ(s.error_message(), "the message");
  }
}

}  // namespace
}  // namespace hexmesh::convert
