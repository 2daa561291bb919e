// The quality-improvement stage: a local, optimisation-based smoother of the worst hexes.
// Objective per node: the minimum scaled Jacobian (Verdict's corner determinants of normalised
// edges, as in quality.cpp) of the node's incident hexes, raised by steepest ascent of a smoothed
// minimum (soft-min over the corner values) with a backtracking line search on the true
// minimum, the same along the least-norm direction of the active corners' gradients (the better
// step is taken; ImproveOptions::ascent), and a small pattern search where both fail.
// Gauss-Seidel over the work nodes, worst first, for a few sweeps.
#include "core/improve_quality.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <string>
#include <limits>
#include <vector>

#include <Eigen/Geometry>

#include "core/hex_numbering.h"
#include "core/parallel.h"
#include "core/quality.h"

namespace hexmesh {
namespace {

constexpr std::uint32_t kNone = 0xffffffffu;
// How a work node may move: not at all, freely, within the plane normal to x, y or z, on a
// curved surface or along a sharp edge.
constexpr std::int8_t kFixed = 0, kFree = 1, kSlideX = 2, kOnSurface = 5, kOnEdge = 6;  // kSlideX + axis: 2, 3, 4
// A step on a curved surface is refused when the normal turns by more than 30 degrees, and one
// along a sharp edge when the edge's tangent does.
constexpr double kSurfaceTurnCos = 0.8660254037844386;
constexpr double kSoftBeta = 30.0;  // soft-min sharpness over corner values in [-1, 1]
constexpr double kMinGain = 1e-4;
constexpr double kLevelStep = 0.05;
constexpr std::size_t kBlock = 256;   // hexes per block of the kept minima
// Line search along the gradient: from kFirstStep to kLastStep times the node's shortest edge,
// halving; then the axis pattern at kPatternStep.
constexpr double kFirstStep = 0.2, kLastStep = 0.005, kPatternStep = 0.02;   // a sweep whose moves all gain less ends the stage
// The active set of a stuck node (ActiveSetDirection): the corner values within this band
// of the local minimum or of the floor their hex must stay above (scaled Jacobian).
constexpr double kActiveBand = 0.03;

std::array<Eigen::Vector3d, 8> Corners(const HexMesh& mesh, std::size_t h) {
  std::array<Eigen::Vector3d, 8> p;
  for (int c = 0; c < 8; ++c) p[c] = mesh.node(mesh.hexes[8 * h + c]);
  return p;
}

// The slide of `node` along a sharp edge, or null (SurfaceSlides::edges is sorted by node).
// The scaled Jacobian of hex h, with MeasureQuality's closed form for axis-aligned boxes.
double HexSj(const HexMesh& mesh, std::size_t h) {
  const auto p = Corners(mesh, h);
  return IsAxisAlignedBox(p) ? 1.0 : ScaledJacobian(p);
}

struct Neighbourhood {
  std::vector<std::uint32_t> work;      // sorted global ids of the work nodes
  std::vector<std::uint32_t> hexes;     // global ids of the hexes incident to a work node
  std::vector<double> sj0;              // their scaled Jacobians before the stage
  std::vector<std::uint32_t> offset;    // CSR: work node -> positions in `incident`
  std::vector<std::uint32_t> incident;  // local hex indices
  std::vector<std::uint32_t> corner_work;  // 8 per local hex: the corner's work node, or kNone
};

// Collects, in hex order, the hexes having a node with mark[node] != 0 (one parallel scan).
template <class Poll>
std::vector<std::uint32_t> HexesTouching(const HexMesh& mesh, const std::vector<std::uint8_t>& mark, Poll&& poll) {
  const std::size_t nh = mesh.hex_count();
  std::vector<std::vector<std::uint32_t>> parts(4);
  const int chunks = detail::ParallelChunks(nh, [&](int chunk, std::size_t begin, std::size_t end) {
    auto& out = parts[chunk];
    for (std::size_t h = begin; h < end; ++h) {
      if (poll(h - begin)) return;
      const std::uint32_t* hv = &mesh.hexes[8 * h];
      bool touches = false;
      for (int c = 0; c < 8 && !touches; ++c) touches = mark[hv[c]] != 0;
      if (touches) out.push_back(static_cast<std::uint32_t>(h));
    }
  });
  std::vector<std::uint32_t> all;
  for (int c = 0; c < chunks; ++c) all.insert(all.end(), parts[c].begin(), parts[c].end());
  return all;
}

// The affected corners of a hex when one of its nodes moves: the node's own corner (all three
// edges move) and the three corners at the other ends of its edges (one edge each).
struct Affected {
  int corner;  // the corner whose value changes
  int edge;    // which of its frame edges ends at the moving node, or -1 for the node's own corner
};

std::array<Affected, 4> AffectedCorners(int c) {
  std::array<Affected, 4> out{};
  out[0] = {c, -1};
  for (int k = 0; k < 3; ++k) {
    const int n = hex::kCornerFrame[c][k];
    int edge = -1;
    for (int j = 0; j < 3; ++j)
      if (hex::kCornerFrame[n][j] == c) edge = j;
    out[k + 1] = {n, edge};
  }
  return out;
}

class NodeOptimizer {
 public:
  // `keep` (<= target): hexes at or above it before the stage stay there too (the polish run's
  // first target; -2: none).
  NodeOptimizer(HexMesh& mesh, const Neighbourhood& nb, double target, double keep, Ascent ascent,
                const SurfaceSlides* slides)
      : mesh_(mesh), nb_(nb), target_(target), keep_(keep), level_(target), ascent_(ascent), slides_(slides), cur_(nb.sj0) {
    for (int c = 0; c < 8; ++c) affected_[c] = AffectedCorners(c);
  }

