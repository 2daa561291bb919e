// Steps 3-4 of the pipeline: the base grid, the 27-tree refined by the bubbles' sizes,
// vertex balancing, and the closure that leaves every leaf a legal template pattern.
#include <algorithm>
#include <array>
#include <cmath>
#include <optional>

#include "core/bubbles.h"
#include "core/extrusion.h"
#include "core/format.h"
#include "core/hex_numbering.h"
#include "core/quality.h"
#include "core/refinement_plan.h"
#include "core/transition_templates.h"

namespace hexmesh {

void RefinementPlanDeleter::operator()(RefinementPlan* plan) const { delete plan; }

namespace {

using detail::Num;
using detail::Pow3;

struct IndexedBubble {
  Bubble b;
  std::string field;  // for messages
};

bool BoxMeetsSphere(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, const Bubble& b) {
  double d2 = 0;
  for (int a = 0; a < 3; ++a) {
    const double c = b.center[a];
    const double d = c < lo[a] ? lo[a] - c : (c > hi[a] ? c - hi[a] : 0.0);
    d2 += d * d;
  }
  return d2 <= b.radius * b.radius;
}

Error OverBudget(std::uint64_t at_least, std::uint64_t budget, const char* when) {
  return ResourceExhausted("the mesh would have at least " + std::to_string(at_least) +
                           " hexes (" + when + "), more than the budget of " + std::to_string(budget) +
                           " (density.maxElements or the server's cap); coarsen the bubbles or raise the budget");
}

// The part of a domain side an extruded solid's cap lies on: the side x[axis] = min (high
// false) or max (high true), within the solid's bounds on the other two axes.
struct CapOnSide {
  int axis = 0;
  bool high = false;
  double side = 0.0;       // the side's coordinate along the axis
  Eigen::Vector3d lo, hi;  // the solid's bounds (the axis's own coordinate unused)
  const SolidIndex* index = nullptr;  // the solid: its rim on the side is its cut with the side's plane
};

// The caps of extruded solids that lie on a domain side (within 1e-9 of the domain's
// extent: the tessellation's cap vertices sit on the cap plane itself).
std::vector<CapOnSide> CapsOnDomainSides(const PreparedSolids& solids, const Box& domain) {
  std::vector<CapOnSide> out;
  const double tol = 1e-9 * (domain.max - domain.min).maxCoeff();
  for (const auto& solid : solids.by_body) {
    if (!solid || !solid->fitted() || !solid->extrusion) continue;
    const std::optional<Extrusion>& e = solid->extrusion;
    const Box& b = solid->index->bounds();
    if (std::abs(e->low - domain.min[e->axis]) <= tol)
      out.push_back({e->axis, false, e->low, b.min, b.max, solid->index.get()});
    if (std::abs(e->high - domain.max[e->axis]) <= tol)
      out.push_back({e->axis, true, e->high, b.min, b.max, solid->index.get()});
  }
  return out;
}

class Refiner {
 public:
  Refiner(RefinementPlan& plan, const std::vector<Bubble>& bubbles, double base_size,
          std::uint64_t budget, const RunContext& ctx)
      : plan_(plan), bubbles_(bubbles), base_size_(base_size), budget_(budget), ctx_(ctx) {
    IndexBubbles();
  }

  // Initial refinement by size. Returns false on budget or cancel (error_ set).
  bool RefineBySize() {
    const auto& n = plan_.grid.n;
    // Each base cell starts from the bubbles the index finds meeting it (the same ones Visit
    // would keep of all; thin parts can add hundreds of thousands of bubbles).
    std::vector<const Bubble*> meeting;
    std::vector<int> candidates;
    for (int k = 0; k < n[2]; ++k) {
      if (ctx_.cancelled()) return Fail(Cancelled("cancelled during refinement"));
      ctx_.report("refine", 0.5 * k / n[2], "refining by bubble sizes");
      for (int j = 0; j < n[1]; ++j)
        for (int i = 0; i < n[0]; ++i) {
          Eigen::Vector3d lo, hi;
          CellBox(plan_, 0, i, j, k, &lo, &hi);
          meeting.clear();
          BubblesMeeting(lo, hi, &meeting);
          candidates.clear();
          for (const Bubble* b : meeting) candidates.push_back(static_cast<int>(b - bubbles_.data()));
          if (!Visit(0, i, j, k, lo, hi, candidates)) return false;
        }
    }
    return true;
  }

  // Vertex balance: every neighbour (26) of a split level-L cell exists, i.e. its parent is
  // split. Worklists per level hold newly split cells; levels are processed top-down since
  // a split at level L only forces splits at level L - 1.
  void Balance(std::vector<std::vector<std::uint64_t>>& work) {
    const auto& n = plan_.grid.n;
    for (int level = plan_.levels - 1; level >= 1; --level) {
      const std::uint64_t scale = Pow3(level);
      const std::int64_t ext[3] = {static_cast<std::int64_t>(n[0] * scale), static_cast<std::int64_t>(n[1] * scale),
                                   static_cast<std::int64_t>(n[2] * scale)};
      auto& list = work[level];
      while (!list.empty()) {
        const std::uint64_t key = list.back();
        list.pop_back();
        const auto c = plan_.cell_packing.Unpack(key);
        for (int dz = -1; dz <= 1; ++dz)
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
              const std::int64_t x = static_cast<std::int64_t>(c[0]) + dx;
              const std::int64_t y = static_cast<std::int64_t>(c[1]) + dy;
              const std::int64_t z = static_cast<std::int64_t>(c[2]) + dz;
              if (x < 0 || y < 0 || z < 0 || x >= ext[0] || y >= ext[1] || z >= ext[2]) continue;
              const std::uint64_t parent = plan_.CellKey(x / 3, y / 3, z / 3);
              if (SplitCell(level - 1, parent)) work[level - 1].push_back(parent);
            }
      }
    }
    work[0].clear();
  }

