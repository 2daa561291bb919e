// WriteMeshFile: the format by extension, written to a temporary beside the target and
// renamed onto it, so a reader never sees a half-written mesh.
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>

#include "io/mesh_writers.h"

namespace hexmesh::io {

namespace {

enum class Format { kUnknown, kMsh, kVtu, kInp };

Format FormatOf(const std::string& path) {
  const std::size_t dot = path.find_last_of('.');
  const std::size_t slash = path.find_last_of('/');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) {
    return Format::kUnknown;
  }
  std::string ext = path.substr(dot + 1);
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == "msh") return Format::kMsh;
  if (ext == "vtu") return Format::kVtu;
  if (ext == "inp") return Format::kInp;
  return Format::kUnknown;
}

Error CannotWrite(const std::string& path, int err) {
  return Internal("cannot write '" + path + "': " +
                  (err != 0 ? std::strerror(err) : "I/O error"));
}

}  // namespace

bool IsSupportedMeshPath(const std::string& path) { return FormatOf(path) != Format::kUnknown; }

Status WriteMeshFile(const std::string& path, const HexMesh& mesh,
                     const std::vector<double>& scaled_jacobian, const WriteOptions& options) {
  const Format format = FormatOf(path);
  if (format == Format::kUnknown) {
    return InvalidArgument("output '" + path +
                           "': unknown mesh file extension (expected .msh, .vtu or .inp)");
  }
  if (format == Format::kVtu && scaled_jacobian.size() != mesh.hex_count()) {
    return InvalidArgument("vtu: scaled_jacobian has " + std::to_string(scaled_jacobian.size()) +
                           " values for " + std::to_string(mesh.hex_count()) + " hexes");
  }

  const std::string temp = path + ".tmp." + std::to_string(static_cast<long>(::getpid()));
  errno = 0;
  std::ofstream file(temp, std::ios::binary | std::ios::trunc);
  if (!file) return CannotWrite(path, errno);

  Status written;
  switch (format) {
    case Format::kMsh:
      written = WriteMsh(file, mesh, options.msh);
      break;
    case Format::kVtu:
      written = WriteVtu(file, mesh, scaled_jacobian);
      break;
    case Format::kInp:
      written = WriteAbaqusInp(file, mesh);
      break;
    case Format::kUnknown:
      break;
  }
  int err = errno;
  const bool stream_failed = !file;
  if (!stream_failed) {
    errno = 0;
    file.close();
    err = errno;
  }
  if (stream_failed || file.fail()) {
    std::remove(temp.c_str());
    return CannotWrite(path, err);
  }
  if (!written) {
    std::remove(temp.c_str());
    return written.error();
  }
  if (std::rename(temp.c_str(), path.c_str()) != 0) {
    err = errno;
    std::remove(temp.c_str());
    return CannotWrite(path, err);
  }
  return {};
}

}  // namespace hexmesh::io