  struct Eval {
    double min = 1.0;   // min scaled Jacobian of the incident hexes
    double soft = 1.0;  // soft-min of the corner values that depend on the node
    // No hex that was >= the target (or the kept floor) before the stage, or is >= the current
    // level before this move, falls below it; and no hex that is not inverted becomes inverted (the soft-min
    // trades worst hexes against each other, so without this the count of inverted ones
    // could grow while the minimum rises).
    bool keeps_target = true;
    Eigen::Vector3d grad = Eigen::Vector3d::Zero();  // of `soft`, when asked for
  };

  // Loads the incident hexes of work node w (positions of the other nodes stay put while w moves).
  void Load(std::size_t w) {
    const std::uint32_t node = nb_.work[w];
    local_.clear();
    for (std::uint32_t s = nb_.offset[w]; s < nb_.offset[w + 1]; ++s) {
      const std::uint32_t lh = nb_.incident[s];
      Local l;
      l.sj0 = nb_.sj0[lh];
      const std::uint32_t* hv = &mesh_.hexes[8 * nb_.hexes[lh]];
      for (int c = 0; c < 8; ++c) {
        l.p[c] = mesh_.node(hv[c]);
        if (hv[c] == node) l.at = c;
      }
      // The corners that do not depend on the node: their minimum is a constant here.
      bool dep[8] = {};
      for (const Affected& a : affected_[l.at]) dep[a.corner] = true;
      l.fixed_min = 1.0;
      for (int c = 0; c < 8; ++c) {
        if (dep[c]) continue;
        double q;
        if (!Corner(l.p, c, &q, nullptr, -2)) l.collapsed = true;
        l.fixed_min = std::min(l.fixed_min, q);
      }
      l.lh = lh;
      l.sj_now = cur_[lh];
      local_.push_back(l);
    }
  }

  Eval Evaluate(const Eigen::Vector3d& at, bool with_grad) {
    Eval e;
    values_.clear();
    grads_.clear();
    double qmin = 2.0;
    for (Local& l : local_) {
      l.p[l.at] = at;
      double sj = l.fixed_min;
      bool collapsed = l.collapsed;
      for (const Affected& a : affected_[l.at]) {
        double q;
        Eigen::Vector3d g;
        if (!Corner(l.p, a.corner, &q, with_grad ? &g : nullptr, a.edge)) collapsed = true;
        sj = std::min(sj, q);
        qmin = std::min(qmin, q);
        values_.push_back(q);
        if (with_grad) grads_.push_back(g);
      }
      if (collapsed) sj = 0.0;
      e.min = std::min(e.min, sj);
      if (sj < HeldFloor(l) || (l.sj_now > 0 && sj <= 0)) e.keeps_target = false;
    }
    double sum = 0;
    for (std::size_t i = 0; i < values_.size(); ++i) {
      const double wgt = std::exp(-kSoftBeta * (values_[i] - qmin));
      sum += wgt;
      if (with_grad) e.grad += wgt * grads_[i];
    }
    e.soft = qmin - std::log(sum) / kSoftBeta;
    if (with_grad) e.grad /= sum;
    return e;
  }

  // An ascent direction for a node where the soft-min's gradient fails: the minimum over the
  // incident hexes is not smooth where several corners tie, and the hexes held at a floor
  // (the target, the level, 0) act as constraints the soft-min weighs too little. The
  // steepest ascent direction of such a max-min problem is the point of least norm in the
  // convex hull of the active gradients (Freitag and Plassmann, "Local optimization-based
  // simplicial mesh untangling and improvement", IJNME 2000, after Clarke's generalized
  // gradient): moving along it raises every active corner value at the rate |p|^2. The
  // active corners are those within kActiveBand of the local minimum or of their hex's floor.
  // The least-norm point comes from Gilbert's iteration (Frank-Wolfe on the simplex). Returns
  // zero when there is no ascent direction (0 is in the hull: the node is stationary).
  Eigen::Vector3d ActiveSetDirection(const Eigen::Vector3d& x, int frozen, double local_min) {
    active_.clear();
    for (Local& l : local_) {
      l.p[l.at] = x;
      const double floor = std::max(HeldFloor(l), l.sj_now > 0 ? 0.0 : -2.0);
      for (const Affected& a : affected_[l.at]) {
        double q;
        Eigen::Vector3d g;
        if (!Corner(l.p, a.corner, &q, &g, a.edge)) return Eigen::Vector3d::Zero();
        if (frozen >= 0) g[frozen] = 0.0;
        if (q < local_min + kActiveBand || q < floor + kActiveBand) active_.push_back(g);
      }
    }
    if (active_.empty()) return Eigen::Vector3d::Zero();
    Eigen::Vector3d p = active_[0];
    for (const Eigen::Vector3d& g : active_)
      if (g.squaredNorm() < p.squaredNorm()) p = g;
    for (int it = 0; it < 64; ++it) {
      // The active gradient least aligned with p; p is optimal when none is below |p|^2.
      std::size_t worst = 0;
      for (std::size_t i = 1; i < active_.size(); ++i)
        if (active_[i].dot(p) < active_[worst].dot(p)) worst = i;
      const Eigen::Vector3d d = active_[worst] - p;
      const double gap = -p.dot(d);  // |p|^2 - p.g_worst
      if (gap <= 1e-12 * std::max(p.squaredNorm(), 1e-300) || d.squaredNorm() == 0) break;
      p += std::clamp(gap / d.squaredNorm(), 0.0, 1.0) * d;
    }
    double worst_rate = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector3d& g : active_) worst_rate = std::min(worst_rate, g.dot(p));
    if (!(worst_rate > 0) || !std::isfinite(worst_rate)) return Eigen::Vector3d::Zero();
    return p / p.norm();
  }