  // Marks a cell split and remembers it for the next closure pass.
  bool SplitCell(int level, std::uint64_t key) {
    if (!plan_.Split(level, key)) return false;
    fresh_.emplace_back(level, key);
    return true;
  }

  // One closure pass: splits leaves whose mark pattern has no template, and templated leaves
  // whose hexes would break a bubble's size. The first pass looks at every leaf; later ones
  // only at leaves whose marks the previous splits can have changed (the 26 same-level
  // neighbours of each split cell, and its children). Returns the number of cells split.
  std::uint64_t ClosurePass(std::vector<std::vector<std::uint64_t>>& work, bool all_leaves) {
    std::vector<std::pair<int, std::uint64_t>> to_split;
    auto visit = [&](int level, std::uint64_t i, std::uint64_t j, std::uint64_t k) {
      Examine(level, i, j, k, &to_split);
    };
    if (all_leaves) {
      fresh_.clear();
      ForEachLeaf(plan_, visit);
    } else {
      std::vector<std::pair<int, std::uint64_t>> candidates;
      for (const auto& [level, key] : fresh_) {
        const auto c = plan_.cell_packing.Unpack(key);
        for (int d = 0; d < 27; ++d) {
          const std::int64_t x = static_cast<std::int64_t>(c[0]) + d % 3 - 1;
          const std::int64_t y = static_cast<std::int64_t>(c[1]) + (d / 3) % 3 - 1;
          const std::int64_t z = static_cast<std::int64_t>(c[2]) + d / 9 - 1;
          if (IsLeaf(level, x, y, z)) candidates.emplace_back(level, plan_.CellKey(x, y, z));
        }
        if (level + 1 <= plan_.levels)
          for (int d = 0; d < 27; ++d) {
            const std::int64_t x = 3 * c[0] + d % 3, y = 3 * c[1] + (d / 3) % 3, z = 3 * c[2] + d / 9;
            if (IsLeaf(level + 1, x, y, z)) candidates.emplace_back(level + 1, plan_.CellKey(x, y, z));
          }
      }
      fresh_.clear();
      std::sort(candidates.begin(), candidates.end());
      candidates.erase(std::unique(candidates.begin(), candidates.end()), candidates.end());
      for (const auto& [level, key] : candidates) {
        const auto c = plan_.cell_packing.Unpack(key);
        visit(level, c[0], c[1], c[2]);
      }
    }
    std::uint64_t splits = 0;
    for (const auto& [level, key] : to_split) {
      if (SplitCell(level, key)) {
        work[level].push_back(key);
        ++splits;
      }
    }
    return splits;
  }

  // CapsOnSides::kUngraded: splits the leaves that touch the cap's side where its rim crosses them
  // and have a transition template (a corner mark); returns how many, or nullopt (error_
  // set) when the leaves would exceed the budget.
  std::optional<std::uint64_t> SplitTransitionsOnSide(const CapOnSide& cap,
                                                      std::vector<std::vector<std::uint64_t>>& work) {
    const auto& n = plan_.grid.n;
    const int a = cap.axis;
    std::array<int, 3> c0{0, 0, 0}, c1{n[0] - 1, n[1] - 1, n[2] - 1};
    c0[a] = c1[a] = cap.high ? n[a] - 1 : 0;
    std::vector<std::pair<int, std::uint64_t>> to_split;
    for (int k = c0[2]; k <= c1[2]; ++k)
      for (int j = c0[1]; j <= c1[1]; ++j)
        for (int i = c0[0]; i <= c1[0]; ++i) CollectTransitionsOnSide(cap, 0, i, j, k, &to_split);
    std::uint64_t splits = 0;
    for (const auto& [level, key] : to_split)
      if (SplitCell(level, key)) {
        work[level].push_back(key);
        ++splits;
      }
    side_splits_ += splits;
    if (leaves_ + 26 * side_splits_ > budget_) {
      Fail(OverBudget(leaves_ + 26 * side_splits_, budget_, "counted while refining at caps on domain sides"));
      return std::nullopt;
    }
    return splits;
  }

  // ThinCells::kUngraded, before the splits: flags the base cells stretched beyond `aspect`
  // (longest side / shortest); the split leaves in them are those whose template would have
  // a hex below `template_sj`. Returns whether any cell is flagged.
  bool FlagStretchedCells(double aspect, double template_sj) {
    const auto& n = plan_.grid.n;
    thin_template_sj_ = template_sj;
    thin_.assign(static_cast<std::size_t>(n[0]) * n[1] * n[2], 0);
    auto side = [&](int a, int c) { return plan_.grid.planes[a][c + 1] - plan_.grid.planes[a][c]; };
    bool any = false;
    for (int k = 0; k < n[2]; ++k)
      for (int j = 0; j < n[1]; ++j)
        for (int i = 0; i < n[0]; ++i) {
          const double s[3] = {side(0, i), side(1, j), side(2, k)};
          if (std::max({s[0], s[1], s[2]}) > aspect * std::min({s[0], s[1], s[2]})) thin_[BaseIndex(i, j, k)] = any = true;
        }
    if (!any) thin_.clear();
    return any;
  }

