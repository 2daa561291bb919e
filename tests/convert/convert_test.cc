// Unit tests of the conversion layer: JSON -> MeshRequest -> Model, DRM round trips, the
// quality report and the error -> gRPC status mapping.
#include <cctype>
#include <fstream>
#include <ostream>
#include <sstream>
#include <string>
#include <variant>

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

TEST(ParseMeshRequestJson, SnakeCaseNamesAccepted) {
  auto request = ParseMeshRequestJson(Ecore("\"baseSize\"", "\"base_size\""));
  ASSERT_TRUE(request.ok()) << request.error().message;
  EXPECT_EQ(request->density().base_size(), 12.0);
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
        RejectCase{"bulge", Ecore("{\"u\": 25, \"v\": 36}", "{\"u\": 25, \"v\": 36, \"bulge\": 0.5}"),
                   "bodies[1].prism.outline[2].bulge|0.5|arcs come with the CAD-geometry work"},
        RejectCase{"no shape", Ecore("\"name\": \"coil\", \"material\": 3, \"prism\"", "\"name\": \"coil\", \"material\": 3, \"prisms\""),
                   "bodies[1].prisms|unknown field"},
        RejectCase{"shape oneof not set", Ecore("{\"name\": \"coil\"", "{\"name\": \"c\"}, {\"name\": \"coil\""),
                   "bodies[1]|shape|box|prism"},
        RejectCase{"two shapes", Ecore("\"material\": 3, \"prism\"", "\"material\": 3, \"box\": {}, \"prism\""), "bodies[1]|shape"},
        RejectCase{"no domain", "{\"density\": {\"baseSize\": 1}}", "domain"},
        RejectCase{"no domain box", Ecore("\"domain\": {\"box\"", "\"domain\": {\"bx\""), "domain.bx|unknown field"},
        RejectCase{"box without max", Ecore(", \"max\": {\"x\": 40, \"y\": 30, \"z\": 80}", ""), "bodies[0].box.max|not set"},
        RejectCase{"unknown field instead of density", Ecore(",\n \"density\"", ", \"_density\""), "_density: unknown field"},
        RejectCase{"no density", R"({"domain": {"box": {"min": {}, "max": {"x": 1, "y": 1, "z": 1}}, "material": 1}})",
                   "density: not set"},
        RejectCase{"negative budget", Ecore("\"maxElements\": 20000000", "\"maxElements\": -1"), "density.max_elements|-1"}),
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

  const std::string json = ToJson(p, JsonNames::kProtoNames);
  for (const char* key : {"\"boundary_quads\": 24", "\"inner_nodes\": 1", "\"eps_t\": 0", "\"below_0_2\": 0",
                          "\"scaled_jacobian\"", "\"stage_seconds\"", "\"lost_volume\"", "\"exact_volume\": 100",
                          "\"closure_refinements\": 0", "\"leaves_per_level\""}) {
    EXPECT_NE(json.find(key), std::string::npos) << key << " not in\n" << json;
  }
  EXPECT_EQ(json.find("boundaryQuads"), std::string::npos) << json;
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