  static bool Better(const Eval& now, const Eval& cand) {
    if (!cand.keeps_target || cand.min < now.min) return false;
    return cand.min > now.min + 1e-12 || cand.soft > now.soft + 1e-10;
  }

  // Up to `steps` accepted moves of work node w; returns the gain in its local minimum (0 when
  // it did not move; a move may also raise only the soft-min, then the gain is 0 too).
  // `frozen`: the axis along which the node must not move (it slides in that plane), or -1.
  // `surface`: the curved surface (SurfaceSlides) the node slides on, or -1. `edge`: the
  // sharp edge (SurfaceSlides::edges) it slides along, or null.
  double Improve(std::size_t w, int frozen, int surface, const EdgeSlide* edge, int steps, bool* moved_any) {
    const std::uint32_t node = nb_.work[w];
    Load(w);
    Eigen::Vector3d x = mesh_.node(node);
    // On a curved surface: steps in the tangent plane at x, put back on the surface (and
    // refused where the normal turns too far: across a rounded edge, or onto another side).
    // Along a sharp edge: steps along its tangent at x, put back on the edge (refused beyond
    // the edge's reach or where its tangent turns too far: round a corner).
    Eigen::Vector3d normal = Eigen::Vector3d::Zero(), tangent = Eigen::Vector3d::Zero();
    auto update_normal = [&]() {
      Eigen::Vector3d on;
      if (surface >= 0) slides_->project(surface, x, &on, &normal);
      else if (edge != nullptr) ClosestOnEdge(*edge, x, &on, &tangent);
    };
    update_normal();
    auto tangential = [&](Eigen::Vector3d d) {
      if (surface >= 0) d -= d.dot(normal) * normal;
      else if (edge != nullptr) d = d.dot(tangent) * tangent;
      return d;
    };
    auto put = [&](const Eigen::Vector3d& q, Eigen::Vector3d* out) {
      if (edge != nullptr) {
        Eigen::Vector3d t;
        if (!ClosestOnEdge(*edge, q, out, &t)) return false;
        return std::abs(t.dot(tangent)) >= kSurfaceTurnCos && (*out - edge->anchor).norm() <= edge->reach &&
               out->allFinite();
      }
      if (surface < 0) {
        *out = q;
        return true;
      }
      Eigen::Vector3d n;
      slides_->project(surface, q, out, &n);
      return n.dot(normal) >= kSurfaceTurnCos && out->allFinite();
    };
    const bool constrained = surface >= 0 || edge != nullptr;
    // Length scale: the shortest edge leaving the node.
    double h = std::numeric_limits<double>::infinity();
    for (const Local& l : local_)
      for (int k = 0; k < 3; ++k) h = std::min(h, (l.p[hex::kCornerFrame[l.at][k]] - x).norm());
    *moved_any = false;
    if (!(h > 0) || !std::isfinite(h)) return 0.0;
    Eval now = Evaluate(x, true);
    bool has_grad = true;
    const double start_min = now.min;
    int made = 0;
    for (int step = 0; step < steps; ++step) {
      if (!has_grad) now = Evaluate(x, true);
      bool moved = false;
      Eigen::Vector3d grad = tangential(now.grad);
      if (frozen >= 0) grad[frozen] = 0.0;
      // Two directions, each with a backtracking line search on the true minimum: the
      // soft-min's gradient, and the least-norm direction of the active corners' gradients
      // (which climbs where several corners tie or hexes are held at their floors). The
      // better of the two first accepted steps is taken.
      auto search = [&](const Eigen::Vector3d& dir, Eigen::Vector3d* to, Eval* got) {
        for (double t = kFirstStep * h; t > kLastStep * h; t *= 0.5) {
          Eigen::Vector3d cand;
          if (!put(x + t * dir, &cand)) continue;
          const Eval e = Evaluate(cand, false);
          if (Better(now, e)) {
            *to = cand;
            *got = e;
            return true;
          }
        }
        return false;
      };
      Eigen::Vector3d x1, x2;
      Eval e1, e2;
      const double gn = grad.norm();
      const bool by_soft = gn > 0 && std::isfinite(gn) && search(grad / gn, &x1, &e1);
      Eigen::Vector3d active_dir = ascent_ == Ascent::kSoftMinAndActiveSet ? tangential(ActiveSetDirection(x, frozen, now.min))
                                                                           : Eigen::Vector3d::Zero();
      if (constrained && active_dir.norm() > 1e-12) active_dir.normalize();
      else if (constrained) active_dir.setZero();
      const bool by_active = active_dir.squaredNorm() > 0 && search(active_dir, &x2, &e2);
      if (by_soft || by_active) {
        const bool take_active = by_active && (!by_soft || Better(e1, e2));
        x = take_active ? x2 : x1;
        now = take_active ? e2 : e1;
        has_grad = false;
        moved = true;
      }
      if (!moved) {  // pattern search along the axes: the min is not smooth where hexes tie
        const double t = kPatternStep * h;
        Eval best = now;
        Eigen::Vector3d best_x = x;
        // On a curved surface, along two directions of its tangent plane instead.
        Eigen::Vector3d dirs[3] = {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ()};
        if (edge != nullptr) {
          dirs[0] = tangent;
          dirs[1].setZero();
          dirs[2].setZero();
        } else if (surface >= 0) {
          int least = 0;
          for (int a = 1; a < 3; ++a)
            if (std::abs(normal[a]) < std::abs(normal[least])) least = a;
          dirs[0] = normal.cross(Eigen::Vector3d::Unit(least)).normalized();
          dirs[1] = normal.cross(dirs[0]);
          dirs[2].setZero();
        }
        for (int a = 0; a < 3; ++a)
          for (double sgn : {1.0, -1.0}) {
            if (a == frozen || dirs[a].squaredNorm() == 0) continue;
            Eigen::Vector3d cand;
            if (!put(x + sgn * t * dirs[a], &cand)) continue;
            const Eval e = Evaluate(cand, false);
            if (Better(best, e)) {
              best = e;
              best_x = cand;
            }
          }
        if (best_x != x) {
          x = best_x;
          now = best;
          has_grad = false;
          moved = true;
        }
      }
      if (!moved) break;
      ++made;
      update_normal();
    }
    if (made > 0) {
      for (int a = 0; a < 3; ++a)
        if (a != frozen) mesh_.xyz[3 * node + a] = x[a];  // the frozen coordinate stays bit-exact
      const Eigen::Vector3d placed = mesh_.node(node);
      for (Local& l : local_) {  // the incident hexes' scaled Jacobians at the new position
        l.p[l.at] = placed;
        double m = 1.0;
        bool collapsed = false;
        for (int c = 0; c < 8; ++c) {
          double q;
          if (!Corner(l.p, c, &q, nullptr, -2)) collapsed = true;
          m = std::min(m, q);
        }
        cur_[l.lh] = collapsed ? 0.0 : m;
      }
    }
    *moved_any = made > 0;
    return now.min - start_min;
  }

