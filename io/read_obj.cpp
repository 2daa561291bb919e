// Wavefront OBJ reader: see io/geometry_readers.h.
#include <cmath>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/triangulate_polygon.h"
#include "io/geometry_readers.h"
#include "io/geometry_text.h"

namespace hexmesh::io {
namespace {

std::vector<std::string_view> Split(std::string_view s) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t' || s[i] == '\r' || s[i] == '\f' || s[i] == '\v')) ++i;
    const std::size_t start = i;
    while (i < s.size() && !(s[i] == ' ' || s[i] == '\t' || s[i] == '\r' || s[i] == '\f' || s[i] == '\v')) ++i;
    if (i > start) out.push_back(s.substr(start, i - start));
  }
  return out;
}

}  // namespace

Result<GeometryRead> ReadObj(std::string_view b, std::string_view source) {
  const std::string src(source);
  GeometryRead out;
  out.surface.name = src;
  std::map<std::string, std::size_t> unsupported;
  std::size_t line_no = 0, faces = 0, fans = 0, first_fan_line = 0;
  std::size_t pos = 0;
  std::string joined;
  std::vector<std::uint32_t> ids;
  while (pos < b.size()) {
    // One logical line (a trailing backslash joins the next).
    joined.clear();
    const std::size_t first_line = line_no + 1;
    for (;;) {
      std::size_t end = b.find('\n', pos);
      if (end == std::string_view::npos) end = b.size();
      std::string_view l = b.substr(pos, end - pos);
      pos = end < b.size() ? end + 1 : end;
      ++line_no;
      if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
      if (!l.empty() && l.back() == '\\' && pos < b.size()) {
        joined.append(l.substr(0, l.size() - 1));
        joined += ' ';
        continue;
      }
      joined.append(l);
      break;
    }
    std::string_view line = joined;
    if (const std::size_t hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
    const auto tok = Split(line);
    if (tok.empty()) continue;
    const auto err = [&](const std::string& what) {
      return InvalidArgument(src + ": line " + std::to_string(first_line) + ": " + what);
    };
    const std::string_view key = tok[0];
    if (key == "v") {
      if (tok.size() < 4) return err("'v' needs 3 coordinates, found " + std::to_string(tok.size() - 1));
      double p[3];
      for (int a = 0; a < 3; ++a) {
        const auto d = detail::ParseDouble(tok[1 + a]);
        if (!d) return err("'v': invalid number " + detail::Quote(tok[1 + a]));
        if (!std::isfinite(*d)) return err("'v': coordinate " + detail::Quote(tok[1 + a]) + " is not finite");
        p[a] = *d;
      }
      if (out.surface.vertex_count() >= 0xFFFFFFF0u) return err("too many vertices");
      out.surface.add_vertex(p[0], p[1], p[2]);
    } else if (key == "f" || key == "fo") {
      if (tok.size() < 4) return err("a face needs at least 3 vertices, found " + std::to_string(tok.size() - 1));
      ids.clear();
      const long long nv = static_cast<long long>(out.surface.vertex_count());
      for (std::size_t i = 1; i < tok.size(); ++i) {
        std::string_view ref = tok[i];
        ref = ref.substr(0, ref.find('/'));
        const auto idx = detail::ParseInt(ref);
        if (!idx || *idx == 0) return err("face: invalid vertex reference " + detail::Quote(tok[i]));
        const long long k = *idx > 0 ? *idx - 1 : nv + *idx;
        if (k < 0 || k >= nv)
          return err("face: vertex reference " + detail::Quote(tok[i]) + " is out of range (" + std::to_string(nv) +
                     " vertices so far)");
        ids.push_back(static_cast<std::uint32_t>(k));
      }
      if (!AddPolygon(out.surface, ids) && fans++ == 0) first_fan_line = first_line;
      ++faces;
    } else if (key == "vt" || key == "vn" || key == "vp" || key == "o" || key == "g" || key == "s" ||
               key == "usemtl" || key == "mtllib" || key == "usemap" || key == "maplib" || key == "lod" ||
               key == "shadow_obj" || key == "trace_obj" || key == "bevel" || key == "c_interp" ||
               key == "d_interp") {
      // attributes and grouping: irrelevant to the shape
    } else {
      ++unsupported[std::string(key.substr(0, 32))];
    }
  }
  if (faces == 0)
    return InvalidArgument(src + ": no faces ('f' lines) in the OBJ input (" +
                           std::to_string(out.surface.vertex_count()) + " vertices)");
  if (fans > 0)
    out.warnings.push_back(std::to_string(fans) + " polygon(s) are not simple and were fan-triangulated, the first on line " +
                           std::to_string(first_fan_line));
  if (!unsupported.empty()) {
    std::string w = "unsupported OBJ statements ignored:";
    bool first = true;
    for (const auto& [k, n] : unsupported) {
      w += (first ? " " : ", ") + detail::Quote(k) + " x" + std::to_string(n);
      first = false;
    }
    out.warnings.push_back(w);
  }
  return out;
}

Result<GeometryRead> ReadObj(std::istream& in, std::string_view source) {
  auto data = detail::ReadStream(in, source);
  if (!data) return data.error();
  return ReadObj(std::string_view(*data), source);
}

Result<GeometryRead> ReadObjFile(const std::string& path) {
  auto data = detail::ReadWholeFile(path);
  if (!data) return data.error();
  return ReadObj(std::string_view(*data), path);
}

}  // namespace hexmesh::io
