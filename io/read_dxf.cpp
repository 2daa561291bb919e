// DXF reader (ASCII and binary): see io/geometry_readers.h.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "core/format.h"
#include "core/triangulate_polygon.h"
#include "io/geometry_readers.h"
#include "io/geometry_text.h"

namespace hexmesh::io {
namespace {

using hexmesh::detail::Num;

struct Group {
  int code = 0;
  std::string value;
  std::size_t where = 0;  // line of the group code (ASCII) or byte offset (binary)
};

struct Groups {
  std::vector<Group> g;
  bool binary = false;
  std::string Place(std::size_t where) const {
    return (binary ? "byte offset " : "line ") + std::to_string(where);
  }
};

std::string Upper(std::string_view s) {
  std::string u(s);
  for (char& c : u) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return u;
}

// ---- tokenizers ----

Status TokenizeAscii(std::string_view b, const std::string& src, Groups& out) {
  std::size_t pos = 0, line = 0;
  if (b.size() >= 3 && static_cast<unsigned char>(b[0]) == 0xEF && static_cast<unsigned char>(b[1]) == 0xBB &&
      static_cast<unsigned char>(b[2]) == 0xBF)
    pos = 3;
  const auto next_line = [&](std::string_view& l) {
    if (pos >= b.size()) return false;
    std::size_t end = b.find('\n', pos);
    if (end == std::string_view::npos) end = b.size();
    l = b.substr(pos, end - pos);
    if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
    pos = end + 1;
    ++line;
    return true;
  };
  std::string_view code_line, value_line;
  while (next_line(code_line)) {
    if (detail::Trim(code_line).empty() && pos >= b.size()) break;  // a final empty line
    const std::size_t code_at = line;
    const auto code = detail::ParseInt(code_line);
    if (!code || *code < 0 || *code > 1071)
      return InvalidArgument(src + ": line " + std::to_string(code_at) + ": expected a DXF group code, found " +
                             detail::Quote(code_line));
    if (!next_line(value_line))
      return InvalidArgument(src + ": line " + std::to_string(code_at) + ": group code " + std::to_string(*code) +
                             " has no value line (the file ends)");
    out.g.push_back({static_cast<int>(*code), std::string(value_line), code_at});
    if (*code == 0 && detail::Trim(value_line) == "EOF") break;
  }
  return {};
}

enum class BinType { kString, kDouble, kInt16, kInt32, kInt64, kBool, kChunk, kUnknown };

BinType TypeOf(int c) {
  if (c >= 0 && c <= 9) return BinType::kString;
  if (c >= 10 && c <= 59) return BinType::kDouble;
  if (c >= 60 && c <= 79) return BinType::kInt16;
  if (c >= 90 && c <= 99) return BinType::kInt32;
  if (c == 100 || c == 101 || c == 102 || c == 105) return BinType::kString;
  if (c >= 110 && c <= 149) return BinType::kDouble;
  if (c >= 160 && c <= 169) return BinType::kInt64;
  if (c >= 170 && c <= 179) return BinType::kInt16;
  if (c >= 210 && c <= 239) return BinType::kDouble;
  if (c >= 270 && c <= 289) return BinType::kInt16;
  if (c >= 290 && c <= 299) return BinType::kBool;
  if (c >= 300 && c <= 309) return BinType::kString;
  if (c >= 310 && c <= 319) return BinType::kChunk;
  if (c >= 320 && c <= 369) return BinType::kString;
  if (c >= 370 && c <= 389) return BinType::kInt16;
  if (c >= 390 && c <= 399) return BinType::kString;
  if (c >= 400 && c <= 409) return BinType::kInt16;
  if (c >= 410 && c <= 419) return BinType::kString;
  if (c >= 420 && c <= 429) return BinType::kInt32;
  if (c >= 430 && c <= 439) return BinType::kString;
  if (c >= 440 && c <= 459) return BinType::kInt32;
  if (c >= 460 && c <= 469) return BinType::kDouble;
  if (c >= 470 && c <= 481) return BinType::kString;
  if (c == 999) return BinType::kString;
  if (c >= 1000 && c <= 1009) return BinType::kString;
  if (c >= 1010 && c <= 1059) return BinType::kDouble;
  if (c >= 1060 && c <= 1070) return BinType::kInt16;
  if (c == 1071) return BinType::kInt32;
  return BinType::kUnknown;
}

constexpr std::string_view kBinarySentinel("AutoCAD Binary DXF\r\n\x1a\0", 22);

Status TokenizeBinary(std::string_view b, const std::string& src, Groups& out) {
  out.binary = true;
  std::size_t pos = kBinarySentinel.size();
  // R12 binary files use 1-byte group codes (255 escapes a 2-byte one); later ones 2 bytes.
  // The first group is (0, "SECTION"): tell them apart by its second byte.
  const bool wide = pos + 1 < b.size() && b[pos] == 0 && b[pos + 1] == 0;
  const auto need = [&](std::size_t n, std::size_t at) -> Status {
    if (b.size() - pos < n)
      return InvalidArgument(src + ": byte offset " + std::to_string(at) + ": the binary DXF ends inside a group");
    return {};
  };
  const auto u = [&](std::size_t n) {
    std::uint64_t v = 0;
    for (std::size_t i = 0; i < n; ++i) v |= std::uint64_t{static_cast<unsigned char>(b[pos + i])} << (8 * i);
    pos += n;
    return v;
  };
  while (pos < b.size()) {
    const std::size_t at = pos;
    int code = 0;
    if (wide) {
      if (auto s = need(2, at); !s) return s;
      code = static_cast<int>(static_cast<std::int16_t>(u(2)));
    } else {
      code = static_cast<int>(u(1));
      if (code == 255) {
        if (auto s = need(2, at); !s) return s;
        code = static_cast<int>(static_cast<std::int16_t>(u(2)));
      }
    }
    Group g{code, {}, at};
    switch (TypeOf(code)) {
      case BinType::kString: {
        const std::size_t end = b.find('\0', pos);
        if (end == std::string_view::npos)
          return InvalidArgument(src + ": byte offset " + std::to_string(at) + ": unterminated string");
        g.value = std::string(b.substr(pos, end - pos));
        pos = end + 1;
        break;
      }
      case BinType::kDouble: {
        if (auto s = need(8, at); !s) return s;
        const std::uint64_t bits = u(8);
        double d;
        std::memcpy(&d, &bits, 8);
        char buf[40];
        std::snprintf(buf, sizeof buf, "%.17g", d);
        g.value = buf;
        break;
      }
      case BinType::kInt16:
        if (auto s = need(2, at); !s) return s;
        g.value = std::to_string(static_cast<std::int16_t>(u(2)));
        break;
      case BinType::kInt32:
        if (auto s = need(4, at); !s) return s;
        g.value = std::to_string(static_cast<std::int32_t>(u(4)));
        break;
      case BinType::kInt64:
        if (auto s = need(8, at); !s) return s;
        g.value = std::to_string(static_cast<std::int64_t>(u(8)));
        break;
      case BinType::kBool:
        if (auto s = need(1, at); !s) return s;
        g.value = std::to_string(u(1));
        break;
      case BinType::kChunk: {
        if (auto s = need(1, at); !s) return s;
        const std::size_t n = u(1);
        if (auto s = need(n, at); !s) return s;
        pos += n;
        break;
      }
      case BinType::kUnknown:
        return InvalidArgument(src + ": byte offset " + std::to_string(at) + ": unknown group code " +
                               std::to_string(code) + " in the binary DXF");
    }
    out.g.push_back(std::move(g));
    if (code == 0 && out.g.back().value == "EOF") break;
  }
  return {};
}

// ---- geometry ----

// The arbitrary axis algorithm: the OCS axes for an extrusion direction.
struct Ocs {
  Eigen::Vector3d ax, ay, az;
  Eigen::Vector3d ToWcs(double x, double y, double z) const { return x * ax + y * ay + z * az; }
};

Ocs MakeOcs(Eigen::Vector3d n) {
  Ocs o;
  o.az = n.normalized();
  if (std::fabs(o.az.x()) < 1.0 / 64 && std::fabs(o.az.y()) < 1.0 / 64)
    o.ax = Eigen::Vector3d::UnitY().cross(o.az).normalized();
  else
    o.ax = Eigen::Vector3d::UnitZ().cross(o.az).normalized();
  o.ay = o.az.cross(o.ax);
  return o;
}

struct Tess {
  double tol = 0.01;  // in file units
  int max_segments = 4096;
  mutable bool capped = false;  // max_segments kept an arc from meeting the tolerance
  int Segments(double radius, double angle) const {
    const double a = std::fabs(angle);
    const double full = a / (2 * M_PI);
    double n = std::ceil(full * 8);
    if (tol < radius) n = std::max(n, std::ceil(a / (2 * std::acos(1 - tol / radius))));
    if (n > std::ceil(full * max_segments)) {
      n = std::ceil(full * max_segments);
      capped = true;
    }
    return static_cast<int>(std::max(1.0, std::min(n, 1e6)));
  }
};

// Appends the points of the edge p0 -> p1 with `bulge` after p0 (p1 itself not included).
void AddBulgeEdge(const Eigen::Vector2d& p0, const Eigen::Vector2d& p1, double bulge, const Tess& t,
                  std::vector<Eigen::Vector2d>& out) {
  out.push_back(p0);
  const double c = (p1 - p0).norm();
  if (bulge == 0 || !(c > 0)) return;
  const double theta = 4 * std::atan(bulge);
  const double half = theta / 2;
  const double r = c / (2 * std::fabs(std::sin(half)));
  const Eigen::Vector2d u = (p1 - p0) / c;
  const Eigen::Vector2d left(-u.y(), u.x());
  const Eigen::Vector2d center = 0.5 * (p0 + p1) + left * ((c / 2) / std::tan(half));
  const double a0 = std::atan2(p0.y() - center.y(), p0.x() - center.x());
  const int n = t.Segments(r, theta);
  for (int k = 1; k < n; ++k) {
    const double a = a0 + theta * k / n;
    out.emplace_back(center.x() + r * std::cos(a), center.y() + r * std::sin(a));
  }
}

// Cleans a closed OCS outline: consecutive duplicates (and a closing point equal to the
// first) removed, made counterclockwise. Returns an error text, empty on success.
std::string CleanOutline(std::vector<Eigen::Vector2d>& poly) {
  std::vector<Eigen::Vector2d> p;
  for (const auto& q : poly)
    if (p.empty() || q != p.back()) p.push_back(q);
  while (p.size() > 1 && p.front() == p.back()) p.pop_back();
  if (p.size() < 3) return "the outline has fewer than 3 distinct points";
  const double area = PolygonSignedArea(p);
  if (!(area != 0) || !std::isfinite(area)) return "the outline encloses no area";
  if (area < 0) std::reverse(p.begin(), p.end());
  poly = std::move(p);
  return {};
}

// Ray-crossing point-in-polygon (outlines of one layer must not cross or touch).
bool Inside(const Eigen::Vector2d& q, const std::vector<Eigen::Vector2d>& poly) {
  bool in = false;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const auto& a = poly[i];
    const auto& b = poly[j];
    if ((a.y() > q.y()) != (b.y() > q.y()) && q.x() < (b.x() - a.x()) * (q.y() - a.y()) / (b.y() - a.y()) + a.x())
      in = !in;
  }
  return in;
}

// Joins a clockwise hole into the counterclockwise polygon `merged` (points `pts`, entries
// are point indices) by a bridge from the hole's rightmost vertex to a visible vertex of
// `merged` (the ray-casting construction); false when no bridge is found.
bool BridgeHole(const std::vector<Eigen::Vector2d>& pts, std::vector<std::uint32_t>& merged,
                const std::vector<std::uint32_t>& hole) {
  std::size_t hm = 0;
  for (std::size_t k = 1; k < hole.size(); ++k)
    if (pts[hole[k]].x() > pts[hole[hm]].x()) hm = k;
  const Eigen::Vector2d m = pts[hole[hm]];
  double best = HUGE_VAL;
  std::size_t edge = SIZE_MAX;
  for (std::size_t i = 0; i < merged.size(); ++i) {
    const Eigen::Vector2d& a = pts[merged[i]];
    const Eigen::Vector2d& b = pts[merged[(i + 1) % merged.size()]];
    if ((a.y() > m.y()) == (b.y() > m.y()) && a.y() != m.y() && b.y() != m.y()) continue;
    if (a.y() == b.y()) continue;  // horizontal: its ends are tested as the other edges' ends
    const double x = a.x() + (m.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y());
    if (x >= m.x() && x < best && std::min(a.y(), b.y()) <= m.y() && m.y() <= std::max(a.y(), b.y())) {
      best = x;
      edge = i;
    }
  }
  if (edge == SIZE_MAX) return false;
  const std::size_t ia = edge, ib = (edge + 1) % merged.size();
  std::size_t cand = pts[merged[ia]].x() > pts[merged[ib]].x() ? ia : ib;
  const Eigen::Vector2d hit(best, m.y());
  const Eigen::Vector2d pc = pts[merged[cand]];
  if (pc != hit) {
    // A vertex inside the triangle (m, hit, pc) would block the view: take the one closest
    // in angle to the ray.
    double best_tan = HUGE_VAL;
    for (std::size_t i = 0; i < merged.size(); ++i) {
      const Eigen::Vector2d& r = pts[merged[i]];
      if (i == cand || r.x() <= m.x()) continue;
      const double s1 = (hit - m).x() * (r - m).y() - (hit - m).y() * (r - m).x();
      const double s2 = (pc - hit).x() * (r - hit).y() - (pc - hit).y() * (r - hit).x();
      const double s3 = (m - pc).x() * (r - pc).y() - (m - pc).y() * (r - pc).x();
      const bool inside = (s1 >= 0 && s2 >= 0 && s3 >= 0) || (s1 <= 0 && s2 <= 0 && s3 <= 0);
      if (!inside) continue;
      const double t = std::fabs(r.y() - m.y()) / (r.x() - m.x());
      if (t < best_tan) {
        best_tan = t;
        cand = i;
      }
    }
  }
  // A bridge end that earlier bridges duplicated appears several times in `merged`: take
  // the copy whose interior wedge holds the direction to m (else the new bridge would cross
  // an old one).
  {
    const Eigen::Vector2d pv = pts[merged[cand]];
    const auto cross = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
      return (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
    };
    const std::size_t k = merged.size();
    for (std::size_t i = 0; i < k; ++i) {
      if (pts[merged[i]] != pv) continue;
      const Eigen::Vector2d& prev = pts[merged[(i + k - 1) % k]];
      const Eigen::Vector2d& next = pts[merged[(i + 1) % k]];
      const double l1 = cross(prev, pv, m), l2 = cross(pv, next, m);
      const bool in = cross(prev, pv, next) > 0 ? (l1 > 0 && l2 > 0) : (l1 > 0 || l2 > 0);
      if (in) {
        cand = i;
        break;
      }
    }
  }
  std::vector<std::uint32_t> out;
  out.reserve(merged.size() + hole.size() + 2);
  out.insert(out.end(), merged.begin(), merged.begin() + static_cast<std::ptrdiff_t>(cand) + 1);
  for (std::size_t k = 0; k <= hole.size(); ++k) out.push_back(hole[(hm + k) % hole.size()]);
  out.push_back(merged[cand]);
  out.insert(out.end(), merged.begin() + static_cast<std::ptrdiff_t>(cand) + 1, merged.end());
  merged = std::move(out);
  return true;
}

// A prism over a counterclockwise outer outline with counterclockwise holes inside it,
// z from z0 to z1 (z0 < z1) in the OCS. Returns false when a cap had to be fan-triangulated.
bool AddPrism(const std::vector<Eigen::Vector2d>& outer, const std::vector<const std::vector<Eigen::Vector2d>*>& holes,
              double z0, double z1, const Ocs& ocs, TriangleSurface& s) {
  // All ring points in one array: the outer, then each hole reversed (clockwise).
  std::vector<Eigen::Vector2d> pts(outer);
  std::vector<std::vector<std::uint32_t>> rings(1);
  for (std::uint32_t i = 0; i < outer.size(); ++i) rings[0].push_back(i);
  for (const auto* h : holes) {
    rings.emplace_back();
    for (auto it = h->rbegin(); it != h->rend(); ++it) {
      rings.back().push_back(static_cast<std::uint32_t>(pts.size()));
      pts.push_back(*it);
    }
  }
  const auto n = static_cast<std::uint32_t>(pts.size());
  const std::uint32_t base = static_cast<std::uint32_t>(s.vertex_count());
  for (const auto& q : pts) s.add_vertex(ocs.ToWcs(q.x(), q.y(), z0));
  for (const auto& q : pts) s.add_vertex(ocs.ToWcs(q.x(), q.y(), z1));
  for (const auto& ring : rings)
    for (std::size_t k = 0; k < ring.size(); ++k) {
      const std::uint32_t i = ring[k], j = ring[(k + 1) % ring.size()];
      s.add_triangle(base + i, base + j, base + n + j);
      s.add_triangle(base + i, base + n + j, base + n + i);
    }
  // Caps: the holes bridged into the outer, rightmost hole first, then ear clipping.
  std::vector<std::size_t> order;
  for (std::size_t r = 1; r < rings.size(); ++r) order.push_back(r);
  const auto max_x = [&](std::size_t r) {
    double x = -HUGE_VAL;
    for (std::uint32_t i : rings[r]) x = std::max(x, pts[i].x());
    return x;
  };
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return max_x(a) > max_x(b); });
  std::vector<std::uint32_t> merged = rings[0];
  bool ok = true;
  for (std::size_t r : order) ok = BridgeHole(pts, merged, rings[r]) && ok;
  std::vector<Eigen::Vector2d> poly;
  poly.reserve(merged.size());
  for (std::uint32_t i : merged) poly.push_back(pts[i]);
  std::vector<std::array<std::uint32_t, 3>> cap;
  if (!TriangulatePolygon(poly, cap)) ok = false;
  for (const auto& t : cap) {
    const std::uint32_t a = merged[t[0]], b = merged[t[1]], c = merged[t[2]];
    s.add_triangle(base + a, base + c, base + b);          // bottom, facing -z
    s.add_triangle(base + n + a, base + n + b, base + n + c);  // top, +z
  }
  return ok;
}