  // The level being worked towards (<= target): hexes at or above it stay there.
  void SetLevel(double level) { level_ = level; }

  double LocalMin(std::size_t w) const {
    double m = 1.0;
    for (std::uint32_t s = nb_.offset[w]; s < nb_.offset[w + 1]; ++s) m = std::min(m, cur_[nb_.incident[s]]);
    return m;
  }

 private:
  struct Local {
    std::array<Eigen::Vector3d, 8> p;
    int at = 0;
    double sj0 = 1.0;
    double fixed_min = 1.0;
    double sj_now = 1.0;  // before the node moves
    std::uint32_t lh = 0;  // local hex index
    bool collapsed = false;
  };

  // The scaled Jacobian a move must not take the hex below (Eval::keeps_target): the target
  // (or the kept floor) for a hex that was at or above it before the stage, the level for one
  // at or above it before this move; -2 (none) otherwise. (A hex not inverted must also stay so.)
  double HeldFloor(const Local& l) const {
    double floor = -2.0;
    if (l.sj0 >= target_) floor = target_;
    else if (l.sj0 >= keep_) floor = keep_;
    if (l.sj_now >= level_) floor = std::max(floor, level_);
    return floor;
  }

  // The value of corner c of p (det of its three normalised frame edges) and, when g is given,
  // its gradient with respect to the moving node: the corner itself (edge == -1) or the far end
  // of frame edge `edge`. Returns false for a collapsed edge (then q = -1, g = 0).
  static bool Corner(const std::array<Eigen::Vector3d, 8>& p, int c, double* q, Eigen::Vector3d* g, int edge) {
    const auto& f = hex::kCornerFrame[c];
    Eigen::Vector3d e[3];
    double len[3];
    for (int k = 0; k < 3; ++k) {
      e[k] = p[f[k]] - p[c];
      len[k] = e[k].norm();
      if (len[k] == 0) {
        *q = -1.0;
        if (g) g->setZero();
        return false;
      }
    }
    if (!g) {  // the value only: one division
      *q = e[0].dot(e[1].cross(e[2])) / (len[0] * len[1] * len[2]);
      return true;
    }
    for (int k = 0; k < 3; ++k) e[k] /= len[k];
    *q = e[0].dot(e[1].cross(e[2]));
    if (g) {
      // d q / d e_k (unnormalised) = (I - ê ê^T) (ê_{k+1} x ê_{k+2}) / |e_k|.
      auto dk = [&](int k) {
        const Eigen::Vector3d n = e[(k + 1) % 3].cross(e[(k + 2) % 3]);
        return Eigen::Vector3d((n - e[k] * e[k].dot(n)) / len[k]);
      };
      if (edge >= 0) {
        *g = dk(edge);
      } else {
        *g = -(dk(0) + dk(1) + dk(2));
      }
    }
    return true;
  }