  // The leaves in flagged cells whose template has a hex below the flag's scaled Jacobian.
  std::vector<std::pair<int, std::uint64_t>> PoorTemplatesInThinCells() const {
    const auto& n = plan_.grid.n;
    std::vector<std::pair<int, std::uint64_t>> found;
    for (int k = 0; k < n[2]; ++k)
      for (int j = 0; j < n[1]; ++j)
        for (int i = 0; i < n[0]; ++i)
          if (thin_[BaseIndex(i, j, k)]) CollectPoorTemplates(0, i, j, k, &found);
    return found;
  }

  // The split counters, to restore with a saved plan when the refinement of stretched cells
  // is refused.
  std::uint64_t Counters() const { return side_splits_; }
  void RestoreCounters(std::uint64_t side_splits) {
    side_splits_ = side_splits;
    fresh_.clear();
    error_.reset();
  }

  // The tree's leaves: every split adds 26.
  std::uint64_t LeafCount() const {
    std::uint64_t split = 0;
    for (const auto& keys : plan_.split_keys) split += keys.size();
    return static_cast<std::uint64_t>(plan_.grid.n[0]) * plan_.grid.n[1] * plan_.grid.n[2] + 26 * split;
  }

  // ThinCells::kUngraded: splits the leaves in the flagged base cells whose template is poor
  // (PoorTemplate), and, spreading from each split, the poor ones beside it in flagged cells;
  // returns how many, or nullopt as soon as the tree has more than max_leaves leaves (each
  // leaf makes at least one hex, so the caller's hex limit is exceeded then). The splits'
  // balance can make coarser leaves in the flagged cells poor, hence the caller's rounds.
  std::optional<std::uint64_t> SplitTransitionsInThinCells(std::vector<std::vector<std::uint64_t>>& work,
                                                           std::uint64_t max_leaves) {
    std::uint64_t leaves = LeafCount();
    std::vector<std::pair<int, std::uint64_t>> stack = PoorTemplatesInThinCells();
    std::uint64_t splits = 0;
    while (!stack.empty()) {
      const auto [level, key] = stack.back();
      stack.pop_back();
      const auto c = plan_.cell_packing.Unpack(key);
      if (level >= plan_.levels || !IsLeaf(level, c[0], c[1], c[2])) continue;
      if (!PoorTemplate(level, c[0], c[1], c[2]) || !SplitCell(level, key)) continue;
      work[level].push_back(key);
      ++splits;
      leaves += 26;
      if (leaves > max_leaves) return std::nullopt;
      for (int d = 0; d < 27; ++d) {
        const std::int64_t x = static_cast<std::int64_t>(c[0]) + d % 3 - 1;
        const std::int64_t y = static_cast<std::int64_t>(c[1]) + (d / 3) % 3 - 1;
        const std::int64_t z = static_cast<std::int64_t>(c[2]) + d / 9 - 1;
        if (IsLeaf(level, x, y, z) && InThinCell(level, x, y, z)) stack.emplace_back(level, plan_.CellKey(x, y, z));
      }
      if (level + 1 < plan_.levels)
        for (int d = 0; d < 27; ++d)
          stack.emplace_back(level + 1, plan_.CellKey(3 * c[0] + d % 3, 3 * c[1] + (d / 3) % 3, 3 * c[2] + d / 9));
    }
    return splits;
  }

  // Exact hex count of the closed tree: the sum of its leaves' template sizes.
  std::uint64_t CountHexes() const {
    std::uint64_t count = 0;
    ForEachLeaf(plan_, [&](int level, std::uint64_t i, std::uint64_t j, std::uint64_t k) {
      count += static_cast<std::uint64_t>(TemplateHexCount(LeafCornerMask(plan_, level, i, j, k)));
    });
    return count;
  }

  const Error& error() const { return *error_; }

 private:
  bool IsLeaf(int level, std::int64_t i, std::int64_t j, std::int64_t k) const {
    const std::uint64_t s = detail::Pow3(level);
    if (i < 0 || j < 0 || k < 0) return false;
    if (static_cast<std::uint64_t>(i) >= plan_.grid.n[0] * s || static_cast<std::uint64_t>(j) >= plan_.grid.n[1] * s ||
        static_cast<std::uint64_t>(k) >= plan_.grid.n[2] * s)
      return false;
    if (level > 0 && !plan_.IsSplit(level - 1, i / 3, j / 3, k / 3)) return false;
    return !plan_.IsSplit(level, i, j, k);
  }