double InsunitsToMm(int u, bool& known) {
  static const double kMm[] = {1.0,  25.4, 304.8, 1609344.0, 1.0, 10.0, 1000.0, 1e6, 25.4e-6, 0.0254, 914.4,
                               1e-7, 1e-6, 1e-3,  100.0,     1e4, 1e5,  1e12,   1.495978707e14,
                               9.4607304725808e18, 3.0856775814913673e19};
  known = u >= 1 && u <= 20;
  return known ? kMm[u] : 1.0;
}

// INSERT limits (io/geometry_readers.h): nesting depth, copies of one (MINSERT) INSERT, the
// triangles and vertices all INSERTs of one file may make (checked before the copies are
// made), and the entities read inside blocks (each block is read once per layer and
// tolerance, so this bounds the time of blocks nested many ways).
constexpr std::size_t kMaxInsertDepth = 16;
constexpr long long kMaxInsertCopies = 100'000;
constexpr std::size_t kMaxInsertedTriangles = 20'000'000;
constexpr std::size_t kMaxInsertedVertices = 3 * kMaxInsertedTriangles;
constexpr std::size_t kMaxBlockEntities = 10'000'000;

struct Reader {
  Reader(const Groups& g, const DxfOptions& o, const std::string& s) : gs(g), opt(o), src(s) {}
  const Groups& gs;
  const DxfOptions& opt;
  const std::string& src;
  Tess tess;
  DxfRead out;
  std::map<std::string, std::size_t> layer_index;  // upper-case name -> out.layers
  std::map<std::string, std::size_t> unsupported;
  std::map<std::string, std::size_t> other_layers;  // entities skipped by the layer filter
  std::size_t fans = 0;
  std::string first_fan;