  HexMesh& mesh_;
  const Neighbourhood& nb_;
  double target_;
  double keep_;
  double level_;
  Ascent ascent_;
  const SurfaceSlides* slides_;
  std::array<std::array<Affected, 4>, 8> affected_{};
  std::vector<double> cur_;  // per local hex: its scaled Jacobian now
  std::vector<Local> local_;
  std::vector<double> values_;
  std::vector<Eigen::Vector3d> grads_;
  std::vector<Eigen::Vector3d> active_;  // ActiveSetDirection's gradients
};

// One run of the stage; `slides` null: the curved surfaces' nodes stay put. `keep`: hexes at or
// above it stay there as well (the polish keeps the first target; -2: none); `below_keep`, when
// given, gets the hexes below it at the end (only hexes below the target can be below it).
Result<ImproveFigures> ImproveOnce(HexMesh& mesh, const ImproveOptions& options, const RunContext& ctx,
                                   const SurfaceSlides* slides, double keep = -2.0,
                                   std::uint64_t* below_keep = nullptr) {
  const auto t0 = std::chrono::steady_clock::now();
  ImproveFigures fig;
  fig.target_min_sj = options.target_min_sj;
  auto finish = [&]() {
    fig.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return fig;
  };
  if (!(options.target_min_sj > -1.0 && options.target_min_sj <= 1.0))
    return InvalidArgument("improve: target_min_sj (" + std::to_string(options.target_min_sj) + ") must be in (-1, 1]");
  if (options.max_sweeps < 0) return InvalidArgument("improve: max_sweeps must be >= 0");
  if (options.steps_per_visit < 1) return InvalidArgument("improve: steps_per_visit must be >= 1");
  if (options.mode == ImproveMode::kOff) return finish();
  const std::size_t nh = mesh.hex_count(), nn = mesh.node_count();
  if (nh == 0) return finish();
  const double target = options.target_min_sj;
  auto poll = [&ctx](std::size_t i) { return (i & 0xffff) == 0 && ctx.cancelled(); };
  auto cancelled = [&]() { return Cancelled("cancelled while improving quality"); };
  ctx.report("improve", 0.0, "finding poor hexes");

  // 1. The hexes below the target and the mesh minimum (one parallel pass).
  // The minimum per block of kBlock hexes is kept, so that the minimum after the stage needs
  // only the blocks that hold a changed hex.
  struct Part {
    double min = 1.0;
    std::vector<std::uint32_t> bad;
    std::size_t first_block = 0;
    std::vector<double> block_min;
  };
  std::vector<Part> parts(4);
  const int chunks = detail::ParallelChunks(nh, [&](int chunk, std::size_t begin, std::size_t end) {
    Part& part = parts[chunk];
    part.first_block = begin / kBlock;
    part.block_min.assign(end > begin ? (end - 1) / kBlock - part.first_block + 1 : 0, 1.0);
    for (std::size_t h = begin; h < end; ++h) {
      if (poll(h - begin)) return;
      const double s = HexSj(mesh, h);
      part.min = std::min(part.min, s);
      double& bm = part.block_min[h / kBlock - part.first_block];
      bm = std::min(bm, s);
      if (s < target) part.bad.push_back(static_cast<std::uint32_t>(h));
    }
  });
  if (ctx.cancelled()) return cancelled();
  auto lap = [&ctx, t0](const char* what) {
    if (ctx.log)
      ctx.note(LogLevel::kDebug, std::string("improve: ") + what + " at " +
                                     std::to_string(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()) + " s");
  };
  lap("scaled Jacobians");
  std::vector<std::uint32_t> bad;
  fig.min_sj_before = 1.0;
  std::vector<double> block_min((nh + kBlock - 1) / kBlock, 1.0);
  for (int c = 0; c < chunks; ++c) {
    fig.min_sj_before = std::min(fig.min_sj_before, parts[c].min);
    bad.insert(bad.end(), parts[c].bad.begin(), parts[c].bad.end());
    for (std::size_t b = 0; b < parts[c].block_min.size(); ++b)
      block_min[parts[c].first_block + b] = std::min(block_min[parts[c].first_block + b], parts[c].block_min[b]);
  }
  parts = {};
  fig.hexes_below_target_before = bad.size();
  fig.min_sj_after = fig.min_sj_before;
  fig.hexes_below_target_after = bad.size();
  if (bad.empty() || options.max_sweeps == 0) return finish();

  // 2. The work nodes: those of the poor hexes.
  std::vector<std::uint8_t> mark(nn, 0);
  for (std::uint32_t h : bad)
    for (int c = 0; c < 8; ++c) mark[mesh.hexes[8 * h + c]] = 1;
  bad = {};
  Neighbourhood nb;
  for (std::size_t n = 0; n < nn; ++n)
    if (mark[n] != 0) nb.work.push_back(static_cast<std::uint32_t>(n));
  fig.work_nodes = nb.work.size();
  auto local_of = [&nb](std::uint32_t node) {
    const auto it = std::lower_bound(nb.work.begin(), nb.work.end(), node);
    return it != nb.work.end() && *it == node ? static_cast<std::uint32_t>(it - nb.work.begin()) : kNone;
  };

  lap("work nodes");
  // 3. The hexes incident to a work node (the only ones a move can change) and the incidence.
  nb.hexes = HexesTouching(mesh, mark, poll);
  if (ctx.cancelled()) return cancelled();
  fig.hexes_touched = nb.hexes.size();
  nb.sj0.resize(nb.hexes.size());
  nb.offset.assign(nb.work.size() + 1, 0);
  nb.corner_work.resize(8 * nb.hexes.size());
  auto& slot_node = nb.corner_work;
  for (std::size_t lh = 0; lh < nb.hexes.size(); ++lh) {
    nb.sj0[lh] = HexSj(mesh, nb.hexes[lh]);
    for (int c = 0; c < 8; ++c) {
      const std::uint32_t n = mesh.hexes[8 * nb.hexes[lh] + c];
      const std::uint32_t w = mark[n] ? local_of(n) : kNone;
      slot_node[8 * lh + c] = w;
      if (w != kNone) ++nb.offset[w + 1];
    }
  }
  for (std::size_t w = 0; w < nb.work.size(); ++w) nb.offset[w + 1] += nb.offset[w];
  nb.incident.resize(nb.offset.back());
  {
    std::vector<std::uint32_t> fill(nb.offset.begin(), nb.offset.end() - 1);
    for (std::size_t s = 0; s < slot_node.size(); ++s)
      if (slot_node[s] != kNone) nb.incident[fill[slot_node[s]]++] = static_cast<std::uint32_t>(s / 8);
  }

  lap("incidence");
  // 4. What may move. A node on no boundary quad, not on the domain box (the mesh's bounding
  // box: the domain is meshed whole) and with all incident hexes of one material is free. A node
  // whose boundary quads all lie on one axis plane (inside a planar patch of an interface or of a
  // domain side) may slide within that plane when options.boundary_nodes is kSlideInPlane: its quads stay on
  // the plane and tile the same planar region, so the boundary surface, and with it every
  // material volume, is unchanged. Any other node is fixed.
  Eigen::Vector3d lo = mesh.node(0), hi = lo;
  for (std::size_t n = 1; n < nn; ++n) {
    lo = lo.cwiseMin(mesh.node(n));
    hi = hi.cwiseMax(mesh.node(n));
  }
  constexpr std::int8_t kNoPlane = -1, kManyPlanes = -2;
  std::vector<std::int8_t> plane(nb.work.size(), kNoPlane);  // axis of the node's quads' plane
  for (std::size_t q = 0; q < mesh.quad_count(); ++q) {
    const std::uint32_t* qv = &mesh.quads[4 * q];
    if (!mark[qv[0]] && !mark[qv[1]] && !mark[qv[2]] && !mark[qv[3]]) continue;
    int axis = kManyPlanes;
    for (int a = 0; a < 3 && axis == kManyPlanes; ++a) {
      const double c = mesh.xyz[3 * qv[0] + a];
      if (mesh.xyz[3 * qv[1] + a] == c && mesh.xyz[3 * qv[2] + a] == c && mesh.xyz[3 * qv[3] + a] == c) axis = a;
    }
    for (int k = 0; k < 4; ++k) {
      if (!mark[qv[k]]) continue;
      std::int8_t& p = plane[local_of(qv[k])];
      if (p == kNoPlane) p = static_cast<std::int8_t>(axis);
      else if (p != axis) p = kManyPlanes;
    }
  }
  mark = {};
  std::vector<std::int8_t> motion(nb.work.size(), kFixed);
  const bool slide_on_surfaces = slides != nullptr;  // ImproveQuality passes usable ones or none
  std::vector<int> surface_of(slide_on_surfaces ? nb.work.size() : 0, -1);
  std::vector<const EdgeSlide*> edge_of(slide_on_surfaces ? nb.work.size() : 0, nullptr);
  for (std::size_t w = 0; w < nb.work.size(); ++w) {
    const std::uint32_t b = nb.offset[w], e = nb.offset[w + 1];
    if (b == e) continue;
    bool mixed = false;
    for (std::uint32_t s = b; s < e && !mixed; ++s)
      mixed = mesh.hex_material[nb.hexes[nb.incident[s]]] != mesh.hex_material[nb.hexes[nb.incident[b]]];
    const Eigen::Vector3d x = mesh.node(nb.work[w]);
    int box_axes = 0, box_axis = -1;
    for (int a = 0; a < 3; ++a)
      if (x[a] == lo[a] || x[a] == hi[a]) {
        ++box_axes;
        box_axis = a;
      }
    if (plane[w] == kNoPlane) {
      if (!mixed && box_axes == 0) motion[w] = kFree;
    } else if (plane[w] >= 0 && options.boundary_nodes == BoundaryNodes::kSlideInPlane && (box_axes == 0 || (box_axes == 1 && box_axis == plane[w]))) {
      motion[w] = static_cast<std::int8_t>(kSlideX + plane[w]);
    } else if (slide_on_surfaces && mixed && box_axes == 0) {
      const auto it = std::lower_bound(slides->nodes.begin(), slides->nodes.end(), nb.work[w]);
      if (slides->project && it != slides->nodes.end() && *it == nb.work[w]) {
        motion[w] = kOnSurface;
        surface_of[w] = slides->surface[static_cast<std::size_t>(it - slides->nodes.begin())];
      } else if (const EdgeSlide* e = options.edge_nodes == EdgeNodes::kSlideAlongEdge
                                          ? FindEdgeSlide(slides->edges, nb.work[w])
                                          : nullptr;
                 e != nullptr && OnEdge(*e, x)) {
        motion[w] = kOnEdge;
        edge_of[w] = e;
      }
    }
  }
  std::vector<std::uint32_t> order;
  for (std::size_t w = 0; w < nb.work.size(); ++w)
    if (motion[w] != kFixed) order.push_back(static_cast<std::uint32_t>(w));
  for (std::uint32_t w : order)
    (motion[w] == kFree        ? fig.free_nodes
     : motion[w] == kOnSurface ? fig.surface_nodes
     : motion[w] == kOnEdge    ? fig.edge_nodes
                               : fig.sliding_nodes) += 1;
  std::vector<double> start_xyz(3 * order.size());
  for (std::size_t i = 0; i < order.size(); ++i)
    for (int a = 0; a < 3; ++a) start_xyz[3 * i + a] = mesh.xyz[3 * nb.work[order[i]] + a];

  lap("motion classes");
  // 5. Levels: the worst hexes are raised first, to the next multiple of kLevelStep above the
  // minimum, then all of them to the next, and so on up to the target, so that the few worst
  // hexes get room before the many near the target are held at it. Within a level: sweeps
  // over the active nodes whose local minimum is below the level, worst first; a node is
  // active in a level's first sweep and again after a node sharing a hex with it moved.
  NodeOptimizer opt(mesh, nb, target, keep, options.ascent, slides);
  std::vector<double> levels;
  for (double l = (std::floor(fig.min_sj_before / kLevelStep) + 1) * kLevelStep; l < target - 1e-9; l += kLevelStep)
    levels.push_back(l);
  levels.push_back(target);
  std::vector<double> local_min(nb.work.size());
  std::vector<char> active(nb.work.size(), 0), next(nb.work.size(), 0);
  std::vector<std::uint32_t> todo;
  const int total_sweeps = options.max_sweeps * static_cast<int>(levels.size());
  for (double level : levels) {
    opt.SetLevel(level);
    for (std::uint32_t w : order) active[w] = 1;
    for (int sweep = 0; sweep < options.max_sweeps; ++sweep) {
      todo.clear();
      for (std::uint32_t w : order) {
        if (!active[w]) continue;
        local_min[w] = opt.LocalMin(w);
        if (local_min[w] < level) todo.push_back(w);
      }
      if (todo.empty()) break;
      std::stable_sort(todo.begin(), todo.end(), [&](std::uint32_t a, std::uint32_t b) { return local_min[a] < local_min[b]; });
      std::fill(next.begin(), next.end(), 0);
      std::size_t moves = 0;
      for (std::size_t i = 0; i < todo.size(); ++i) {
        if ((i & 0xff) == 0 && ctx.cancelled()) return cancelled();
        const std::uint32_t w = todo[i];
        bool moved = false;
        const int frozen = motion[w] == kFree || motion[w] == kOnSurface || motion[w] == kOnEdge ? -1 : motion[w] - kSlideX;
        const int surface = motion[w] == kOnSurface ? surface_of[w] : -1;
        const EdgeSlide* edge = motion[w] == kOnEdge ? edge_of[w] : nullptr;
        const double gain = opt.Improve(w, frozen, surface, edge, options.steps_per_visit, &moved);
        if (!moved) continue;
        moves += gain > kMinGain;
        for (std::uint32_t s = nb.offset[w]; s < nb.offset[w + 1]; ++s)
          for (int c = 0; c < 8; ++c) {
            const std::uint32_t v = nb.corner_work[8 * nb.incident[s] + c];
            if (v != kNone && motion[v] != kFixed) next[v] = 1;
          }
      }
      ++fig.sweeps;
      ctx.note(LogLevel::kDebug, "improve: level " + std::to_string(level) + " sweep " + std::to_string(sweep + 1) + ": " +
                                     std::to_string(todo.size()) + " nodes visited, " + std::to_string(moves) + " gained");
      ctx.report("improve", std::min(1.0, static_cast<double>(fig.sweeps) / total_sweeps), "sweep " + std::to_string(fig.sweeps));
      if (moves == 0) break;
      active.swap(next);
    }
  }
  if (ctx.cancelled()) return cancelled();
  // Restore the original order for counting moved nodes.
  std::vector<std::uint32_t> by_id(order);
  for (std::size_t i = 0, j = 0; i < nb.work.size(); ++i)
    if (motion[i] != kFixed) by_id[j++] = static_cast<std::uint32_t>(i);
  for (std::size_t i = 0; i < by_id.size(); ++i) {
    bool moved = false;
    for (int a = 0; a < 3; ++a) moved = moved || mesh.xyz[3 * nb.work[by_id[i]] + a] != start_xyz[3 * i + a];
    fig.nodes_moved += moved;
  }

  lap("sweeps");
  // 6. Figures after: only hexes incident to a work node can have changed; the blocks that hold
  // one are measured again, the others keep their minimum. Every hex below the target is in
  // such a block (the others did not change and were at or above it).
  std::vector<char> dirty(block_min.size(), 0);
  for (std::uint32_t h : nb.hexes) dirty[h / kBlock] = 1;
  std::uint64_t below = 0, below_kept = 0;
  for (std::size_t b = 0; b < dirty.size(); ++b) {
    if (!dirty[b]) continue;
    if ((b & 0xff) == 0 && ctx.cancelled()) return cancelled();
    double m = 1.0;
    for (std::size_t h = b * kBlock; h < std::min(nh, (b + 1) * kBlock); ++h) {
      const double sj = HexSj(mesh, h);
      m = std::min(m, sj);
      below += sj < target;
      below_kept += sj < keep;
    }
    block_min[b] = m;
  }
  fig.hexes_below_target_after = below;
  if (below_keep != nullptr) *below_keep = below_kept;
  fig.min_sj_after = *std::min_element(block_min.begin(), block_min.end());
  ctx.report("improve", 1.0, "done");
  return finish();
}

// The stage to options' target, with the curved surfaces' nodes as options.curved_nodes says
// (`slides` usable or null); `keep` and `below_keep` as ImproveOnce's.
Result<ImproveFigures> ImproveToTarget(HexMesh& mesh, const ImproveOptions& options, const RunContext& ctx,
                                       const SurfaceSlides* slides, double keep, std::uint64_t* below_keep) {
  if (slides == nullptr || options.curved_nodes == CurvedNodes::kFixed)
    return ImproveOnce(mesh, options, ctx, nullptr, keep, below_keep);
  if (options.curved_nodes == CurvedNodes::kSlideOnSurface) return ImproveOnce(mesh, options, ctx, slides, keep, below_keep);
  // kSlideWherePoor: with them fixed first, then, where hexes stay below the target, again
  // with them sliding. Each run never lowers the minimum, so neither does the pair.
  auto first = ImproveOnce(mesh, options, ctx, nullptr, keep, below_keep);
  if (!first || first->hexes_below_target_after == 0) return first;
  auto second = ImproveOnce(mesh, options, ctx, slides, keep, below_keep);
  if (!second) return second;
  ImproveFigures fig = *first;
  fig.min_sj_after = second->min_sj_after;
  fig.hexes_below_target_after = second->hexes_below_target_after;
  fig.surface_nodes = second->surface_nodes;
  fig.edge_nodes = second->edge_nodes;
  fig.nodes_moved += second->nodes_moved;  // a node moved in both counts twice
  fig.sweeps += second->sweeps;
  fig.seconds += second->seconds;
  return fig;
}

Status CheckPolishTarget(const ImproveOptions& options) {
  if (!(options.polish_target > -1.0 && options.polish_target <= 1.0))
    return InvalidArgument("improve: polish_target (" + std::to_string(options.polish_target) + ") must be in (-1, 1]");
  return Status();
}

// `slides` when they can be used (surface nodes to slide and a projection, or edge nodes that
// options let slide), else null.
const SurfaceSlides* Usable(const SurfaceSlides* slides, const ImproveOptions& options) {
  if (slides == nullptr) return nullptr;
  const bool surfaces = !slides->nodes.empty() && slides->project;
  const bool edges = !slides->edges.empty() && options.edge_nodes == EdgeNodes::kSlideAlongEdge;
  return surfaces || edges ? slides : nullptr;
}

}  // namespace