  void Examine(int level, std::uint64_t i, std::uint64_t j, std::uint64_t k,
               std::vector<std::pair<int, std::uint64_t>>* to_split) const {
    const std::uint8_t mask = LeafCornerMask(plan_, level, i, j, k);
    const TemplateKind kind = ClassifyCornerMask(mask);
    if (kind == TemplateKind::kIllegal) {
      // Marks confined to one face F come from split cells beyond F's edges and corners:
      // split the cell across F instead (its corners complete F's marks to a face pattern).
      // Splitting this cell would mark corners outside the refined region and make the
      // closure creep outward; this way every split stays inside the region's bounding box.
      const int f = OnlyFace(mask);
      std::uint64_t ni = i, nj = j, nk = k;
      if (f >= 0 && NeighbourLeaf(level, f, &ni, &nj, &nk)) {
        to_split->emplace_back(level, plan_.CellKey(ni, nj, nk));
      } else {
        to_split->emplace_back(level, plan_.CellKey(i, j, k));
      }
      return;
    }
    if ((kind == TemplateKind::kVertex || kind == TemplateKind::kEdge || kind == TemplateKind::kFace) &&
        TemplateBreaksBubble(mask, level, i, j, k))
      to_split->emplace_back(level, plan_.CellKey(i, j, k));
  }

  // The leaves below cell (level, i, j, k) that touch the cap's side and that its rim may
  // cross, where their template is a transition. The solid's bounds only prune the descent.
  void CollectTransitionsOnSide(const CapOnSide& cap, int level, std::uint64_t i, std::uint64_t j, std::uint64_t k,
                                std::vector<std::pair<int, std::uint64_t>>* out) const {
    Eigen::Vector3d lo, hi;
    CellBox(plan_, level, i, j, k, &lo, &hi);
    const double tol = 1e-9 * (hi - lo).maxCoeff();
    for (int b = 0; b < 3; ++b)
      if (b != cap.axis && (lo[b] > cap.hi[b] + tol || hi[b] < cap.lo[b] - tol)) return;
    // Only cells whose face on the side the rim may cross (the rim within half the face's
    // diagonal of its centre): the wall's nodes are what the transitions spoil, and the
    // cells inside or outside the rim may keep theirs (refining the whole footprint at the
    // finest level near it cost ten times the hexes with a fine bubble at the rim).
    Eigen::Vector3d centre = 0.5 * (lo + hi), half = 0.5 * (hi - lo);
    centre[cap.axis] = cap.side;
    half[cap.axis] = 0.0;
    const std::optional<SurfacePoint> rim = cap.index->ClosestInPlane(centre, cap.axis, cap.side);
    if (!rim || rim->distance > half.norm() * (1 + 1e-9)) return;
    if (plan_.IsSplit(level, i, j, k)) {
      const int side = cap.high ? 2 : 0;  // the children touching the side
      for (int c = 0; c < 27; ++c) {
        const int d[3] = {c % 3, (c / 3) % 3, c / 9};
        if (d[cap.axis] != side) continue;
        CollectTransitionsOnSide(cap, level + 1, 3 * i + d[0], 3 * j + d[1], 3 * k + d[2], out);
      }
      return;
    }
    if (LeafCornerMask(plan_, level, i, j, k) != 0) out->emplace_back(level, plan_.CellKey(i, j, k));
  }

  std::size_t BaseIndex(int i, int j, int k) const {
    return static_cast<std::size_t>(i) + plan_.grid.n[0] * (static_cast<std::size_t>(j) + static_cast<std::size_t>(plan_.grid.n[1]) * k);
  }

  bool InThinCell(int level, std::int64_t i, std::int64_t j, std::int64_t k) const {
    const std::int64_t s = static_cast<std::int64_t>(Pow3(level));
    return thin_[BaseIndex(static_cast<int>(i / s), static_cast<int>(j / s), static_cast<int>(k / s))] != 0;
  }

  // The leaves below cell (level, i, j, k) that can be split and whose template is poor.
  void CollectPoorTemplates(int level, std::uint64_t i, std::uint64_t j, std::uint64_t k,
                           std::vector<std::pair<int, std::uint64_t>>* out) const {
    if (plan_.IsSplit(level, i, j, k)) {
      for (int c = 0; c < 27; ++c) CollectPoorTemplates(level + 1, 3 * i + c % 3, 3 * j + (c / 3) % 3, 3 * k + c / 9, out);
      return;
    }
    if (level < plan_.levels && PoorTemplate(level, i, j, k)) out->emplace_back(level, plan_.CellKey(i, j, k));
  }

  // Whether the leaf's template, on its cell's box, has a hex below thin_template_sj_ (a leaf
  // without transitions is one box: never).
  bool PoorTemplate(int level, std::uint64_t i, std::uint64_t j, std::uint64_t k) const {
    const std::uint8_t mask = LeafCornerMask(plan_, level, i, j, k);
    if (mask == 0) return false;
    Eigen::Vector3d lo, hi;
    CellBox(plan_, level, i, j, k, &lo, &hi);
    const Eigen::Vector3d scale = (hi - lo) / kTemplateGrid;
    for (const LocalHex& h : TemplateHexes(mask)) {
      std::array<Eigen::Vector3d, 8> p;
      for (int c = 0; c < 8; ++c) p[c] = Eigen::Vector3d(h.corner[c][0], h.corner[c][1], h.corner[c][2]).cwiseProduct(scale);
      if (ScaledJacobian(p) < thin_template_sj_) return true;
    }
    return false;
  }

