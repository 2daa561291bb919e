// STL reader (ASCII and binary): see io/geometry_readers.h.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>

#include "core/format.h"
#include "io/geometry_readers.h"
#include "io/geometry_text.h"

namespace hexmesh::io {
namespace {

using hexmesh::detail::Num;

constexpr std::size_t kHeader = 84;
constexpr std::size_t kRecord = 50;

bool StartsWithSolid(std::string_view b) {
  std::size_t i = 0;
  while (i < b.size() && (b[i] == ' ' || b[i] == '\t' || b[i] == '\r' || b[i] == '\n')) ++i;
  if (b.size() - i < 5) return false;
  for (int k = 0; k < 5; ++k)
    if ((b[i + k] | 0x20) != "solid"[k]) return false;
  return i + 5 == b.size() || std::isspace(static_cast<unsigned char>(b[i + 5]));
}

// Text that an ASCII STL could be: no NUL or other control bytes besides whitespace in the
// first few kilobytes, and a "facet" or "endsolid" keyword there (or the whole file).
bool LooksAscii(std::string_view b) {
  const std::string_view head = b.substr(0, 4096);
  for (unsigned char c : head)
    if (c == 0 || (c < 32 && c != '\n' && c != '\r' && c != '\t' && c != '\f' && c != '\v')) return false;
  return head.find("facet") != std::string_view::npos || head.find("endsolid") != std::string_view::npos ||
         head.find("FACET") != std::string_view::npos || head.find("ENDSOLID") != std::string_view::npos;
}

std::uint32_t U32(const char* p) {
  unsigned char b[4];
  std::memcpy(b, p, 4);
  return std::uint32_t{b[0]} | std::uint32_t{b[1]} << 8 | std::uint32_t{b[2]} << 16 | std::uint32_t{b[3]} << 24;
}

float F32(const char* p) {
  const std::uint32_t u = U32(p);
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}

Result<GeometryRead> ReadBinary(std::string_view b, const std::string& src) {
  const std::uint32_t n = U32(b.data() + 80);
  GeometryRead out;
  out.surface.name = src;
  out.surface.vertices.reserve(std::size_t{n} * 9);
  out.surface.triangles.reserve(std::size_t{n} * 3);
  for (std::uint32_t t = 0; t < n; ++t) {
    const char* rec = b.data() + kHeader + std::size_t{t} * kRecord;
    std::uint32_t ids[3];
    for (int k = 0; k < 3; ++k) {
      double p[3];
      for (int a = 0; a < 3; ++a) p[a] = F32(rec + 12 + 12 * k + 4 * a);
      if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]))
        return InvalidArgument(src + ": triangle " + std::to_string(t) + ": vertex " + std::to_string(k) + " (" +
                               Num(p[0]) + ", " + Num(p[1]) + ", " + Num(p[2]) + ") is not finite");
      ids[k] = out.surface.add_vertex(p[0], p[1], p[2]);
    }
    out.surface.add_triangle(ids[0], ids[1], ids[2]);
  }
  if (n == 0) return InvalidArgument(src + ": binary STL with no triangles");
  return out;
}

struct Tokenizer {
  std::string_view b;
  std::size_t pos = 0;
  std::size_t line = 1;
  std::size_t token_line = 1;
  // Next whitespace-separated token, empty at the end.
  std::string_view next() {
    while (pos < b.size() && std::isspace(static_cast<unsigned char>(b[pos]))) {
      if (b[pos] == '\n') ++line;
      ++pos;
    }
    token_line = line;
    const std::size_t start = pos;
    while (pos < b.size() && !std::isspace(static_cast<unsigned char>(b[pos]))) ++pos;
    return b.substr(start, pos - start);
  }
  std::string rest_of_line() {  // the solid's name
    const std::size_t start = pos;
    while (pos < b.size() && b[pos] != '\n') ++pos;
    return std::string(io::detail::Trim(b.substr(start, pos - start)));
  }
};

bool Is(std::string_view tok, std::string_view word) {
  if (tok.size() != word.size()) return false;
  for (std::size_t i = 0; i < tok.size(); ++i)
    if ((tok[i] | 0x20) != word[i]) return false;
  return true;
}

