// Mesh file writers: Gmsh MSH 4.1 (ASCII or binary), VTK XML UnstructuredGrid (.vtu) and
// Abaqus (.inp). The stream writers do the formatting; WriteMeshFile picks one by the path's
// extension and writes the file atomically (a temporary beside it, then a rename).
//
// Errors (never exceptions):
//   kInvalidArgument  an unknown file extension, or a scaled_jacobian of the wrong size.
//   kInternal         the mesh breaks an invariant of core/hex_mesh.h (a node index out of
//                     range, a hex material without a region, a quad tag without a
//                     BoundaryTag, a boundary quad that is no hex's face, ...), or, from
//                     WriteMeshFile only, the file could not be written: such a message
//                     starts with "cannot write '<path>': " and ends with the errno text.
//                     The stream writers report a failed stream as "output stream failed".
//
// Names in the files:
//   .msh  physical names are the region / boundary tag names ('"' replaced by '\'');
//   .inp  ELSET and SURFACE names: every character outside
//         [A-Za-z0-9_] becomes '_', "N_" is put before a name that does not start with a
//         letter, at most 80 characters; a name equal (ignoring case) to one written
//         before gets "_<material or tag id>" appended.
//   An empty region name is written as "material_<id>", an empty tag name as
//   "boundary_<id>".
#pragma once

#include <ostream>
#include <string>
#include <vector>

#include "core/hex_mesh.h"
#include "core/result.h"

namespace hexmesh::io {

enum class MshEncoding { kAscii, kBinary };

struct WriteOptions {
  MshEncoding msh = MshEncoding::kAscii;
};

// Gmsh MSH 4.1. $PhysicalNames: one 3D physical per region (tag = material id) and one 2D
// physical per boundary tag (tag = BoundaryTag id). $Entities: one volume per region
// (entity tag = material id) and one surface per boundary tag (entity tag = tag id).
// $Nodes: one block on the first volume. $Elements: a block of 8-node hexes (type 5) per
// region, then a block of 4-node quads (type 3) per boundary tag. Node tag = node index + 1,
// element tag = hex index + 1 for hexes and hex_count + quad index + 1 for quads.
Status WriteMsh(std::ostream& out, const HexMesh& mesh, MshEncoding encoding);

// VTK XML UnstructuredGrid, raw binary appended data (UInt64 block headers): Float64
// points, Int64 connectivity and offsets, UInt8 types (12 = VTK_HEXAHEDRON), cell data
// Int32 "material" and Float64 "scaled_jacobian" (one value per hex, in hex order). Only
// the hexes: boundary quads are not written.
Status WriteVtu(std::ostream& out, const HexMesh& mesh,
                const std::vector<double>& scaled_jacobian);

// Abaqus input: *NODE, *ELEMENT TYPE=C3D8 (node and element numbers = index + 1; C3D8's
// node order is the canonical one), one *ELSET per region, and one *SURFACE, TYPE=ELEMENT
// per boundary tag listing (element, S1..S6) for each of its quads. A quad belongs to the
// hex it is a face of; an interface quad to the hex of the tag's material_a.
Status WriteAbaqusInp(std::ostream& out, const HexMesh& mesh);

// True for a path ending in .msh, .vtu or .inp (case-insensitive).
bool IsSupportedMeshPath(const std::string& path);

// Writes `path` in the format of its extension (options.msh picks the .msh encoding;
// scaled_jacobian is used by .vtu only). Writes path + ".tmp.<pid>" first and renames it
// onto `path`; on any failure the temporary is removed and `path` is left untouched.
Status WriteMeshFile(const std::string& path, const HexMesh& mesh,
                     const std::vector<double>& scaled_jacobian, const WriteOptions& options);

}  // namespace hexmesh::io
