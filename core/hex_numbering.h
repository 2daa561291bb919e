// The one table of canonical hexahedron numbering used by every kernel and writer.
// It is the Gmsh / VTK_HEXAHEDRON order: corners 0-3 on the bottom (z = 0) counter-clockwise
// seen from +z, corners 4-7 above them. Reference coordinates are in {0,1}^3.
#pragma once

#include <array>

namespace hexmesh::hex {

inline constexpr int kCorners = 8;
inline constexpr int kEdges = 12;
inline constexpr int kFaces = 6;

// kCornerRef[c] = reference coordinates (x, y, z) of corner c.
inline constexpr std::array<std::array<int, 3>, 8> kCornerRef = {{
    {0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}}};

// Edges in Gmsh's order.
inline constexpr std::array<std::array<int, 2>, 12> kEdgeCorners = {{
    {0, 1}, {0, 3}, {0, 4}, {1, 2}, {1, 5}, {2, 3}, {2, 6}, {3, 7}, {4, 5}, {4, 7}, {5, 6}, {6, 7}}};

// Faces with corners ordered so that the right-hand normal points out of the hex.
// Order: -x, +x, -y, +y, -z, +z (face f has outward normal along axis f/2, sign f%2).
inline constexpr std::array<std::array<int, 4>, 6> kFaceCorners = {{
    {0, 4, 7, 3}, {1, 2, 6, 5}, {0, 1, 5, 4}, {2, 3, 7, 6}, {0, 3, 2, 1}, {4, 5, 6, 7}}};

// For each corner, its three neighbours along +x/-x, +y/-y, +z/-z edges, ordered so that
// (n0 - c, n1 - c, n2 - c) is a right-handed frame for an undistorted hex. Used by the
// corner Jacobians (Verdict's hex scaled Jacobian).
inline constexpr std::array<std::array<int, 3>, 8> kCornerFrame = {{
    {1, 3, 4}, {2, 0, 5}, {3, 1, 6}, {0, 2, 7}, {7, 5, 0}, {4, 6, 1}, {5, 7, 2}, {6, 4, 3}}};

// The corner at reference coordinates (x, y, z) in {0,1}^3.
constexpr int CornerAt(int x, int y, int z) {
  constexpr int table[2][2][2] = {{{0, 4}, {3, 7}}, {{1, 5}, {2, 6}}};
  return table[x][y][z];
}

}  // namespace hexmesh::hex
