// Robust orientation predicates for the surface checks (internal to the core).
//
// Orient2d(a, b, c) and Orient3d(a, b, c, d) return the exact sign (-1, 0, +1) of
//   det [a-c; b-c]           (positive: a, b, c counterclockwise)
//   det [a-d; b-d; c-d]      (positive: d below the plane of a, b, c seen counterclockwise)
// in two steps: the determinant in double precision with a forward error bound (a filter,
// 10x looser than Shewchuk's published bounds, so conservative), and when the value is
// within the bound, an exact evaluation in floating-point expansion arithmetic: the
// determinant is written as the sum of products of the raw coordinates (Leibniz formula on
// [a 1; b 1; c 1] and [a 1; b 1; c 1; d 1]; or, when the differences to the last point
// are exact (TwoDiff with no error, the usual case), the 2x2 / 3x3 determinant of the
// differences), each product made exact with fused
// multiply-add (TwoProduct), and the terms accumulated without rounding into a
// non-overlapping expansion (TwoSum / grow-expansion); the sign of an expansion is the sign
// of its largest component. The exact step is exact as long as no product overflows or
// underflows: CheckSurface bounds |coordinates| (1e9 by default, so products stay below
// 1e27); nonzero coordinates below about 1e-95 in magnitude could underflow and are the one
// case where the result may be wrong.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>

namespace hexmesh::detail {

// A non-overlapping expansion, components in increasing magnitude, zeros removed.
class Expansion {
 public:
  void add(double b) {  // grow-expansion: exact
    std::size_t out = 0;
    double q = b;
    for (std::size_t i = 0; i < n_; ++i) {
      const double x = q + c_[i];
      const double bv = x - q;
      const double av = x - bv;
      const double err = (q - av) + (c_[i] - bv);
      q = x;
      if (err != 0.0) c_[out++] = err;
    }
    if (q != 0.0) c_[out++] = q;
    n_ = out;
  }
  // Adds sign * x * y * z exactly.
  void add_product(double x, double y, double z, int sign) {
    const double p = x * y;
    const double pe = std::fma(x, y, -p);
    const double p1 = p * z;
    const double e1 = std::fma(p, z, -p1);
    const double p2 = pe * z;
    const double e2 = std::fma(pe, z, -p2);
    add(sign * p1);
    add(sign * e1);
    add(sign * p2);
    add(sign * e2);
  }
  int sign() const {
    if (n_ == 0) return 0;
    return c_[n_ - 1] > 0 ? 1 : -1;
  }

