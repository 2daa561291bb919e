// Test helper: reads one geometry file with the io readers, checks every surface with
// CheckSurface and prints the figures as one JSON object on stdout, for
// check_geometry_readers.py.
//
//   read_geometry_tool stl|obj|dxf FILE [--layer NAME] [--scale S] [--chord T] [--unit-mm U]
//
// {"ok": true, "insunits": 6, "scale": 1000, "warnings": [...],
//  "bodies": [{"name": "COIL", "triangles": 96, "volume": 1.5, "flipped": false,
//              "dropped": 0, "bbox": [x0, y0, z0, x1, y1, z1], "notes": [...]}]}
// or {"ok": false, "stage": "read" | "check", "error": "..."}. Exit 0, 1 (read) or 2 (check).
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "core/check_surface.h"
#include "core/format.h"
#include "io/geometry_readers.h"

namespace {

std::string Json(const std::string& s) {
  std::string o = "\"";
  for (unsigned char c : s) {
    if (c == '"' || c == '\\') {
      o += '\\';
      o += static_cast<char>(c);
    } else if (c < 0x20) {
      char b[8];
      std::snprintf(b, sizeof b, "\\u%04x", c);
      o += b;
    } else {
      o += static_cast<char>(c);
    }
  }
  return o + "\"";
}

std::string List(const std::vector<std::string>& v) {
  std::string o = "[";
  for (std::size_t i = 0; i < v.size(); ++i) o += (i ? ", " : "") + Json(v[i]);
  return o + "]";
}

int Fail(const char* stage, const std::string& msg, int code) {
  std::printf("{\"ok\": false, \"stage\": \"%s\", \"error\": %s}\n", stage, Json(msg).c_str());
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  using hexmesh::detail::Num;
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s stl|obj|dxf FILE [--layer NAME] [--scale S] [--chord T] [--unit-mm U]\n", argv[0]);
    return 64;
  }
  const std::string format = argv[1], path = argv[2];
  hexmesh::io::DxfOptions dxf;
  for (int i = 3; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--layer") dxf.layer = argv[i + 1];
    else if (flag == "--scale") dxf.scale = std::strtod(argv[i + 1], nullptr);
    else if (flag == "--chord") dxf.chord_tolerance = std::strtod(argv[i + 1], nullptr);
    else if (flag == "--unit-mm") dxf.output_unit_mm = std::strtod(argv[i + 1], nullptr);
    else {
      std::fprintf(stderr, "unknown flag %s\n", flag.c_str());
      return 64;
    }
  }
  std::vector<hexmesh::TriangleSurface> bodies;
  std::vector<std::string> warnings;
  int insunits = -1;
  double scale = 1.0;
  if (format == "stl" || format == "obj") {
    auto r = format == "stl" ? hexmesh::io::ReadStlFile(path) : hexmesh::io::ReadObjFile(path);
    if (!r) return Fail("read", r.error().message, 1);
    bodies.push_back(std::move(r->surface));
    warnings = r->warnings;
  } else if (format == "dxf") {
    auto r = hexmesh::io::ReadDxfFile(path, dxf);
    if (!r) return Fail("read", r.error().message, 1);
    for (auto& l : r->layers) bodies.push_back(std::move(l.surface));
    warnings = r->warnings;
    insunits = r->insunits;
    scale = r->scale;
  } else {
    std::fprintf(stderr, "unknown format %s\n", format.c_str());
    return 64;
  }
  std::string out = "{\"ok\": true, \"insunits\": " + std::to_string(insunits) + ", \"scale\": " + Num(scale) +
                    ", \"warnings\": " + List(warnings) + ", \"bodies\": [";
  for (std::size_t b = 0; b < bodies.size(); ++b) {
    auto c = hexmesh::CheckSurface(bodies[b], {}, {});
    if (!c) return Fail("check", c.error().message, 2);
    out += (b ? ", " : "") + std::string("{\"name\": ") + Json(bodies[b].name) +
           ", \"triangles\": " + std::to_string(c->triangles) + ", \"volume\": " + Num(c->signed_volume) +
           ", \"flipped\": " + (c->flipped ? "true" : "false") + ", \"dropped\": " + std::to_string(c->dropped_degenerate) +
           ", \"bbox\": [" + Num(c->bbox_min.x()) + ", " + Num(c->bbox_min.y()) + ", " + Num(c->bbox_min.z()) + ", " +
           Num(c->bbox_max.x()) + ", " + Num(c->bbox_max.y()) + ", " + Num(c->bbox_max.z()) + "], \"notes\": " +
           List(c->notes) + "}";
  }
  out += "]}";
  std::printf("%s\n", out.c_str());
  return 0;
}