  bool Fail(Error e) {
    error_ = std::move(e);
    return false;
  }

  bool Visit(int level, std::uint64_t i, std::uint64_t j, std::uint64_t k, const Eigen::Vector3d& lo,
             const Eigen::Vector3d& hi, const std::vector<int>& candidates) {
    std::vector<int> near;
    double target = base_size_;
    for (int b : candidates)
      if (BoxMeetsSphere(lo, hi, bubbles_[b])) {
        near.push_back(b);
        target = std::min(target, bubbles_[b].size);
      }
    const double side = (hi - lo).maxCoeff();
    if (level < plan_.levels && side > target * (1 + 1e-12)) {
      SplitCell(level, plan_.CellKey(i, j, k));
      const Eigen::Vector3d step = (hi - lo) / 3.0;
      for (int c = 0; c < 27; ++c) {
        const int a = c % 3, b = (c / 3) % 3, d = c / 9;
        const Eigen::Vector3d clo = lo + Eigen::Vector3d(a * step.x(), b * step.y(), d * step.z());
        const Eigen::Vector3d chi = clo + step;
        if (!Visit(level + 1, 3 * i + a, 3 * j + b, 3 * k + d, clo, chi, near)) return false;
      }
      return true;
    }
    if (++leaves_ > budget_) return Fail(OverBudget(leaves_, budget_, "counted while refining, before meshing"));
    return true;
  }

  // The face (hex::kFaceCorners index) holding every marked corner, or -1.
  static int OnlyFace(std::uint8_t mask) {
    for (int f = 0; f < 6; ++f) {
      std::uint8_t face = 0;
      for (int c : hex::kFaceCorners[f]) face |= static_cast<std::uint8_t>(1u << c);
      if ((mask & ~face) == 0) return f;
    }
    return -1;
  }

  // The same-level cell across face f; true when it exists and is an unsplit leaf.
  bool NeighbourLeaf(int level, int f, std::uint64_t* i, std::uint64_t* j, std::uint64_t* k) const {
    std::uint64_t* c[3] = {i, j, k};
    const int axis = f / 2;
    const std::uint64_t ext = static_cast<std::uint64_t>(plan_.grid.n[axis]) * detail::Pow3(level);
    if (f % 2 == 0) {
      if (*c[axis] == 0) return false;
      --*c[axis];
    } else {
      if (*c[axis] + 1 >= ext) return false;
      ++*c[axis];
    }
    if (level > 0 && !plan_.IsSplit(level - 1, *i / 3, *j / 3, *k / 3)) return false;
    return !plan_.IsSplit(level, *i, *j, *k);
  }

  // A uniform grid over the small bubbles (thin parts of solids give thousands of them), so
  // that a cell's bubbles are found without scanning them all; bubbles much larger than the
  // grid's cells are kept in a short list scanned every time.
  void IndexBubbles() {
    if (bubbles_.size() < 64) {
      for (std::size_t b = 0; b < bubbles_.size(); ++b) big_.push_back(static_cast<int>(b));
      return;
    }
    std::vector<double> radii;
    for (const Bubble& b : bubbles_) radii.push_back(b.radius);
    std::nth_element(radii.begin(), radii.begin() + radii.size() / 2, radii.end());
    grid_lo_ = bubbles_[0].center;
    Eigen::Vector3d hi = grid_lo_;
    for (const Bubble& b : bubbles_) {
      grid_lo_ = grid_lo_.cwiseMin(b.center - Eigen::Vector3d::Constant(b.radius));
      hi = hi.cwiseMax(b.center + Eigen::Vector3d::Constant(b.radius));
    }
    const Eigen::Vector3d ext = hi - grid_lo_;
    cell_ = std::max(2.0 * radii[radii.size() / 2], 1e-300);
    for (;;) {  // at most about a million cells, whatever the shape of the bubbles' bounds
      double cells = 1.0;
      for (int a = 0; a < 3; ++a) cells *= std::max(1.0, std::ceil(ext[a] / cell_));
      if (cells <= 1e6) break;
      cell_ *= 1.26;
    }
    for (int a = 0; a < 3; ++a) dims_[a] = std::max(1, static_cast<int>(std::ceil(ext[a] / cell_)));
    cells_.assign(static_cast<std::size_t>(dims_[0]) * dims_[1] * dims_[2], {});
    for (std::size_t b = 0; b < bubbles_.size(); ++b) {
      const Bubble& bb = bubbles_[b];
      if (bb.radius > 8 * cell_) {
        big_.push_back(static_cast<int>(b));
        continue;
      }
      std::array<int, 3> c0, c1;
      for (int a = 0; a < 3; ++a) {
        c0[a] = CellOf(bb.center[a] - bb.radius, a);
        c1[a] = CellOf(bb.center[a] + bb.radius, a);
      }
      for (int z = c0[2]; z <= c1[2]; ++z)
        for (int y = c0[1]; y <= c1[1]; ++y)
          for (int x = c0[0]; x <= c1[0]; ++x) cells_[x + dims_[0] * (y + static_cast<std::size_t>(dims_[1]) * z)].push_back(static_cast<int>(b));
    }
  }

  int CellOf(double v, int a) const {
    return std::clamp(static_cast<int>(std::floor((v - grid_lo_[a]) / cell_)), 0, dims_[a] - 1);
  }