  // Blocks (the BLOCKS section) by upper-case name: their BLOCK entity and entities' groups.
  struct Block {
    std::string name;         // as written
    std::size_t header;       // the group of its BLOCK entity (its base point is read when used)
    std::size_t begin, end;   // the groups of its entities: [begin, end), end at its ENDBLK
  };
  // A block read into bodies in block coordinates, for one layer-0 layer and tolerance.
  struct ReadBlock {
    std::vector<DxfLayer> layers;  // only layers with triangles
    std::map<std::string, std::size_t> unsupported, other_layers;
    std::size_t fans = 0, holes_made = 0;
    std::string first_fan;
    bool capped = false;
  };
  // What every reader of one file shares (the top reader's): the blocks, the blocks read so
  // far, and the budgets' counts.
  struct Shared {
    std::map<std::string, Block> blocks;
    std::map<std::string, ReadBlock> read;  // key: block, layer-0 layer, tolerance
    std::size_t triangles = 0, vertices = 0, block_entities = 0;
  };
  Shared own_shared;
  Shared* shared = &own_shared;
  // Inside a block: the entities on layer 0 take the INSERT's layer (as in CAD programs).
  std::string layer0_as;
  std::vector<std::string> inserting;  // the blocks being expanded, outermost first (upper case)

  // The group range of one entity: [begin, end).
  struct Entity {
    Entity(std::size_t b, std::size_t e, std::string t) : begin(b), end(e), type(std::move(t)) {}
    std::size_t begin, end;
    std::string type, layer = "0", handle;
    double thickness = 0;
    Eigen::Vector3d extrusion = Eigen::Vector3d::UnitZ();
  };

  std::string Describe(const Entity& e) const {
    std::string d = e.type + " entity";
    d += e.handle.empty() ? " (" : " (handle " + e.handle + ", ";
    return d + gs.Place(gs.g[e.begin].where) + ")";
  }