Result<GeometryRead> ReadAscii(std::string_view b, const std::string& src) {
  GeometryRead out;
  out.surface.name = src;
  Tokenizer tk{b};
  const auto err = [&](const std::string& what) {
    return InvalidArgument(src + ": line " + std::to_string(tk.token_line) + ": " + what);
  };
  const auto expect = [&](std::string_view word) -> Status {
    const std::string_view t = tk.next();
    if (!Is(t, word))
      return err("expected '" + std::string(word) + "', found " + (t.empty() ? "the end of the file" : io::detail::Quote(t)));
    return {};
  };
  std::size_t solids = 0, facets = 0;
  for (;;) {
    std::string_view t = tk.next();
    if (t.empty()) break;
    if (!Is(t, "solid")) {
      // Trailing bytes after the last endsolid (some exporters pad with NULs or spaces).
      if (solids > 0 && io::detail::Trim(t).empty()) break;
      return err("expected 'solid', found " + io::detail::Quote(t));
    }
    ++solids;
    tk.rest_of_line();
    for (;;) {
      t = tk.next();
      if (Is(t, "endsolid")) {
        tk.rest_of_line();
        break;
      }
      if (!Is(t, "facet"))
        return err("expected 'facet' or 'endsolid', found " + (t.empty() ? "the end of the file" : io::detail::Quote(t)));
      const std::size_t facet_line = tk.token_line;
      if (auto s = expect("normal"); !s) return s.error();
      for (int a = 0; a < 3; ++a) {
        const std::string_view v = tk.next();
        if (!io::detail::ParseDouble(v)) return err("facet normal: invalid number " + io::detail::Quote(v));
      }
      if (auto s = expect("outer"); !s) return s.error();
      if (auto s = expect("loop"); !s) return s.error();
      std::vector<std::uint32_t> loop;
      for (;;) {
        t = tk.next();
        if (Is(t, "endloop")) break;
        if (!Is(t, "vertex"))
          return err("expected 'vertex' or 'endloop', found " + (t.empty() ? "the end of the file" : io::detail::Quote(t)));
        double p[3];
        for (int a = 0; a < 3; ++a) {
          const std::string_view v = tk.next();
          const auto d = io::detail::ParseDouble(v);
          if (!d) return err("vertex: invalid number " + (v.empty() ? std::string("(end of file)") : io::detail::Quote(v)));
          if (!std::isfinite(*d)) return err("vertex coordinate " + io::detail::Quote(v) + " is not finite");
          p[a] = *d;
        }
        loop.push_back(out.surface.add_vertex(p[0], p[1], p[2]));
      }
      if (loop.size() < 3)
        return InvalidArgument(src + ": line " + std::to_string(facet_line) + ": facet with " +
                               std::to_string(loop.size()) + " vertices (at least 3 needed)");
      for (std::size_t i = 1; i + 1 < loop.size(); ++i) out.surface.add_triangle(loop[0], loop[i], loop[i + 1]);
      if (loop.size() > 3 && out.warnings.empty())
        out.warnings.push_back("line " + std::to_string(facet_line) + ": a facet with " + std::to_string(loop.size()) +
                               " vertices was fan-triangulated");
      if (auto s = expect("endfacet"); !s) return s.error();
      ++facets;
    }
  }
  if (facets == 0) return InvalidArgument(src + ": ASCII STL with no facets");
  if (solids > 1) out.warnings.push_back(std::to_string(solids) + " solids were read into one surface");
  return out;
}

}  // namespace

Result<GeometryRead> ReadStl(std::string_view b, std::string_view source) {
  const std::string src(source);
  if (b.empty()) return InvalidArgument(src + ": empty input (no STL data)");
  const bool solid = StartsWithSolid(b);
  if (b.size() >= kHeader) {
    const std::uint64_t n = U32(b.data() + 80);
    const std::uint64_t expected = kHeader + n * kRecord;
    if (expected == b.size()) {
      // A binary file whose header starts with "solid" is still binary when the size fits
      // exactly, unless it reads as ASCII STL text (then the size match is a coincidence).
      if (!(solid && LooksAscii(b))) return ReadBinary(b, src);
    }
    if (!solid || !LooksAscii(b))
      return InvalidArgument(src + ": truncated or corrupt binary STL: the header gives " + std::to_string(n) +
                             " triangles, so " + std::to_string(expected) + " bytes are expected, but the input has " +
                             std::to_string(b.size()) + " bytes");
  }
  if (!solid)
    return InvalidArgument(src + ": not an STL file: " + std::to_string(b.size()) +
                           " bytes, too short for a binary STL (84-byte header) and not starting with 'solid'");
  return ReadAscii(b, src);
}

Result<GeometryRead> ReadStl(std::istream& in, std::string_view source) {
  auto data = io::detail::ReadStream(in, source);
  if (!data) return data.error();
  return ReadStl(std::string_view(*data), source);
}

Result<GeometryRead> ReadStlFile(const std::string& path) {
  auto data = io::detail::ReadWholeFile(path);
  if (!data) return data.error();
  return ReadStl(std::string_view(*data), path);
}

}  // namespace hexmesh::io