  // The bubbles that meet the box [lo, hi].
  void BubblesMeeting(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, std::vector<const Bubble*>* out) const {
    for (int b : big_)
      if (BoxMeetsSphere(lo, hi, bubbles_[b])) out->push_back(&bubbles_[b]);
    if (cells_.empty()) return;
    std::array<int, 3> c0, c1;
    for (int a = 0; a < 3; ++a) {
      c0[a] = CellOf(lo[a], a);
      c1[a] = CellOf(hi[a], a);
    }
    const std::size_t first = out->size();
    for (int z = c0[2]; z <= c1[2]; ++z)
      for (int y = c0[1]; y <= c1[1]; ++y)
        for (int x = c0[0]; x <= c1[0]; ++x)
          for (int b : cells_[x + dims_[0] * (y + static_cast<std::size_t>(dims_[1]) * z)])
            if (BoxMeetsSphere(lo, hi, bubbles_[b])) out->push_back(&bubbles_[b]);
    std::sort(out->begin() + static_cast<std::ptrdiff_t>(first), out->end());
    out->erase(std::unique(out->begin() + static_cast<std::ptrdiff_t>(first), out->end()), out->end());
  }

  bool TemplateBreaksBubble(std::uint8_t mask, int level, std::uint64_t i, std::uint64_t j, std::uint64_t k) const {
    Eigen::Vector3d lo, hi;
    CellBox(plan_, level, i, j, k, &lo, &hi);
    std::vector<const Bubble*> near;
    BubblesMeeting(lo, hi, &near);
    if (near.empty()) return false;
    const Eigen::Vector3d scale = (hi - lo) / kTemplateGrid;
    for (const LocalHex& h : TemplateHexes(mask)) {
      std::array<Eigen::Vector3d, 8> p;
      Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
      for (int c = 0; c < 8; ++c) {
        p[c] = lo + Eigen::Vector3d(h.corner[c][0], h.corner[c][1], h.corner[c][2]).cwiseProduct(scale);
        centroid += p[c] / 8.0;
      }
      double longest = 0;
      for (const auto& e : hex::kEdgeCorners) longest = std::max(longest, (p[e[0]] - p[e[1]]).norm());
      for (const Bubble* b : near)
        if ((centroid - b->center).norm() <= b->radius && longest > b->size * (1 + 1e-12)) return true;
    }
    return false;
  }

  RefinementPlan& plan_;
  const std::vector<Bubble>& bubbles_;
  double base_size_;
  std::uint64_t budget_;
  const RunContext& ctx_;
  std::uint64_t leaves_ = 0;
  std::uint64_t side_splits_ = 0;  // SplitTransitionsOnSide's, each adding 26 leaves
  std::vector<std::uint8_t> thin_;  // per base cell (x fastest): kept free of poor templates
  double thin_template_sj_ = 0.0;
  std::vector<std::pair<int, std::uint64_t>> fresh_;
  std::optional<Error> error_;
  // The bubble grid (IndexBubbles).
  std::vector<int> big_;
  Eigen::Vector3d grid_lo_ = Eigen::Vector3d::Zero();
  double cell_ = 1.0;
  std::array<int, 3> dims_{};
  std::vector<std::vector<int>> cells_;
};

}  // namespace

void CellBox(const RefinementPlan& plan, int level, std::uint64_t i, std::uint64_t j, std::uint64_t k,
             Eigen::Vector3d* lo, Eigen::Vector3d* hi) {
  const std::uint64_t s = Pow3(level);
  const std::uint64_t idx[3] = {i, j, k};
  for (int a = 0; a < 3; ++a) {
    const std::uint64_t b = idx[a] / s, f = idx[a] % s;
    const double p0 = plan.grid.planes[a][b], len = plan.grid.planes[a][b + 1] - p0;
    (*lo)[a] = p0 + len * static_cast<double>(f) / static_cast<double>(s);
    (*hi)[a] = f + 1 == s ? plan.grid.planes[a][b + 1] : p0 + len * static_cast<double>(f + 1) / static_cast<double>(s);
  }
}

std::uint8_t LeafCornerMask(const RefinementPlan& plan, int level, std::uint64_t i, std::uint64_t j, std::uint64_t k) {
  if (level >= plan.levels) return 0;
  std::uint8_t mask = 0;
  for (int c = 0; c < 8; ++c) {
    const auto& r = hex::kCornerRef[c];
    if (plan.corners[level].Contains(plan.CellKey(i + r[0], j + r[1], k + r[2]))) mask |= static_cast<std::uint8_t>(1u << c);
  }
  return mask;
}

