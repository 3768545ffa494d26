#include "graspose/io/ply.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "graspose/io/atomic_file.h"
#include "support/common/temp_dir.h"

namespace graspose::io {
namespace {

using ::testing::HasSubstr;

// Float32 on disk keeps ~7 significant digits: 1e-6 relative of a 0.1 m model is 1e-7 m.
constexpr double kFloatRoundTripTolerance = 1e-6;

// A unit square in mm as ASCII, one quad face, with an extra element a reader must skip.
constexpr char kAsciiSquare[] = R"(ply
format ascii 1.0
comment made by hand, like many exporters do
element vertex 4
property float x
property float y
property float z
property uchar red
property uchar green
property uchar blue
element face 1
property list uchar int vertex_indices
element edge 1
property int vertex1
property int vertex2
end_header
0 0 0 255 0 0
1000 0 0 0 255 0
1000 1000 0 0 0 255
0 1000 0 10 20 30
4 0 1 2 3
0 1
)";

TEST(Ply, ReadsAsciiWithScaleColoursAndQuadFan) {
  testing::TempDir dir;
  WriteFileAtomically(dir / "square.ply", kAsciiSquare);
  const Mesh mesh = ReadPlyMesh(dir / "square.ply", 0.001);
  ASSERT_EQ(mesh.vertices.cols(), 4);
  EXPECT_NEAR(mesh.vertices(0, 1), 1.0, 1e-12);
  EXPECT_NEAR(mesh.vertices(1, 2), 1.0, 1e-12);
  ASSERT_EQ(mesh.colors.cols(), 4);
  EXPECT_EQ(mesh.colors(2, 3), 30);
  ASSERT_EQ(mesh.triangles.cols(), 2);
  EXPECT_EQ(mesh.triangles.col(0), Eigen::Vector3i(0, 1, 2));
  EXPECT_EQ(mesh.triangles.col(1), Eigen::Vector3i(0, 2, 3));
  EXPECT_EQ(mesh.normals.cols(), 0);
}

TEST(Ply, BinaryRoundTrip) {
  testing::TempDir dir;
  Mesh mesh;
  mesh.vertices.resize(3, 3);
  mesh.vertices << 0.01, 0.02, -0.03, 0.1, 0.0, 0.05, 0.123456, -0.5, 0.25;
  mesh.normals = Eigen::Matrix3Xd::Identity(3, 3);
  mesh.triangles.resize(3, 1);
  mesh.triangles << 0, 1, 2;
  WritePlyMesh(dir / "m.ply", mesh, 0.001);
  const Mesh back = ReadPlyMesh(dir / "m.ply", 0.001);
  EXPECT_TRUE(back.vertices.isApprox(mesh.vertices, kFloatRoundTripTolerance));
  EXPECT_TRUE(back.normals.isApprox(mesh.normals));
  EXPECT_EQ(back.triangles, mesh.triangles);
}

TEST(Ply, RejectsNonPlyNamingTheFile) {
  testing::TempDir dir;
  WriteFileAtomically(dir / "bad.ply", "solid stl\n");
  try {
    ReadPlyMesh(dir / "bad.ply");
    FAIL();
  } catch (const std::runtime_error& error) {
    EXPECT_THAT(error.what(), HasSubstr("bad.ply"));
    EXPECT_THAT(error.what(), HasSubstr("not a PLY file"));
  }
}

TEST(Ply, RejectsTruncatedBinary) {
  testing::TempDir dir;
  Mesh mesh;
  mesh.vertices = Eigen::Matrix3Xd::Random(3, 10);
  WritePlyMesh(dir / "m.ply", mesh);
  std::string data = ReadFileToString(dir / "m.ply");
  data.resize(data.size() - 20);
  WriteFileAtomically(dir / "m.ply", data);
  EXPECT_THROW(
      {
        try {
          ReadPlyMesh(dir / "m.ply");
        } catch (const std::runtime_error& error) {
          EXPECT_THAT(error.what(), HasSubstr("truncated"));
          throw;
        }
      },
      std::runtime_error);
}

TEST(Ply, RejectsFaceIndexOutOfRange) {
  testing::TempDir dir;
  std::string text = kAsciiSquare;
  text.replace(text.find("4 0 1 2 3"), 9, "4 0 1 2 9");
  WriteFileAtomically(dir / "square.ply", text);
  try {
    ReadPlyMesh(dir / "square.ply");
    FAIL();
  } catch (const std::runtime_error& error) {
    EXPECT_THAT(error.what(), HasSubstr("face index"));
  }
}

}  // namespace
}  // namespace graspose::io
