// SolidIndex: the queries boundary fitting asks of a checked closed triangle surface (a solid):
// an exact inside test, closest points (free, within an axis plane, on an axis line), and the
// surface's axis-aligned planar faces. Built once per solid; every const method is safe to
// call from several threads at once.
//
// Precondition of Build: `surface` passed CheckSurface (core/check_surface.h): closed,
// manifold, outward, no self-intersection, |coordinates| <= 1e9.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "core/model.h"
#include "core/triangle_surface.h"

namespace hexmesh {

// A plane x[axis] = coordinate that carries planar faces of the surface.
struct AxisFacePlane {
  int axis = 0;
  double coordinate = 0.0;
  // True when every triangle of the face group has all three vertices exactly on the plane;
  // false for near-axis faces (normal within the tolerance) whose coordinate is the
  // area-weighted mean of their vertices.
  bool exact = true;
  double area = 0.0;  // total area of the triangles in the group
};

struct SurfacePoint {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();   // on the surface
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // unit outward normal of `triangle`
  double distance = 0.0;                             // |point - query|
  std::uint32_t triangle = 0;                        // index into surface().triangles / 3
};

// The point of triangle abc closest to p (Voronoi regions of its vertices, edges and face;
// Ericson, Real-Time Collision Detection, 5.1.5).
Eigen::Vector3d ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                       const Eigen::Vector3d& c);

class SolidIndex {
 public:
  // Takes the surface; builds the acceleration grids. O(triangles).
  explicit SolidIndex(TriangleSurface surface);
  ~SolidIndex();
  SolidIndex(const SolidIndex&) = delete;
  SolidIndex& operator=(const SolidIndex&) = delete;

  const TriangleSurface& surface() const;
  const Box& bounds() const;  // axis-aligned bounds of the vertices
  double volume() const;      // enclosed volume (divergence theorem), > 0
  double area() const;

  // Whether p is inside the solid. Exact: parity of the crossings of a ray from p along +z,
  // decided with the exact predicates of core/exact_predicates.h and a symbolic perturbation
  // (simulation of simplicity: p is moved by (eps^2, eps^3, eps) with eps -> 0, i.e. up
  // first, then +x, then +y), so rays through edges, vertices or along vertical faces are
  // counted consistently and no tolerance is involved. A point exactly on the surface gets
  // the answer of its perturbed copy (deterministic): on a face whose outward normal has
  // n.z > 0 (a top face) it is outside, n.z < 0 inside; on a vertical face the x (then y)
  // component decides the same way. Cost: the triangles whose xy-bounds contain p (a 2D grid).
  bool Contains(const Eigen::Vector3d& p) const;

  // Closest point of the surface to p (a bounding volume hierarchy over the triangles).
  // Deterministic: ties between triangles resolve the same way on every call.
  SurfacePoint Closest(const Eigen::Vector3d& p) const;

  // Closest point to p of the surface's cut with the plane x[axis] = c (the polyline
  // triangle ∩ plane over the triangles not lying in the plane; for a planar face of the
  // surface on that plane this is the face's rim). nullopt when the plane misses the surface.
  std::optional<SurfacePoint> ClosestInPlane(const Eigen::Vector3d& p, int axis, double c) const;

  // Closest point to p among the points where the line {x[axis0] = c0, x[axis1] = c1}
  // (axis0 != axis1) meets the surface (edges lying on the line count with their nearest
  // point). nullopt when the line misses the surface.
  std::optional<SurfacePoint> ClosestOnLine(const Eigen::Vector3d& p, int axis0, double c0, int axis1,
                                            double c1) const;

  // Planar faces of the surface whose normal is within `tolerance_deg` of a coordinate axis,
  // grouped by plane (triangles of one group lie within 1e-9 of the bounds' diagonal of one
  // plane), with area >= min_area_fraction of the whole surface. Sorted by axis, then
  // coordinate. Exact planes are the ones shape recognition keeps exactly.
  std::vector<AxisFacePlane> AxisFacePlanes(double tolerance_deg = 0.5, double min_area_fraction = 1e-4) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hexmesh