Result<ImproveFigures> PolishQuality(HexMesh& mesh, const ImproveOptions& options, const ImproveFigures& so_far,
                                     const RunContext& ctx, const SurfaceSlides* slides) {
  if (Status s = CheckPolishTarget(options); !s) return s.error();
  const SurfaceSlides* usable = Usable(slides, options);
  const bool polish = options.mode != ImproveMode::kOff && options.max_sweeps > 0 &&
                      options.polish_target > options.target_min_sj && so_far.min_sj_after < options.polish_target &&
                      so_far.min_sj_after > 0.0 &&
                      (options.polish == Polish::kAlways || (options.polish == Polish::kWithCurvedSurfaces && usable));
  if (!polish) return so_far;
  // The same stage to polish_target, holding every hex at or above the first target there
  // (ImproveOnce's `keep`), so the count below it cannot grow. Every hex below the first
  // target is below polish_target, so the run recounts them all (none: it found none below
  // polish_target, hence none below the first target either).
  ImproveOptions po = options;
  po.target_min_sj = options.polish_target;
  std::uint64_t below_target = 0;
  ctx.note(LogLevel::kDebug, "improve: polish to " + std::to_string(po.target_min_sj) + " from min " +
                                 std::to_string(so_far.min_sj_after));
  auto polished = ImproveToTarget(mesh, po, ctx, usable, options.target_min_sj, &below_target);
  if (!polished) return polished.error();
  ImproveFigures out = so_far;
  out.polished = true;
  out.polish_target = options.polish_target;
  out.min_sj_before_polish = so_far.min_sj_after;
  out.min_sj_after = polished->min_sj_after;
  out.hexes_below_target_after = below_target;
  out.hexes_below_polish_target_after = polished->hexes_below_target_after;
  out.nodes_moved += polished->nodes_moved;  // (the node classes are the first run's)
  out.sweeps += polished->sweeps;
  out.seconds += polished->seconds;
  return out;
}

Result<ImproveFigures> ImproveQuality(HexMesh& mesh, const ImproveOptions& options, const RunContext& ctx,
                                      const SurfaceSlides* slides) {
  if (Status s = CheckPolishTarget(options); !s) return s.error();
  auto fig = ImproveToTarget(mesh, options, ctx, Usable(slides, options), -2.0, nullptr);
  if (!fig) return fig;
  return PolishQuality(mesh, options, *fig, ctx, slides);
}

}  // namespace hexmesh