  Error Bad(const Entity& e, const std::string& what, std::size_t group = SIZE_MAX) const {
    std::string m = src + ": " + Describe(e) + ": ";
    if (group != SIZE_MAX && group < gs.g.size() && group != e.begin) m += gs.Place(gs.g[group].where) + ": ";
    return InvalidArgument(m + what);
  }

  Result<double> Num_(const Entity& e, std::size_t i) const {
    const auto d = detail::ParseDouble(gs.g[i].value);
    if (!d || !std::isfinite(*d))
      return Bad(e, "group " + std::to_string(gs.g[i].code) + ": invalid or non-finite number " +
                        detail::Quote(gs.g[i].value), i);
    return *d;
  }
  Result<long long> Int_(const Entity& e, std::size_t i) const {
    const auto v = detail::ParseInt(gs.g[i].value);
    if (!v) return Bad(e, "group " + std::to_string(gs.g[i].code) + ": invalid integer " + detail::Quote(gs.g[i].value), i);
    return *v;
  }

  // Layer and handle; with `numeric`, thickness and extrusion too (only for the entities
  // made into bodies: a malformed number in an unsupported entity is not an error).
  Status Common(Entity& e, bool numeric = true) const {
    for (std::size_t i = e.begin + 1; i < e.end; ++i) {
      const int c = gs.g[i].code;
      if (c == 8) e.layer = std::string(detail::Trim(gs.g[i].value));
      else if (c == 5) e.handle = std::string(detail::Trim(gs.g[i].value));
      else if (numeric && (c == 39 || c == 210 || c == 220 || c == 230)) {
        auto d = Num_(e, i);
        if (!d) return d.error();
        if (c == 39) e.thickness = *d;
        else e.extrusion[(c - 210) / 10] = *d;
      }
    }
    if (!layer0_as.empty() && e.layer == "0") e.layer = layer0_as;
    if (numeric && !(e.extrusion.norm() > 0)) return Bad(e, "the extrusion direction (210/220/230) is zero");
    return {};
  }

  TriangleSurface& Layer(const Entity& e) { return Layer(e.layer, 1); }
  TriangleSurface& Layer(const std::string& name, std::size_t entities) {
    const std::string key = Upper(name);
    auto it = layer_index.find(key);
    if (it == layer_index.end()) {
      it = layer_index.emplace(key, out.layers.size()).first;
      out.layers.push_back({name, {}, 0});
      out.layers.back().surface.name = name;
    }
    out.layers[it->second].entities += entities;
    return out.layers[it->second].surface;
  }

  bool Wanted(const Entity& e) const { return opt.layer.empty() || Upper(e.layer) == Upper(opt.layer); }