 private:
  // 24 terms x 4 components: at most 96 nonzero components ever.
  std::array<double, 128> c_{};
  std::size_t n_ = 0;
};

inline int Sign(double v) { return v > 0 ? 1 : (v < 0 ? -1 : 0); }

// x - y as hi + lo exactly (TwoDiff).
inline void TwoDiff(double x, double y, double& hi, double& lo) {
  hi = x - y;
  const double bv = x - hi;
  const double av = hi + bv;
  lo = (x - av) + (bv - y);
}

inline int Orient2dLeibniz(const double* a, const double* b, const double* c);
inline int Orient3dLeibniz(const double* a, const double* b, const double* c, const double* d);

inline int Orient2dExact(const double* a, const double* b, const double* c) {
  double d[4], err[4];
  TwoDiff(a[0], c[0], d[0], err[0]);
  TwoDiff(a[1], c[1], d[1], err[1]);
  TwoDiff(b[0], c[0], d[2], err[2]);
  TwoDiff(b[1], c[1], d[3], err[3]);
  if (err[0] == 0 && err[1] == 0 && err[2] == 0 && err[3] == 0) {  // exact differences: 2 products
    Expansion e;
    e.add_product(d[0], d[3], 1.0, 1);
    e.add_product(d[1], d[2], 1.0, -1);
    return e.sign();
  }
  return Orient2dLeibniz(a, b, c);
}

inline int Orient2dLeibniz(const double* a, const double* b, const double* c) {
  Expansion e;
  e.add_product(a[0], b[1], 1.0, 1);
  e.add_product(a[0], c[1], 1.0, -1);
  e.add_product(a[1], b[0], 1.0, -1);
  e.add_product(a[1], c[0], 1.0, 1);
  e.add_product(b[0], c[1], 1.0, 1);
  e.add_product(b[1], c[0], 1.0, -1);
  return e.sign();
}

// 2D points given as pointers to (u, v).
inline int Orient2d(const double* a, const double* b, const double* c) {
  const double left = (a[0] - c[0]) * (b[1] - c[1]);
  const double right = (a[1] - c[1]) * (b[0] - c[0]);
  const double det = left - right;
  const double bound = 1e-14 * (std::fabs(left) + std::fabs(right));
  if (det > bound || -det > bound) return Sign(det);
  return Orient2dExact(a, b, c);
}

// Whether r, known to be collinear with p and q, lies within the closed segment [p, q]
// (2D points as pointers to (u, v)).
inline bool WithinSegment2d(const double* p, const double* q, const double* r) {
  return std::min(p[0], q[0]) <= r[0] && r[0] <= std::max(p[0], q[0]) && std::min(p[1], q[1]) <= r[1] &&
         r[1] <= std::max(p[1], q[1]);
}

// Whether the closed 2D segments [p, q] and [a, b] share a point (a proper crossing, or an
// end point on the other segment). Exact.
inline bool SegmentsMeet2d(const double* p, const double* q, const double* a, const double* b) {
  const int d1 = Orient2d(p, q, a), d2 = Orient2d(p, q, b);
  const int d3 = Orient2d(a, b, p), d4 = Orient2d(a, b, q);
  if (d1 * d2 < 0 && d3 * d4 < 0) return true;
  return (d1 == 0 && WithinSegment2d(p, q, a)) || (d2 == 0 && WithinSegment2d(p, q, b)) ||
         (d3 == 0 && WithinSegment2d(a, b, p)) || (d4 == 0 && WithinSegment2d(a, b, q));
}

inline int Orient3dExact(const double* a, const double* b, const double* c, const double* d) {
  // Usually the differences to d are exact: then det [a-d; b-d; c-d] is 6 products.
  double m[9];
  bool exact = true;
  for (int i = 0; i < 3 && exact; ++i) {
    const double* p = i == 0 ? a : (i == 1 ? b : c);
    for (int k = 0; k < 3; ++k) {
      double lo;
      TwoDiff(p[k], d[k], m[3 * i + k], lo);
      if (lo != 0) exact = false;
    }
  }
  if (exact) {
    Expansion e;
    e.add_product(m[0], m[4], m[8], 1);
    e.add_product(m[0], m[5], m[7], -1);
    e.add_product(m[3], m[7], m[2], 1);
    e.add_product(m[3], m[8], m[1], -1);
    e.add_product(m[6], m[1], m[5], 1);
    e.add_product(m[6], m[2], m[4], -1);
    return e.sign();
  }
  return Orient3dLeibniz(a, b, c, d);
}

inline int Orient3dLeibniz(const double* a, const double* b, const double* c, const double* d) {
  // The det of the 4x4 matrix with rows (p.x, p.y, p.z, 1), by the Leibniz formula.
  const double* rows[4] = {a, b, c, d};
  std::array<int, 4> perm = {0, 1, 2, 3};
  Expansion e;
  do {
    int inversions = 0;
    for (int i = 0; i < 4; ++i)
      for (int j = i + 1; j < 4; ++j) inversions += perm[i] > perm[j];
    double f[3];
    int k = 0;
    for (int i = 0; i < 4; ++i)
      if (perm[i] != 3) f[k++] = rows[i][perm[i]];
    e.add_product(f[0], f[1], f[2], (inversions % 2) ? -1 : 1);
  } while (std::next_permutation(perm.begin(), perm.end()));
  return e.sign();
}

inline int Orient3d(const double* a, const double* b, const double* c, const double* d) {
  const double adx = a[0] - d[0], ady = a[1] - d[1], adz = a[2] - d[2];
  const double bdx = b[0] - d[0], bdy = b[1] - d[1], bdz = b[2] - d[2];
  const double cdx = c[0] - d[0], cdy = c[1] - d[1], cdz = c[2] - d[2];
  const double bc = bdy * cdz - bdz * cdy, ca = cdy * adz - cdz * ady, ab = ady * bdz - adz * bdy;
  const double det = adx * bc + bdx * ca + cdx * ab;
  const double perm = std::fabs(adx) * (std::fabs(bdy * cdz) + std::fabs(bdz * cdy)) +
                      std::fabs(bdx) * (std::fabs(cdy * adz) + std::fabs(cdz * ady)) +
                      std::fabs(cdx) * (std::fabs(ady * bdz) + std::fabs(adz * bdy));
  const double bound = 1e-14 * perm;
  if (det > bound || -det > bound) return Sign(det);
  return Orient3dExact(a, b, c, d);
}

}  // namespace hexmesh::detail
