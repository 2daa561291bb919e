// Readers of CAD body geometry: STL (ASCII and binary), OBJ and DXF (ASCII and binary) into
// triangle surfaces (core/triangle_surface.h). Not yet wired into meshing: the caller checks
// each surface with core/check_surface.h (closed, oriented, no self-intersection).
//
// Every reader takes the file's bytes (the server never writes temporary files); the stream
// form reads the stream to its end, the path form (…File) is a thin wrapper that reads the
// file and names it in messages. Errors (never exceptions) are kInvalidArgument with a
// message "<source>: <place>: <what>", the place being a line number (ASCII formats), a
// byte offset (binary DXF), a triangle index (binary STL) or a DXF entity handle; a file
// that cannot be read is "cannot read '<path>': <errno text>".
//
// The readers do not merge vertices or check the surface: a triangle of STL or a 3DFACE
// gets its own three vertices, and CheckSurface merges the exactly coincident ones.
#pragma once

#include <cstddef>
#include <istream>
#include <string>
#include <string_view>
#include <vector>

#include "core/result.h"
#include "core/triangle_surface.h"

namespace hexmesh::io {

struct GeometryRead {
  TriangleSurface surface;
  std::vector<std::string> warnings;  // things skipped or assumed, never silently
};

// STL. Binary is recognised by its size (84 + 50 * the header's triangle count), even when
// the 80-byte header starts with "solid"; ASCII by "solid" followed by text with "facet"
// (or "endsolid"). A file that is neither, or a binary one whose size does not match its
// triangle count, is an error giving the expected and the actual size. Several solids in
// one ASCII file are read into one surface. The facet normals are ignored (orientation
// comes from the vertex order; CheckSurface turns an inward surface). A facet loop of more
// than three vertices is fan-triangulated. Non-finite coordinates are errors.
Result<GeometryRead> ReadStl(std::string_view bytes, std::string_view source = "STL");
Result<GeometryRead> ReadStl(std::istream& in, std::string_view source = "STL");
Result<GeometryRead> ReadStlFile(const std::string& path);

// Wavefront OBJ: `v x y z [w]` (w and vertex colours ignored) and `f` with `i`, `i/t`,
// `i//n`, `i/t/n` references, 1-based or negative (relative to the vertices so far).
// Polygons are ear-clipped in their best-fit plane (a fan when ear clipping fails on a
// non-simple polygon, with a warning). `vt`, `vn`, `o`, `g`, `s`, `usemtl`, `mtllib` are
// ignored; other keywords (`l`, `p`, curves, ...) are counted in a warning. A line ending in
// '\' continues on the next.
Result<GeometryRead> ReadObj(std::string_view bytes, std::string_view source = "OBJ");
Result<GeometryRead> ReadObj(std::istream& in, std::string_view source = "OBJ");
Result<GeometryRead> ReadObjFile(const std::string& path);

struct DxfOptions {
  // Only entities on this layer (case-insensitive, as in CAD programs); empty: every layer.
  std::string layer;
  // > 0: every coordinate is multiplied by it and $INSUNITS is ignored. 0: the factor from
  // the header's $INSUNITS to the output unit (a warning when $INSUNITS is absent or
  // "unitless": factor 1).
  double scale = 0.0;
  // The output unit in millimetres, for $INSUNITS: 1 = mm (the examples' unit), 1000 = m.
  double output_unit_mm = 1.0;
  // Arcs (bulges, circles) are replaced by chords no farther than this from the true arc,
  // in output units (after scaling); each full circle gets at least 8 and at most
  // max_arc_segments chords.
  double chord_tolerance = 0.01;
  int max_arc_segments = 4096;
};

struct DxfLayer {
  std::string name;           // as written in the file
  TriangleSurface surface;    // every body of the layer (several shells)
  std::size_t entities = 0;   // entities that made it
};

struct DxfRead {
  std::vector<DxfLayer> layers;       // in order of first appearance; only non-empty ones
  std::vector<std::string> warnings;  // unsupported entities by type and count, assumptions
  int insunits = -1;                  // the header's $INSUNITS, -1 when absent
  double scale = 1.0;                 // the factor applied to every coordinate
};

// DXF, ASCII (group code / value line pairs) or binary ("AutoCAD Binary DXF" sentinel).
// The ENTITIES section is read, and the BLOCKS section's blocks where INSERTs place them.
// Entities made into surfaces:
//   3DFACE                  a triangle, or two when the fourth corner differs from the third;
//                           the 3DFACEs of a layer together should close a surface
//   POLYLINE, polyface      (flag 64) its faces (VERTEX records with 71..74 indices)
//   POLYLINE, polygon mesh  (flag 16) M x N quads, closed in M / N by flags 1 / 32
//   MESH                    its faces (subdivision is ignored: level 0 cage)
//   closed LWPOLYLINE / 2D POLYLINE with a nonzero thickness (39): a prism (see holes), the outline
//                           (bulge arcs tessellated) at the elevation, extruded by the
//                           thickness along the extrusion direction (210/220/230, the
//                           arbitrary-axis OCS); caps ear-clipped
//   CIRCLE with a nonzero thickness: a cylinder (a polygon prism within chord_tolerance)
//   INSERT (and MINSERT: 70 columns x 71 rows, 44 / 45 apart) the block's bodies, read in
//                           block coordinates and placed: p -> OCS(210/220/230) (point +
//                           R(50) (column, row offset) + R(50) diag(41, 42, 43) (p - base)),
//                           as CAD programs do (tests/io/check_geometry_readers.py compares
//                           with ezdxf's own expansion); a block's entities on layer 0 take
//                           the INSERT's layer (the layer filter applies to that); mirroring
//                           scales turn the triangles; the chord tolerance is divided by the
//                           largest scale; blocks nest (INSERTs inside blocks). A block's
//                           outlines nest as holes among themselves only. A block is read
//                           once per layer and tolerance, however often it is placed.
//                           Skipped with a warning naming the INSERT: an undefined or
//                           unnamed block, a zero scale, MINSERT counts below 1. Errors: a
//                           block that inserts itself, nesting deeper than 16, more than
//                           100,000 copies, more than 20,000,000 triangles or 60,000,000
//                           vertices made by INSERTs in all (checked before the copies are
//                           made), more than 10,000,000 entities read in blocks, a copy
//                           outside the finite range. A block's base point is read only
//                           where it is inserted.
// Everything else (TEXT, ATTRIB, LINE, ARC, open or flat polylines, CIRCLE without thickness,
// SOLID, 3DSOLID, ...) is counted by type in one warning, inside blocks too. A file with no supported
// entity (on the chosen layer) is an error that says what it held.
// Holes: closed outlines (LWPOLYLINE, POLYLINE, CIRCLE) of one layer with the same
// extrusion direction, elevation and thickness are nested even-odd: one inside an outer one
// is a hole through it, one inside a hole is an island (a solid again). The outlines must
// not cross or touch (CheckSurface reports it if they do); each cap is triangulated with
// its holes bridged in. Outlines with another thickness or elevation are separate bodies.
Result<DxfRead> ReadDxf(std::string_view bytes, const DxfOptions& options, std::string_view source = "DXF");
Result<DxfRead> ReadDxf(std::istream& in, const DxfOptions& options, std::string_view source = "DXF");
Result<DxfRead> ReadDxfFile(const std::string& path, const DxfOptions& options);

}  // namespace hexmesh::io