  Status Face3d(const Entity& e) {
    Eigen::Vector3d c[4] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(),
                            Eigen::Vector3d::Zero()};
    bool have4 = false;
    for (std::size_t i = e.begin + 1; i < e.end; ++i) {
      const int code = gs.g[i].code;
      if (code >= 10 && code <= 33 && code % 10 <= 3) {
        auto d = Num_(e, i);
        if (!d) return d.error();
        c[code % 10][code / 10 - 1] = *d;
        if (code % 10 == 3) have4 = true;
      }
    }
    TriangleSurface& s = Layer(e);
    std::uint32_t id[4];
    for (int k = 0; k < 4; ++k) id[k] = s.add_vertex(c[k]);
    s.add_triangle(id[0], id[1], id[2]);
    if (have4 && c[3] != c[2]) s.add_triangle(id[0], id[2], id[3]);
    return {};
  }

  // LWPOLYLINE: points with bulges, closed flag, elevation.
  Status LwPolyline(const Entity& e) {
    std::vector<Eigen::Vector2d> pts;
    std::vector<double> bulge;
    double elevation = 0;
    long long flags = 0;
    for (std::size_t i = e.begin + 1; i < e.end; ++i) {
      const int code = gs.g[i].code;
      if (code == 10 || code == 20 || code == 42 || code == 38) {
        auto d = Num_(e, i);
        if (!d) return d.error();
        if (code == 10) {
          pts.emplace_back(*d, 0.0);
          bulge.push_back(0.0);
        } else if (code == 38) {
          elevation = *d;
        } else if (pts.empty()) {
          return Bad(e, "group " + std::to_string(code) + " before the first vertex", i);
        } else if (code == 20) {
          pts.back().y() = *d;
        } else {
          bulge.back() = *d;
        }
      } else if (code == 70) {
        auto v = Int_(e, i);
        if (!v) return v.error();
        flags = *v;
      }
    }
    if (!(flags & 1) || e.thickness == 0) {
      ++unsupported["LWPOLYLINE (open or without thickness)"];
      return {};
    }
    return Outline(e, pts, bulge, elevation);
  }

  Status Outline(const Entity& e, const std::vector<Eigen::Vector2d>& pts, const std::vector<double>& bulge,
                 double elevation) {
    std::vector<Eigen::Vector2d> poly;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      AddBulgeEdge(pts[i], pts[(i + 1) % pts.size()], bulge[i], tess, poly);
      if (poly.size() > 10'000'000) return Bad(e, "the outline has too many points after arc tessellation");
    }
    return AddOutline(e, std::move(poly), elevation);
  }

  // 2.5D outlines wait until the end of the file: nested ones on one layer, with the same
  // extrusion direction, elevation and thickness, are holes (even-odd).
  struct PendingOutline {
    std::size_t layer;
    Eigen::Vector3d direction;
    double z0, z1;
    std::vector<Eigen::Vector2d> ring;  // counterclockwise
    std::string where;
  };
  std::vector<PendingOutline> pending;

  Status AddOutline(const Entity& e, std::vector<Eigen::Vector2d> poly, double elevation) {
    if (const std::string err = CleanOutline(poly); !err.empty()) return Bad(e, err);
    double z0 = elevation, z1 = elevation + e.thickness;
    if (z1 < z0) std::swap(z0, z1);
    Layer(e);
    pending.push_back({layer_index.at(Upper(e.layer)), e.extrusion.normalized(), z0, z1, std::move(poly), Describe(e)});
    return {};
  }

  void BuildPrisms() {
    std::vector<char> done(pending.size(), 0);
    for (std::size_t g = 0; g < pending.size(); ++g) {
      if (done[g]) continue;
      std::vector<std::size_t> group;
      for (std::size_t k = g; k < pending.size(); ++k) {
        const PendingOutline& a = pending[g];
        const PendingOutline& b = pending[k];
        if (!done[k] && a.layer == b.layer && a.direction == b.direction && a.z0 == b.z0 && a.z1 == b.z1) {
          group.push_back(k);
          done[k] = 1;
        }
      }
      // Depth = how many outlines of the group contain this one; parent = the container one
      // level up. Even depth: a solid; odd: a hole in its parent.
      std::vector<int> depth(group.size(), 0);
      std::vector<std::size_t> parent(group.size(), SIZE_MAX);
      std::vector<Eigen::AlignedBox2d> box(group.size());
      for (std::size_t i = 0; i < group.size(); ++i)
        for (const auto& q : pending[group[i]].ring) box[i].extend(q);
      const auto contains = [&](std::size_t j, std::size_t i) {  // outline j contains outline i
        const Eigen::Vector2d& q = pending[group[i]].ring[0];
        return i != j && box[j].contains(q) && Inside(q, pending[group[j]].ring);
      };
      for (std::size_t i = 0; i < group.size(); ++i)
        for (std::size_t j = 0; j < group.size(); ++j)
          if (contains(j, i)) ++depth[i];
      for (std::size_t i = 0; i < group.size(); ++i)
        for (std::size_t j = 0; j < group.size(); ++j)
          if (depth[j] == depth[i] - 1 && contains(j, i)) parent[i] = j;
      for (std::size_t i = 0; i < group.size(); ++i) {
        if (depth[i] % 2 != 0) continue;
        std::vector<const std::vector<Eigen::Vector2d>*> holes;
        for (std::size_t j = 0; j < group.size(); ++j)
          if (depth[j] % 2 == 1 && parent[j] == i) holes.push_back(&pending[group[j]].ring);
        const PendingOutline& o = pending[group[i]];
        if (!AddPrism(o.ring, holes, o.z0, o.z1, MakeOcs(o.direction), out.layers[o.layer].surface) && fans++ == 0)
          first_fan = o.where;
        if (!holes.empty()) ++holes_made;
      }
    }
  }
  std::size_t holes_made = 0;

  Status Circle(const Entity& e) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    double r = 0;
    for (std::size_t i = e.begin + 1; i < e.end; ++i) {
      const int code = gs.g[i].code;
      if (code == 10 || code == 20 || code == 30 || code == 40) {
        auto d = Num_(e, i);
        if (!d) return d.error();
        if (code == 40) r = *d;
        else c[code / 10 - 1] = *d;
      }
    }
    if (e.thickness == 0) {
      ++unsupported["CIRCLE (without thickness)"];
      return {};
    }
    if (!(r > 0)) return Bad(e, "the radius (40) must be > 0, got " + Num(r));
    const int n = std::max(3, tess.Segments(r, 2 * M_PI));
    std::vector<Eigen::Vector2d> poly;
    for (int k = 0; k < n; ++k)
      poly.emplace_back(c.x() + r * std::cos(2 * M_PI * k / n), c.y() + r * std::sin(2 * M_PI * k / n));
    return AddOutline(e, std::move(poly), c.z());
  }

  Status Mesh(const Entity& e) {
    std::vector<Eigen::Vector3d> verts;
    std::vector<long long> faces;
    for (std::size_t i = e.begin + 1; i < e.end; ++i) {
      const int code = gs.g[i].code;
      if (code == 92) {
        auto n = Int_(e, i);
        if (!n) return n.error();
        if (*n < 0 || static_cast<std::size_t>(*n) > (e.end - i - 1) / 3)
          return Bad(e, "vertex count " + std::to_string(*n) + " does not fit the entity", i);
        for (long long k = 0; k < *n; ++k) {
          Eigen::Vector3d p;
          for (int a = 0; a < 3; ++a) {
            ++i;
            if (gs.g[i].code != 10 + 10 * a) return Bad(e, "expected group " + std::to_string(10 + 10 * a) + " of vertex " + std::to_string(k), i);
            auto d = Num_(e, i);
            if (!d) return d.error();
            p[a] = *d;
          }
          verts.push_back(p);
        }
      } else if (code == 93) {
        auto n = Int_(e, i);
        if (!n) return n.error();
        if (*n < 0 || static_cast<std::size_t>(*n) >= e.end - i)
          return Bad(e, "face list size " + std::to_string(*n) + " does not fit the entity", i);
        for (long long k = 0; k < *n; ++k) {
          ++i;
          if (gs.g[i].code != 90) return Bad(e, "expected group 90 in the face list", i);
          auto v = Int_(e, i);
          if (!v) return v.error();
          faces.push_back(*v);
        }
      }
    }
    TriangleSurface& s = Layer(e);
    const auto base = static_cast<std::uint32_t>(s.vertex_count());
    for (const auto& p : verts) s.add_vertex(p);
    std::vector<std::uint32_t> ids;
    for (std::size_t k = 0; k < faces.size();) {
      const long long n = faces[k];
      if (n < 3 || static_cast<std::size_t>(n) > faces.size() - k - 1)
        return Bad(e, "face " + std::to_string(k) + " of the face list has a bad vertex count " + std::to_string(n));
      ids.clear();
      for (long long j = 1; j <= n; ++j) {
        const long long v = faces[k + j];
        if (v < 0 || static_cast<std::size_t>(v) >= verts.size())
          return Bad(e, "a face refers to vertex " + std::to_string(v) + ", but the mesh has " +
                            std::to_string(verts.size()) + " vertices");
        ids.push_back(base + static_cast<std::uint32_t>(v));
      }
      if (!AddPolygon(s, ids) && fans++ == 0) first_fan = Describe(e);
      k += static_cast<std::size_t>(n) + 1;
    }
    return {};
  }

  // POLYLINE with its VERTEX entities (already split out by the caller).
  Status Polyline(const Entity& e, const std::vector<Entity>& vertices) {
    long long flags = 0, m = 0, n = 0;
    double elevation = 0;
    for (std::size_t i = e.begin + 1; i < e.end; ++i) {
      const int code = gs.g[i].code;
      if (code == 70 || code == 71 || code == 72) {
        auto v = Int_(e, i);
        if (!v) return v.error();
        (code == 70 ? flags : code == 71 ? m : n) = *v;
      } else if (code == 30) {
        auto d = Num_(e, i);
        if (!d) return d.error();
        elevation = *d;
      }
    }
    struct V {
      Eigen::Vector3d p = Eigen::Vector3d::Zero();
      double bulge = 0;
      long long flags = 0;
      long long idx[4] = {0, 0, 0, 0};
    };
    std::vector<V> vs;
    for (const Entity& ve : vertices) {
      V v;
      for (std::size_t i = ve.begin + 1; i < ve.end; ++i) {
        const int code = gs.g[i].code;
        if (code == 10 || code == 20 || code == 30 || code == 42) {
          auto d = Num_(ve, i);
          if (!d) return d.error();
          if (code == 42) v.bulge = *d;
          else v.p[code / 10 - 1] = *d;
        } else if (code == 70 || (code >= 71 && code <= 74)) {
          auto x = Int_(ve, i);
          if (!x) return x.error();
          if (code == 70) v.flags = *x;
          else v.idx[code - 71] = *x;
        }
      }
      vs.push_back(v);
    }
    if (flags & 64) {  // polyface mesh
      TriangleSurface& s = Layer(e);
      std::vector<std::uint32_t> ids_of;  // location vertices
      const auto base = static_cast<std::uint32_t>(s.vertex_count());
      for (const V& v : vs)
        if ((v.flags & 64) || !(v.flags & 128)) {
          s.add_vertex(v.p);
          ids_of.push_back(static_cast<std::uint32_t>(ids_of.size()));
        }
      std::vector<std::uint32_t> ids;
      for (std::size_t k = 0; k < vs.size(); ++k) {
        const V& v = vs[k];
        if (!((v.flags & 128) && !(v.flags & 64))) continue;
        ids.clear();
        for (long long raw : v.idx) {
          if (raw == 0) continue;
          const long long i = std::llabs(raw) - 1;
          if (i < 0 || static_cast<std::size_t>(i) >= ids_of.size())
            return Bad(vertices[k], "polyface face refers to vertex " + std::to_string(std::llabs(raw)) +
                                        ", but the mesh has " + std::to_string(ids_of.size()) + " vertices");
          const std::uint32_t id = base + static_cast<std::uint32_t>(i);
          if (ids.empty() || ids.back() != id) ids.push_back(id);
        }
        if (ids.size() >= 2 && ids.front() == ids.back()) ids.pop_back();
        if (ids.size() < 3) continue;  // a degenerate face record
        AddPolygon(s, ids);
      }
      return {};
    }
    if (flags & 16) {  // polygon mesh M x N
      if (m < 2 || n < 2 || static_cast<std::size_t>(m) * static_cast<std::size_t>(n) != vs.size())
        return Bad(e, "polygon mesh of " + std::to_string(m) + " x " + std::to_string(n) + " vertices has " +
                          std::to_string(vs.size()) + " VERTEX records");
      TriangleSurface& s = Layer(e);
      const auto base = static_cast<std::uint32_t>(s.vertex_count());
      for (const V& v : vs) s.add_vertex(v.p);
      const bool closed_m = flags & 1, closed_n = flags & 32;
      const auto id = [&](long long i, long long j) { return base + static_cast<std::uint32_t>((i % m) * n + (j % n)); };
      for (long long i = 0; i < (closed_m ? m : m - 1); ++i)
        for (long long j = 0; j < (closed_n ? n : n - 1); ++j) {
          s.add_triangle(id(i, j), id(i + 1, j), id(i + 1, j + 1));
          s.add_triangle(id(i, j), id(i + 1, j + 1), id(i, j + 1));
        }
      return {};
    }
    if (flags & 8) {
      ++unsupported["POLYLINE (3D polyline)"];
      return {};
    }
    if (!(flags & 1) || e.thickness == 0) {
      ++unsupported["POLYLINE (open or without thickness)"];
      return {};
    }
    std::vector<Eigen::Vector2d> pts;
    std::vector<double> bulge;
    for (const V& v : vs) {
      pts.emplace_back(v.p.x(), v.p.y());
      bulge.push_back(v.bulge);
    }
    if (pts.size() < 3) return Bad(e, "a closed outline needs at least 3 vertices, found " + std::to_string(pts.size()));
    return Outline(e, pts, bulge, elevation);
  }

  std::size_t EntityEnd(std::size_t from) const {
    std::size_t j = from + 1;
    while (j < gs.g.size() && gs.g[j].code != 0) ++j;
    return j;
  }
  std::string TypeAt(std::size_t i) const { return Upper(detail::Trim(gs.g[i].value)); }

  // The entities in the groups [i, end) (of the ENTITIES section, or of a block).
  Status Entities(std::size_t i, std::size_t end) {
    const auto& g = gs.g;
    while (i < end) {
      if (g[i].code != 0) {
        ++i;
        continue;
      }
      const std::string type = TypeAt(i);
      if (!inserting.empty() && ++shared->block_entities > kMaxBlockEntities)
        return InvalidArgument(src + ": " + gs.Place(g[i].where) + ": the INSERTs read more than " +
                               std::to_string(kMaxBlockEntities) + " entities in blocks (blocks nested many ways: " +
                               Joined(inserting) + ")");
      Entity e{i, EntityEnd(i), type};
      const bool supported = type == "3DFACE" || type == "LWPOLYLINE" || type == "POLYLINE" || type == "CIRCLE" ||
                             type == "MESH" || type == "INSERT";
      if (auto s = Common(e, supported); !s) return s;
      std::vector<Entity> vertices;
      std::size_t next = e.end;
      if (type == "POLYLINE") {  // its VERTEX entities up to SEQEND
        while (next < end && TypeAt(next) == "VERTEX") {
          Entity v{next, EntityEnd(next), "VERTEX"};
          if (auto s = Common(v); !s) return s;
          vertices.push_back(v);
          next = v.end;
        }
        if (next < end && TypeAt(next) == "SEQEND") next = EntityEnd(next);
      }
      if (type == "INSERT") {  // its attributes (texts) up to SEQEND
        std::size_t attribs = 0;
        while (next < end && TypeAt(next) == "ATTRIB") {
          ++attribs;
          next = EntityEnd(next);
        }
        if (attribs > 0 && next < end && TypeAt(next) == "SEQEND") next = EntityEnd(next);
        if (attribs > 0) unsupported["ATTRIB"] += attribs;
      }
      // An INSERT is expanded whatever its layer: the layer filter applies to the block's
      // entities (on the INSERT's layer where they are on layer 0).
      if (type != "INSERT" && !Wanted(e)) {
        ++other_layers[type];
        i = next;
        continue;
      }
      Status st;
      if (type == "3DFACE") st = Face3d(e);
      else if (type == "LWPOLYLINE") st = LwPolyline(e);
      else if (type == "POLYLINE") st = Polyline(e, vertices);
      else if (type == "CIRCLE") st = Circle(e);
      else if (type == "MESH") st = Mesh(e);
      else if (type == "INSERT") st = Insert(e);
      else ++unsupported[type.substr(0, 40)];
      if (!st) return st;
      i = next;
    }
    return {};
  }

  // The BLOCKS section: each BLOCK's name and entities (up to its ENDBLK). The first block
  // of a name counts, as in CAD programs.
  void IndexBlocks(std::size_t i, std::size_t end) {
    const auto& g = gs.g;
    while (i < end) {
      if (g[i].code != 0 || TypeAt(i) != "BLOCK") {
        ++i;
        continue;
      }
      Block b{"", i, EntityEnd(i), EntityEnd(i)};
      for (std::size_t k = i + 1; k < b.begin; ++k)
        if (g[k].code == 2) b.name = std::string(detail::Trim(g[k].value));
      std::size_t j = b.begin;
      while (j < end && !(g[j].code == 0 && (TypeAt(j) == "ENDBLK" || TypeAt(j) == "BLOCK"))) ++j;
      b.end = j;
      if (!b.name.empty()) shared->blocks.emplace(Upper(b.name), std::move(b));
      i = j;
    }
  }

  // A warning for an INSERT that places nothing, naming it.
  Status SkipInsert(const Entity& e, const std::string& why) {
    out.warnings.push_back(Describe(e) + ": " + why + ": skipped");
    return {};
  }

  // INSERT (and MINSERT's rows x columns): the block's bodies, transformed. A block reader
  // reads the block's entities into bodies in block coordinates (its layer-0 entities on the
  // INSERT's layer; its outlines nest as holes among themselves), once per layer and
  // tolerance; then every copy is put in place: p -> OCS(extrusion) (point + R(rotation)
  // (column, row offset) + R(rotation) S(41, 42, 43) (p - base)), the triangles turned where
  // the scales mirror. The chord tolerance inside is divided by the largest scale, so the
  // chords keep it after scaling. An INSERT that cannot place anything (an undefined block, a
  // zero scale, no copies) is skipped with a warning: where its bodies were needed, the
  // missing layer says so.
  Status Insert(const Entity& e) {
    std::string name;
    Eigen::Vector3d at = Eigen::Vector3d::Zero(), scale = Eigen::Vector3d::Ones();
    double rotation = 0, column_spacing = 0, row_spacing = 0;
    long long columns = 1, rows = 1;
    for (std::size_t i = e.begin + 1; i < e.end; ++i) {
      const int code = gs.g[i].code;
      if (code == 2) {
        name = std::string(detail::Trim(gs.g[i].value));
      } else if (code == 10 || code == 20 || code == 30 || code == 41 || code == 42 || code == 43 || code == 50 ||
                 code == 44 || code == 45) {
        auto d = Num_(e, i);
        if (!d) return d.error();
        if (code <= 30) at[code / 10 - 1] = *d;
        else if (code <= 43) scale[code - 41] = *d;
        else if (code == 50) rotation = *d;
        else (code == 44 ? column_spacing : row_spacing) = *d;
      } else if (code == 70 || code == 71) {
        auto v = Int_(e, i);
        if (!v) return v.error();
        (code == 70 ? columns : rows) = *v;
      }
    }
    const std::string key = Upper(name);
    const auto it = shared->blocks.find(key);
    if (name.empty()) return SkipInsert(e, "no block name (group 2)");
    if (it == shared->blocks.end()) return SkipInsert(e, "block '" + name + "' is not defined in the BLOCKS section");
    if (!(scale.cwiseAbs().minCoeff() > 0))
      return SkipInsert(e, "a scale factor (41/42/43) is zero: " + Num(scale.x()) + ", " + Num(scale.y()) + ", " +
                               Num(scale.z()));
    if (columns < 1 || rows < 1)
      return SkipInsert(e, "MINSERT of " + std::to_string(columns) + " columns x " + std::to_string(rows) + " rows");
    if (std::find(inserting.begin(), inserting.end(), key) != inserting.end())
      return Bad(e, "block '" + name + "' inserts itself (through the blocks " + Joined(inserting) + ")");
    if (inserting.size() >= kMaxInsertDepth)
      return Bad(e, "INSERTs nested deeper than " + std::to_string(kMaxInsertDepth) + " blocks (" + Joined(inserting) + ")");
    if (columns > kMaxInsertCopies || rows > kMaxInsertCopies / columns)
      return Bad(e, "MINSERT of " + std::to_string(columns) + " columns x " + std::to_string(rows) +
                        " rows: more than " + std::to_string(kMaxInsertCopies) + " copies");
    const Block& block = it->second;
    Entity header{block.header, block.begin, "BLOCK"};
    Eigen::Vector3d base = Eigen::Vector3d::Zero();
    for (std::size_t k = block.header + 1; k < block.begin; ++k) {
      const int code = gs.g[k].code;
      if (code == 10 || code == 20 || code == 30) {
        auto d = Num_(header, k);
        if (!d) return d.error();
        base[code / 10 - 1] = *d;
      }
    }
    const double tol = tess.tol / scale.cwiseAbs().maxCoeff();
    auto got = ReadBlockOnce(block, key, e.layer, tol);
    if (!got) return got.error();
    const ReadBlock& inner = **got;
    for (const auto& [k, n] : inner.unsupported) unsupported[k] += n;
    for (const auto& [k, n] : inner.other_layers) other_layers[k] += n;
    if (inner.fans > 0 && fans == 0) first_fan = inner.first_fan + " in block '" + block.name + "'";
    fans += inner.fans;
    holes_made += inner.holes_made;
    tess.capped = tess.capped || inner.capped;
    // The budgets, before the copies take memory.
    const auto copies = static_cast<std::size_t>(columns * rows);
    std::size_t triangles = 0, vertices = 0;
    for (const DxfLayer& l : inner.layers) {
      triangles += l.surface.triangle_count();
      vertices += l.surface.vertex_count();
    }
    if (triangles == 0) return {};
    if (copies > (kMaxInsertedTriangles - shared->triangles) / triangles ||
        copies > (kMaxInsertedVertices - shared->vertices) / vertices)
      return Bad(e, "the INSERTs would make more than " + std::to_string(kMaxInsertedTriangles) + " triangles or " +
                        std::to_string(kMaxInsertedVertices) + " vertices (" + std::to_string(copies) + " copies of " +
                        std::to_string(triangles) + " triangles, " + std::to_string(vertices) + " vertices of block '" +
                        block.name + "')");
    shared->triangles += copies * triangles;
    shared->vertices += copies * vertices;
    const Ocs o = MakeOcs(e.extrusion);
    Eigen::Matrix3d ocs;
    ocs << o.ax, o.ay, o.az;
    const Eigen::Matrix3d turn = Eigen::AngleAxisd(rotation * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const Eigen::Matrix3d linear = ocs * turn * scale.asDiagonal();
    const bool mirrored = linear.determinant() < 0;
    for (long long r = 0; r < rows; ++r)
      for (long long c = 0; c < columns; ++c) {
        const Eigen::Vector3d place = at + turn * Eigen::Vector3d(c * column_spacing, r * row_spacing, 0);
        const Eigen::Vector3d shift = ocs * place - linear * base;
        for (const DxfLayer& l : inner.layers) {
          TriangleSurface& dst = Layer(l.name, l.entities);
          const auto first = static_cast<std::uint32_t>(dst.vertex_count());
          for (std::size_t v = 0; v < l.surface.vertex_count(); ++v) {
            const Eigen::Vector3d q = linear * l.surface.vertex(v) + shift;
            if (!q.allFinite())
              return Bad(e, "copy (column " + std::to_string(c) + ", row " + std::to_string(r) + ") of block '" +
                                block.name + "' lands outside the finite range (its scale, spacing or point)");
            dst.add_vertex(q);
          }
          const auto& t = l.surface.triangles;
          for (std::size_t k = 0; k + 2 < t.size(); k += 3)
            if (mirrored) dst.add_triangle(first + t[k], first + t[k + 2], first + t[k + 1]);
            else dst.add_triangle(first + t[k], first + t[k + 1], first + t[k + 2]);
        }
      }
    return {};
  }

  // `block` read in block coordinates with its layer-0 entities on `layer` and chord
  // tolerance `tol`: from the shared cache, or read now by a block reader.
  Result<const ReadBlock*> ReadBlockOnce(const Block& block, const std::string& key, const std::string& layer, double tol) {
    char t[32];
    std::snprintf(t, sizeof t, "%a", tol);
    const std::string id = key + '\n' + Upper(layer) + '\n' + t;
    if (auto f = shared->read.find(id); f != shared->read.end()) return &f->second;
    Reader inner(gs, opt, src);
    inner.tess = tess;
    inner.tess.tol = tol;
    inner.shared = shared;
    inner.layer0_as = layer;
    inner.inserting = inserting;
    inner.inserting.push_back(key);
    if (auto s = inner.Entities(block.begin, block.end); !s) return s.error();
    inner.BuildPrisms();
    ReadBlock rb;
    for (DxfLayer& l : inner.out.layers)
      if (l.surface.triangle_count() > 0) rb.layers.push_back(std::move(l));
    for (std::string& w : inner.out.warnings) out.warnings.push_back(std::move(w));  // skipped INSERTs inside
    rb.unsupported = std::move(inner.unsupported);
    rb.other_layers = std::move(inner.other_layers);
    rb.fans = inner.fans;
    rb.first_fan = inner.first_fan;
    rb.holes_made = inner.holes_made;
    rb.capped = inner.tess.capped;
    return &shared->read.emplace(id, std::move(rb)).first->second;
  }

  static std::string Joined(const std::vector<std::string>& names) {
    std::string s;
    for (const std::string& n : names) s += (s.empty() ? "" : " > ") + n;
    return s.empty() ? "none" : s;
  }

  Status Run() {
    const auto& g = gs.g;
    int header_units = -1;
    bool saw_entities = false;
    // The end of the section starting at group i: its ENDSEC (or EOF, or the next SECTION).
    const auto section_end = [&](std::size_t i) {
      std::size_t j = i + 1;
      while (j < g.size() && !(g[j].code == 0 && (TypeAt(j) == "ENDSEC" || TypeAt(j) == "EOF" || TypeAt(j) == "SECTION"))) ++j;
      return j;
    };
    const auto section_name = [&](std::size_t i) {
      return i + 1 < g.size() && g[i + 1].code == 2 ? Upper(detail::Trim(g[i + 1].value)) : std::string();
    };
    // The blocks first: INSERTs may come before the BLOCKS section.
    for (std::size_t i = 0; i < g.size(); ++i)
      if (g[i].code == 0 && TypeAt(i) == "SECTION" && section_name(i) == "BLOCKS") {
        const std::size_t j = section_end(i);
        IndexBlocks(i + 1, j);
        i = j - 1;  // a SECTION that ended it is looked at next
      }
    std::size_t i = 0;
    while (i < g.size()) {
      if (g[i].code != 0) {
        ++i;
        continue;
      }
      const std::string type = TypeAt(i);
      if (type == "EOF") break;
      if (type != "SECTION") {
        ++i;
        continue;
      }
      const std::string name = section_name(i);
      const std::size_t j = section_end(i);
      if (name == "HEADER") {
        for (std::size_t k = i + 1; k < j; ++k) {
          if (g[k].code == 9 && detail::Trim(g[k].value) == "$INSUNITS" && k + 1 < g.size() && g[k + 1].code == 70) {
            const auto v = detail::ParseInt(g[k + 1].value);
            if (!v)
              return InvalidArgument(src + ": " + gs.Place(g[k + 1].where) + ": $INSUNITS: invalid integer " +
                                     detail::Quote(g[k + 1].value));
            header_units = static_cast<int>(std::max<long long>(-1, std::min<long long>(*v, 1000)));
          }
        }
      } else if (name == "ENTITIES") {
        saw_entities = true;
        if (auto s = Entities(i + 1, j); !s) return s;
      }
      i = j < g.size() && TypeAt(j) != "ENDSEC" ? j : j + 1;  // a SECTION or EOF is looked at again
    }
    if (!saw_entities) return InvalidArgument(src + ": no ENTITIES section in the DXF input");
    BuildPrisms();

    // Units and scale.
    out.insunits = header_units;
    if (opt.scale > 0) {
      out.scale = opt.scale;
    } else {
      bool known = false;
      const double mm = InsunitsToMm(header_units, known);
      out.scale = known ? mm / opt.output_unit_mm : 1.0;
      if (!known)
        out.warnings.push_back(header_units < 0 ? "no $INSUNITS in the header: coordinates taken as they are (scale 1)"
                                                : "$INSUNITS " + std::to_string(header_units) +
                                                      " (unitless or unknown): coordinates taken as they are (scale 1)");
    }
    if (!unsupported.empty()) {
      std::string w = "unsupported DXF entities ignored:";
      bool first = true;
      for (const auto& [k, n] : unsupported) {
        w += (first ? " " : ", ") + k + " x" + std::to_string(n);
        first = false;
      }
      out.warnings.push_back(w);
    }
    if (tess.capped)
      out.warnings.push_back("some arcs needed more than " + std::to_string(tess.max_segments) +
                             " chords per full circle for the chord tolerance: they were limited to that, so their "
                             "chords stray farther than the tolerance");
    if (fans > 0)
      out.warnings.push_back(std::to_string(fans) + " polygon(s) are not simple and were fan-triangulated, the first in " +
                             first_fan);
    if (out.layers.empty()) {
      std::string what;
      for (const auto& [k, n] : unsupported) what += (what.empty() ? "" : ", ") + k + " x" + std::to_string(n);
      std::string m = src + ": no supported entity (3DFACE, POLYLINE polyface or mesh, MESH, closed LWPOLYLINE or "
                            "POLYLINE with thickness, CIRCLE with thickness, INSERT of a block holding them)";
      if (!opt.layer.empty()) m += " on layer '" + opt.layer + "'";
      m += what.empty() ? "" : "; found " + what;
      for (const std::string& w : out.warnings)  // INSERTs that placed nothing
        if (w.size() > 9 && w.compare(w.size() - 9, 9, ": skipped") == 0) m += "; " + w;
      if (!opt.layer.empty() && !other_layers.empty()) {
        std::size_t count = 0;
        for (const auto& kv : other_layers) count += kv.second;
        m += "; " + std::to_string(count) + " entities are on other layers";
      }
      return InvalidArgument(m);
    }
    if (out.scale != 1.0)
      for (auto& l : out.layers)
        for (double& v : l.surface.vertices) v *= out.scale;
    return {};
  }
};

}  // namespace

