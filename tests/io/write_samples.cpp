// Writes hand-made sample meshes in every format for check_samples.py:
//   hexmesh_io_write_samples OUT_DIR [--large N]
// For each sample NAME: NAME_ascii.msh, NAME_binary.msh, NAME.vtu, NAME.inp and
// NAME.expect.json (counts, names and tags the readers must find).
// --large N adds an N x N x N grid ("large"), for timing verify_mesh.py.
#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "core/hex_numbering.h"
#include "io/mesh_writers.h"
#include "tests/io/grid_mesh.h"

namespace {

using hexmesh::HexMesh;

// Verdict's hex scaled Jacobian, written here for the samples (the core has its own).
std::vector<double> ScaledJacobians(const HexMesh& mesh) {
  std::vector<double> sj(mesh.hex_count());
  for (std::size_t h = 0; h < mesh.hex_count(); ++h) {
    double worst = 1.0;
    for (int c = 0; c < 8; ++c) {
      Eigen::Matrix3d m;
      const Eigen::Vector3d p = mesh.node(mesh.hexes[8 * h + c]);
      for (int k = 0; k < 3; ++k) {
        m.col(k) = (mesh.node(mesh.hexes[8 * h + hexmesh::hex::kCornerFrame[c][k]]) - p).normalized();
      }
      worst = std::min(worst, m.determinant());
    }
    sj[h] = worst;
  }
  return sj;
}

// Moves nodes strictly inside the box by a small deterministic amount.
void Distort(HexMesh& mesh, double amount) {
  Eigen::Vector3d lo = mesh.node(0), hi = mesh.node(0);
  for (std::size_t i = 0; i < mesh.node_count(); ++i) {
    lo = lo.cwiseMin(mesh.node(i));
    hi = hi.cwiseMax(mesh.node(i));
  }
  for (std::size_t i = 0; i < mesh.node_count(); ++i) {
    bool inner = true;
    for (int a = 0; a < 3; ++a) inner = inner && mesh.xyz[3 * i + a] != lo[a] && mesh.xyz[3 * i + a] != hi[a];
    if (!inner) continue;
    for (int a = 0; a < 3; ++a) mesh.xyz[3 * i + a] += amount * std::sin(1.7 * i + 2.3 * a);
  }
}

std::string JsonString(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

bool WriteExpect(const std::string& path, const HexMesh& mesh, bool distorted) {
  std::map<int, std::size_t> hexes, quads;
  for (int m : mesh.hex_material) ++hexes[m];
  for (int t : mesh.quad_tag) ++quads[t];
  std::ofstream out(path);
  out << "{\"nodes\": " << mesh.node_count() << ", \"hexes\": " << mesh.hex_count()
      << ", \"quads\": " << mesh.quad_count() << ", \"distorted\": " << (distorted ? "true" : "false")
      << ",\n \"materials\": [";
  for (std::size_t r = 0; r < mesh.regions.size(); ++r) {
    const auto& reg = mesh.regions[r];
    out << (r ? ", " : "") << "{\"material\": " << reg.material << ", \"name\": " << JsonString(reg.name)
        << ", \"hexes\": " << hexes[reg.material] << "}";
  }
  out << "],\n \"tags\": [";
  for (std::size_t t = 0; t < mesh.boundary_tags.size(); ++t) {
    const auto& tag = mesh.boundary_tags[t];
    out << (t ? ", " : "") << "{\"id\": " << tag.id << ", \"name\": " << JsonString(tag.name)
        << ", \"side\": " << tag.side << ", \"quads\": " << quads[tag.id] << "}";
  }
  out << "]}\n";
  return static_cast<bool>(out);
}

bool WriteAll(const std::string& dir, const std::string& name, const HexMesh& mesh, bool distorted) {
  const std::vector<double> sj = ScaledJacobians(mesh);
  struct Out {
    std::string file;
    hexmesh::io::MshEncoding encoding;
  };
  const std::vector<Out> outs = {{name + "_ascii.msh", hexmesh::io::MshEncoding::kAscii},
                                 {name + "_binary.msh", hexmesh::io::MshEncoding::kBinary},
                                 {name + ".vtu", hexmesh::io::MshEncoding::kAscii},
                                 {name + ".inp", hexmesh::io::MshEncoding::kAscii}};
  for (const Out& o : outs) {
    hexmesh::io::WriteOptions options;
    options.msh = o.encoding;
    hexmesh::Status s = hexmesh::io::WriteMeshFile(dir + "/" + o.file, mesh, sj, options);
    if (!s.ok()) {
      std::cerr << o.file << ": " << s.error().message << "\n";
      return false;
    }
  }
  return WriteExpect(dir + "/" + name + ".expect.json", mesh, distorted);
}

std::vector<double> Range(int n, double step) {
  std::vector<double> v;
  for (int i = 0; i <= n; ++i) v.push_back(i * step);
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: hexmesh_io_write_samples OUT_DIR [--large N]\n";
    return 2;
  }
  const std::string dir = argv[1];
  int large = 0;
  for (int i = 2; i + 1 < argc; ++i) {
    if (std::string(argv[i]) == "--large") large = std::stoi(argv[i + 1]);
  }
  bool ok = WriteAll(dir, "two_hex", hexmesh::testing::MakeTwoHexMesh(), false);

  // Three materials (one name with a space), uneven spacing, a thin layer.
  HexMesh grid = hexmesh::testing::MakeGridMesh(
      {0, 0.5, 1.25, 2, 3.5, 4}, {-1, 0, 0.01, 2}, {10, 10.1, 11, 12},
      [](int i, int j, int k) { return i < 2 ? 1 : (j + k) % 2 == 0 ? 3 : 7; },
      {{1, "iron"}, {3, "copper coil"}, {7, "air"}});
  ok = ok && WriteAll(dir, "grid", grid, false);

  HexMesh distorted = hexmesh::testing::MakeGridMesh(
      Range(6, 1.0), Range(5, 1.0), Range(4, 1.0),
      [](int i, int j, int) { return i + j < 5 ? 2 : 5; }, {{2, "inner"}, {5, "outer"}});
  Distort(distorted, 0.12);
  ok = ok && WriteAll(dir, "distorted", distorted, true);

  if (large > 0) {
    HexMesh big = hexmesh::testing::MakeGridMesh(
        Range(large, 1.0 / large), Range(large, 1.0 / large), Range(large, 1.0 / large),
        [large](int i, int, int k) { return i < large / 2 ? 1 : k < large / 3 ? 2 : 3; },
        {{1, "a"}, {2, "b"}, {3, "c"}});
    ok = ok && WriteAll(dir, "large", big, false);
  }
  return ok ? 0 : 1;
}
