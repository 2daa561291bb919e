// WriteMeshFile: format by extension, atomic write, and no file or temporary left behind
// on failure.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "io/mesh_writers.h"
#include "tests/io/grid_mesh.h"

namespace hexmesh::io {
namespace {

namespace fs = std::filesystem;

class MeshFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("hexmesh_io_test_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::vector<std::string> Listing() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir_)) names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
  }
  static std::string Slurp(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
  }

  fs::path dir_;
  HexMesh mesh_ = testing::MakeTwoHexMesh();
  std::vector<double> sj_ = {1.0, 1.0};
};

TEST(IsSupportedMeshPath, ByExtension) {
  EXPECT_TRUE(IsSupportedMeshPath("out.msh"));
  EXPECT_TRUE(IsSupportedMeshPath("dir/out.vtu"));
  EXPECT_TRUE(IsSupportedMeshPath("/a/b.c/out.inp"));
  EXPECT_TRUE(IsSupportedMeshPath("OUT.MSH"));
  EXPECT_FALSE(IsSupportedMeshPath("out.stl"));
  EXPECT_FALSE(IsSupportedMeshPath("out"));
  EXPECT_FALSE(IsSupportedMeshPath("out.msh.gz"));
  EXPECT_FALSE(IsSupportedMeshPath("dir.msh/out"));
  EXPECT_FALSE(IsSupportedMeshPath(""));
}

TEST_F(MeshFileTest, WritesEachFormatLikeTheStreamWriter) {
  struct Case {
    std::string name;
    MshEncoding encoding;
    std::string expected;
  };
  std::ostringstream ascii, binary, vtu, inp;
  ASSERT_TRUE(WriteMsh(ascii, mesh_, MshEncoding::kAscii).ok());
  ASSERT_TRUE(WriteMsh(binary, mesh_, MshEncoding::kBinary).ok());
  ASSERT_TRUE(WriteVtu(vtu, mesh_, sj_).ok());
  ASSERT_TRUE(WriteAbaqusInp(inp, mesh_).ok());
  const std::vector<Case> cases = {{"a.msh", MshEncoding::kAscii, ascii.str()},
                                   {"b.msh", MshEncoding::kBinary, binary.str()},
                                   {"c.vtu", MshEncoding::kBinary, vtu.str()},
                                   {"d.INP", MshEncoding::kAscii, inp.str()}};
  for (const Case& c : cases) {
    WriteOptions options;
    options.msh = c.encoding;
    Status s = WriteMeshFile((dir_ / c.name).string(), mesh_, sj_, options);
    ASSERT_TRUE(s.ok()) << c.name << ": " << s.error().message;
    EXPECT_EQ(Slurp(dir_ / c.name), c.expected) << c.name;
  }
  EXPECT_EQ(Listing(), (std::vector<std::string>{"a.msh", "b.msh", "c.vtu", "d.INP"}));
}

TEST_F(MeshFileTest, ReplacesAnExistingFile) {
  const fs::path path = dir_ / "m.inp";
  std::ofstream(path) << "old";
  ASSERT_TRUE(WriteMeshFile(path.string(), mesh_, sj_, {}).ok());
  EXPECT_EQ(Slurp(path).rfind("*HEADING\n", 0), 0u);
  EXPECT_EQ(Listing(), std::vector<std::string>{"m.inp"});
}

TEST_F(MeshFileTest, UnknownExtensionIsInvalidArgumentAndWritesNothing) {
  const std::string path = (dir_ / "mesh.stl").string();
  Status s = WriteMeshFile(path, mesh_, sj_, {});
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(s.error().message.find(path), std::string::npos) << s.error().message;
  EXPECT_NE(s.error().message.find(".msh, .vtu or .inp"), std::string::npos);
  EXPECT_TRUE(Listing().empty());
}

TEST_F(MeshFileTest, MissingDirectoryNamesThePathAndTheErrno) {
  const std::string path = (dir_ / "no" / "such" / "mesh.msh").string();
  Status s = WriteMeshFile(path, mesh_, sj_, {});
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message, "cannot write '" + path + "': " + std::strerror(ENOENT));
  EXPECT_TRUE(Listing().empty());
}

TEST_F(MeshFileTest, TargetIsADirectoryLeavesNoTemporary) {
  fs::create_directories(dir_ / "taken.vtu");
  const std::string path = (dir_ / "taken.vtu").string();
  Status s = WriteMeshFile(path, mesh_, sj_, {});
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message.rfind("cannot write '" + path + "': ", 0), 0u) << s.error().message;
  EXPECT_EQ(Listing(), std::vector<std::string>{"taken.vtu"});
  EXPECT_TRUE(fs::is_empty(dir_ / "taken.vtu"));
}

TEST_F(MeshFileTest, FullDiskIsReportedAndCleanedUp) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  // A temporary that is a symlink to /dev/full: every write fails with ENOSPC. The
  // symlink is the temporary itself, so it is removed on failure.
  const std::string path = (dir_ / "full.msh").string();
  const std::string temp = path + ".tmp." + std::to_string(::getpid());
  fs::create_symlink("/dev/full", temp);
  Status s = WriteMeshFile(path, mesh_, sj_, {});
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message, "cannot write '" + path + "': " + std::strerror(ENOSPC));
  EXPECT_TRUE(Listing().empty());
}

TEST_F(MeshFileTest, BrokenMeshLeavesNoFile) {
  HexMesh broken = mesh_;
  broken.hex_material[0] = 42;
  for (const char* name : {"x.msh", "x.vtu", "x.inp"}) {
    Status s = WriteMeshFile((dir_ / name).string(), broken, sj_, {});
    ASSERT_FALSE(s.ok()) << name;
    EXPECT_EQ(s.error().code, ErrorCode::kInternal);
  }
  EXPECT_TRUE(Listing().empty());
}

TEST_F(MeshFileTest, VtuWithWrongJacobianCountCreatesNothing) {
  Status s = WriteMeshFile((dir_ / "x.vtu").string(), mesh_, {}, {});
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(Listing().empty());
  // Other formats do not need the scaled Jacobians.
  EXPECT_TRUE(WriteMeshFile((dir_ / "x.msh").string(), mesh_, {}, {}).ok());
}

}  // namespace
}  // namespace hexmesh::io