Result<PlannedRefinement> PlanRefinement(const Model& model, const Recognition& recognition,
                                         const RefineOptions& options, std::uint64_t max_elements,
                                         const RunContext& ctx) {
  const std::uint64_t budget = max_elements == 0 ? kDefaultMaxElements : max_elements;
  if (!(options.thin_cell_aspect >= 1.0) || !std::isfinite(options.thin_cell_aspect))
    return InvalidArgument("refine thin cell aspect must be a finite number >= 1 (got " + Num(options.thin_cell_aspect) + ")");
  if (!(options.thin_template_sj >= 0.0 && options.thin_template_sj <= 1.0))
    return InvalidArgument("refine thin template scaled Jacobian must be in [0, 1] (got " + Num(options.thin_template_sj) + ")");
  if (!(options.thin_cell_growth >= 0.0) || !std::isfinite(options.thin_cell_growth))
    return InvalidArgument("refine thin cell growth must be a finite number >= 0 (got " + Num(options.thin_cell_growth) + ")");
  const DividedModel& drm = recognition.drm;
  auto plan = RefinementPlanPtr(new RefinementPlan);
  BaseGrid& grid = plan->grid;
  grid.block_material = drm.block_material;
  double max_side = 0;
  std::uint64_t base_cells = 1;
  for (int a = 0; a < 3; ++a) {
    const AxisPlanes& ax = drm.axes[a];
    if (ax.planes.size() < 2 || ax.divisions.size() + 1 != ax.planes.size())
      return Internal("divided model axis " + std::to_string(a) + " is malformed");
    grid.blocks[a] = ax.planes.size() - 1;
    std::uint64_t cells = 0;
    for (int d : ax.divisions) cells += static_cast<std::uint64_t>(d);
    if (cells > (1u << 20))
      return ResourceExhausted("axis " + std::to_string(a) + " would have " + std::to_string(cells) +
                               " base cells; at most 1048576 are supported");
    base_cells *= cells;
    if (base_cells > budget) return OverBudget(base_cells, budget, "the base grid alone");
    for (std::size_t iv = 0; iv < ax.divisions.size(); ++iv) {
      const double p0 = ax.planes[iv], p1 = ax.planes[iv + 1];
      const int d = ax.divisions[iv];
      for (int t = 0; t < d; ++t) {
        grid.planes[a].push_back(t == 0 ? p0 : p0 + (p1 - p0) * t / d);
        grid.interval_of_cell[a].push_back(static_cast<int>(iv));
      }
      max_side = std::max(max_side, (p1 - p0) / d);
    }
    grid.planes[a].push_back(ax.planes.back());
    grid.n[a] = static_cast<int>(cells);
  }
  if (grid.block_material.size() != grid.blocks[0] * grid.blocks[1] * grid.blocks[2])
    return Internal("divided model block count does not match its planes");

  std::vector<Bubble> bubbles = AllBubbles(model);
  const std::size_t request_bubbles = bubbles.size();
  bubbles.insert(bubbles.end(), recognition.solid_bubbles.begin(), recognition.solid_bubbles.end());
  // Depth: the level at which the coarsest base cell meets each bubble's size.
  int levels = 0;
  for (std::size_t b = 0; b < bubbles.size(); ++b) {
    int level = 0;
    double side = max_side;
    while (side > bubbles[b].size * (1 + 1e-12)) {
      side /= 3;
      ++level;
    }
    if (b >= request_bubbles) {  // a thin part's or a curved face's bubble
      if (level <= options.max_level) {
        // The tree's size at that level, with room for the transition templates' longer
        // edges, so that transitions inside the bubble do not force splits that spread along
        // the whole part.
        bubbles[b].size = std::max(bubbles[b].size, 1.5 * side);
      } else {
        // It asks more than the tree allows: the deepest level it is.
        level = options.max_level;
        double s = max_side;
        for (int l = 0; l < level; ++l) s /= 3;
        bubbles[b].size = s;
      }
    }
    if (level > options.max_level) {
      const bool vertex = b >= model.density.bubbles.size();
      const std::string field = vertex ? "density.vertexBubbles.size" : "density.bubbles[" + std::to_string(b) + "].size";
      return InvalidArgument(field + " (" + Num(bubbles[b].size) + ") needs " + std::to_string(level) +
                             " levels of 3 x 3 x 3 refinement below base cells of " + Num(max_side) +
                             "; at most " + std::to_string(options.max_level) + " are allowed");
    }
    levels = std::max(levels, level);
  }
  // Lower bound before any memory is taken: the cells that meet a bubble have sides <= its
  // size, so at least (volume of the bubble's inscribed cube inside the domain) / size^3.
  const Box& dom = model.domain.box;
  for (const Bubble& b : bubbles) {
    const double h = b.radius / std::sqrt(3.0);
    double vol = 1;
    for (int a = 0; a < 3; ++a)
      vol *= std::max(0.0, std::min(dom.max[a], b.center[a] + h) - std::max(dom.min[a], b.center[a] - h));
    const double at_least = vol / (b.size * b.size * b.size);
    if (at_least > static_cast<double>(budget))
      return OverBudget(static_cast<std::uint64_t>(std::min(at_least, 1e19)), budget, "estimated from the bubbles");
  }
  plan->levels = levels;
  plan->fine_exp = levels + 3;
  std::array<std::uint64_t, 3> cell_ext, node_ext;
  for (int a = 0; a < 3; ++a) {
    cell_ext[a] = static_cast<std::uint64_t>(grid.n[a]) * Pow3(levels);
    node_ext[a] = static_cast<std::uint64_t>(grid.n[a]) * Pow3(plan->fine_exp);
  }
  if (!detail::MakePacking(cell_ext, &plan->cell_packing) || !detail::MakePacking(node_ext, &plan->node_packing))
    return ResourceExhausted("the refinement lattice (" + std::to_string(levels) +
                             " levels over the base grid) does not fit 63-bit node keys; coarsen the bubbles");
  plan->split.reserve(levels);
  for (int l = 0; l < levels; ++l) plan->split.emplace_back(64);
  plan->split_keys.resize(levels);
  for (int l = 0; l < levels; ++l) plan->corners.emplace_back(64);

  Refiner refiner(*plan, bubbles, model.density.base_size, budget, ctx);
  if (!refiner.RefineBySize()) return refiner.error();
  RefinementFigures fig;
  std::vector<std::vector<std::uint64_t>> work(std::max(levels, 1));
  for (int l = 0; l < levels; ++l) work[l] = plan->split_keys[l];
  refiner.Balance(work);
  int pass = 0;
  // Closes the tree: true when done, false when it was stopped because the tree passed
  // max_leaves leaves (0: no limit).
  auto close = [&](RefinementFigures& f, std::uint64_t max_leaves) -> Result<bool> {
    for (;; ++pass) {
      if (ctx.cancelled()) return Cancelled("cancelled during refinement");
      ctx.report("refine", std::min(0.95, 0.5 + 0.05 * pass), "closing template patterns");
      const std::uint64_t splits = refiner.ClosurePass(work, pass == 0);
      if (splits == 0) return true;
      f.closure_refinements += splits;
      refiner.Balance(work);
      if (max_leaves > 0 && refiner.LeafCount() > max_leaves) return false;
    }
  };
  if (Result<bool> s = close(fig, 0); !s) return s.error();
  // Each round's splits, balanced and closed, can mark the leaves beside them (the grading
  // moves away from the rim, or inward along the axis, or out of the stretched cells).
  std::vector<CapOnSide> caps;
  if (options.caps_on_sides == CapsOnSides::kUngraded) caps = CapsOnDomainSides(recognition.solids, model.domain.box);
  // Returns false when a round failed (error in the refiner); a cancel is returned at once.
  auto rounds = [&](bool thin, std::uint64_t max_leaves, RefinementFigures& f) -> Result<bool> {
    for (bool again = !caps.empty() || thin; again;) {
      again = false;
      for (const CapOnSide& cap : caps) {
        const std::optional<std::uint64_t> splits = refiner.SplitTransitionsOnSide(cap, work);
        if (!splits) return false;
        f.cap_side_refinements += *splits;
        again = again || *splits > 0;
      }
      if (thin) {
        const std::optional<std::uint64_t> splits = refiner.SplitTransitionsInThinCells(work, max_leaves);
        if (!splits) return false;
        f.thin_cell_refinements += *splits;
        again = again || *splits > 0;
      }
      if (!again) break;
      refiner.Balance(work);
      const Result<bool> closed = close(f, thin ? max_leaves : 0);
      if (!closed.ok() || !*closed) return closed;
      if (thin && refiner.LeafCount() > max_leaves) return false;
    }
    return true;
  };
  // Until no leaf at a cap on a domain side has a transition template.
  if (Result<bool> ok = rounds(false, 0, fig); !ok) {
    return ok.error();
  } else if (!*ok) {
    return refiner.error();
  }
  // Then until no leaf in a stretched base cell has a poor one, unless that costs more than
  // thin_cell_growth times the hexes (or the budget): then the plan is restored and the
  // leaves keep their templates.
  if (options.thin_cells == ThinCells::kUngraded &&
      refiner.FlagStretchedCells(options.thin_cell_aspect, options.thin_template_sj)) {
    const std::uint64_t before = refiner.CountHexes();
    const std::vector<detail::FlatKeySet> split = plan->split, corners = plan->corners;
    const std::vector<std::vector<std::uint64_t>> split_keys = plan->split_keys;
    const auto counters = refiner.Counters();
    RefinementFigures f = fig;
    const double limit = std::min((1 + options.thin_cell_growth) * static_cast<double>(before), static_cast<double>(budget));
    Result<bool> ok = rounds(true, static_cast<std::uint64_t>(limit), f);
    if (!ok) return ok.error();
    // Stopped early, the tree's leaves bound the hexes it would have made from below.
    const std::uint64_t after = *ok ? refiner.CountHexes() : refiner.LeafCount();
    if (*ok && static_cast<double>(after) <= limit) {
      fig = f;
    } else {
      plan->split = split;
      plan->corners = corners;
      plan->split_keys = split_keys;
      refiner.RestoreCounters(counters);
      for (auto& list : work) list.clear();
      fig.thin_templates_kept = refiner.PoorTemplatesInThinCells().size();
      fig.thin_cell_hexes_refused = after > before ? after - before : 0;
    }
  }
  const std::uint64_t hexes = refiner.CountHexes();
  if (hexes > budget) return OverBudget(hexes, budget, "counted exactly from the refinement plan, before meshing");
  plan->hexes = hexes;
  fig.base_cells = grid.n;
  fig.leaves_per_level.assign(levels + 1, 0);
  ForEachLeaf(*plan, [&](int level, std::uint64_t, std::uint64_t, std::uint64_t) { ++fig.leaves_per_level[level]; });
  for (auto c : fig.leaves_per_level) fig.leaves += c;
  fig.estimated_hexes = hexes;
  ctx.report("refine", 1.0, "done");
  PlannedRefinement out{std::move(plan), fig};
  return out;
}

}  // namespace hexmesh
