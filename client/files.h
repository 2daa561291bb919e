// File helpers of the CLI: whole-file reads and atomic writes (temporary + rename).
#pragma once

#include <string>
#include <string_view>

#include "core/result.h"

namespace hexmesh::cli {

// Reads a whole file; kInvalidArgument "cannot read '<path>': <errno text>" on failure.
Result<std::string> ReadWholeFile(const std::string& path);

// Writes `contents` to path + ".tmp.<pid>" and renames it onto `path`; on failure the
// temporary is removed, `path` is untouched, and the error (kInternal) reads
// "cannot write '<path>': <errno text>".
Status WriteFileAtomic(const std::string& path, std::string_view contents);

// Checks, before any work, that `path` could be created: its directory exists and is
// writable, and `path` is not a directory. Same error text as WriteFileAtomic.
Status CheckWritable(const std::string& path);

// `path` as seen from the directory of the file `base_file`: an absolute path as it is, a
// relative one joined to base_file's directory ("models/m.json" + "coil.stl" ->
// "models/coil.stl"; "m.json" + "coil.stl" -> "coil.stl").
std::string ResolveBeside(const std::string& base_file, const std::string& path);

// The lower-case extension of `path` including the dot (".msh"), or "" when none.
std::string Extension(const std::string& path);

}  // namespace hexmesh::cli