Result<DxfRead> ReadDxf(std::string_view b, const DxfOptions& options, std::string_view source) {
  const std::string src(source);
  if (!(options.scale >= 0) || !std::isfinite(options.scale))
    return InvalidArgument(src + ": the DXF scale must be a finite number >= 0 (0: from $INSUNITS), got " +
                           Num(options.scale));
  if (!(options.chord_tolerance > 0) || !std::isfinite(options.chord_tolerance))
    return InvalidArgument(src + ": the chord tolerance must be > 0, got " + Num(options.chord_tolerance));
  if (!(options.output_unit_mm > 0) || !std::isfinite(options.output_unit_mm))
    return InvalidArgument(src + ": the output unit must be > 0 mm, got " + Num(options.output_unit_mm));
  if (detail::Trim(b).empty()) return InvalidArgument(src + ": empty input (no DXF data)");
  Groups gs;
  if (b.size() >= kBinarySentinel.size() && b.substr(0, kBinarySentinel.size()) == kBinarySentinel) {
    if (auto s = TokenizeBinary(b, src, gs); !s) return s.error();
  } else if (b.substr(0, 18) == "AutoCAD Binary DXF") {
    return InvalidArgument(src + ": damaged binary DXF sentinel");
  } else {
    if (auto s = TokenizeAscii(b, src, gs); !s) return s.error();
  }
  Reader r(gs, options, src);
  r.tess.max_segments = std::max(8, std::min(options.max_arc_segments, 1'000'000));
  // The tolerance is in output units; the geometry is in file units until scaled. The
  // scale is known only after the header is read, so read the header's units first.
  {
    double scale = options.scale;
    if (!(scale > 0)) {
      scale = 1.0;
      for (std::size_t i = 0; i + 1 < gs.g.size(); ++i)
        if (gs.g[i].code == 9 && detail::Trim(gs.g[i].value) == "$INSUNITS" && gs.g[i + 1].code == 70) {
          const auto v = detail::ParseInt(gs.g[i + 1].value);
          bool known = false;
          const double mm = v ? InsunitsToMm(static_cast<int>(std::max<long long>(-1, std::min<long long>(*v, 1000))), known) : 1.0;
          if (known) scale = mm / options.output_unit_mm;
          break;
        }
    }
    r.tess.tol = options.chord_tolerance / scale;
  }
  if (auto s = r.Run(); !s) return s.error();
  return std::move(r.out);
}

Result<DxfRead> ReadDxf(std::istream& in, const DxfOptions& options, std::string_view source) {
  auto data = detail::ReadStream(in, source);
  if (!data) return data.error();
  return ReadDxf(std::string_view(*data), options, source);
}

Result<DxfRead> ReadDxfFile(const std::string& path, const DxfOptions& options) {
  auto data = detail::ReadWholeFile(path);
  if (!data) return data.error();
  return ReadDxf(std::string_view(*data), options, path);
}

}  // namespace hexmesh::io
