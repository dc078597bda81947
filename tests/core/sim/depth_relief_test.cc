#include "core/sim/depth_relief.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>

#include "core/util/error.h"
#include "tests/core/test_helpers.h"

namespace glint {
namespace {

std::string Npy(int h, int w, const std::vector<float>& v, const std::string& descr = "<f4") {
  std::string header = "{'descr': '" + descr + "', 'fortran_order': False, 'shape': (" + std::to_string(h) + ", " +
                       std::to_string(w) + "), }";
  while ((10 + header.size() + 1) % 64) header += ' ';
  header += '\n';
  std::string s = "\x93NUMPY";
  s += '\x01';
  s += '\x00';
  s += static_cast<char>(header.size() & 0xff);
  s += static_cast<char>(header.size() >> 8);
  s += header;
  s.append(reinterpret_cast<const char*>(v.data()), v.size() * 4);
  return s;
}

void Put16(std::string* s, uint16_t v) {
  s->push_back(static_cast<char>(v & 0xff));
  s->push_back(static_cast<char>(v >> 8));
}
void Put32(std::string* s, uint32_t v) {
  for (int k = 0; k < 4; ++k) s->push_back(static_cast<char>((v >> (8 * k)) & 0xff));
}

// A zip with one stored member (what numpy.savez writes).
std::string StoredZip(const std::string& name, const std::string& data) {
  std::string z;
  Put32(&z, 0x04034b50);
  Put16(&z, 20);
  Put16(&z, 0);
  Put16(&z, 0);  // stored
  Put32(&z, 0);
  Put32(&z, 0);  // crc (not checked)
  Put32(&z, data.size());
  Put32(&z, data.size());
  Put16(&z, name.size());
  Put16(&z, 0);
  z += name + data;
  const uint32_t cd = z.size();
  Put32(&z, 0x02014b50);
  Put16(&z, 20);
  Put16(&z, 20);
  Put16(&z, 0);
  Put16(&z, 0);
  Put32(&z, 0);
  Put32(&z, 0);
  Put32(&z, data.size());
  Put32(&z, data.size());
  Put16(&z, name.size());
  Put16(&z, 0);
  Put16(&z, 0);
  Put16(&z, 0);
  Put16(&z, 0);
  Put32(&z, 0);
  Put32(&z, 0);  // local header offset
  z += name;
  const uint32_t cd_size = z.size() - cd;
  Put32(&z, 0x06054b50);
  Put16(&z, 0);
  Put16(&z, 0);
  Put16(&z, 1);
  Put16(&z, 1);
  Put32(&z, cd_size);
  Put32(&z, cd);
  Put16(&z, 0);
  return z;
}

void Write(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

TEST(ReadNpyDepth, ReadsNpyAndStoredNpz) {
  testing::TempDir dir;
  const std::vector<float> v = {1, 2, 3, 4, 5, 6};
  Write(dir.File("a.npy"), Npy(2, 3, v));
  const DepthMap d = ReadNpyDepth(dir.File("a.npy"));
  EXPECT_EQ(d.width, 3);
  EXPECT_EQ(d.height, 2);
  EXPECT_EQ(d.At(2, 1), 6.0f);
  Write(dir.File("a.npz"), StoredZip("depth_gt.npy", Npy(2, 3, v)));
  EXPECT_EQ(ReadNpyDepth(dir.File("a.npz")).At(1, 0), 2.0f);
  try {
    ReadNpyDepth(dir.File("a.npz"), "other");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no member other.npy"), std::string::npos) << e.what();
  }
}

TEST(ReadNpyDepth, CorruptFilesAreClearErrors) {
  testing::TempDir dir;
  std::string npy = Npy(2, 3, {1, 2, 3, 4, 5, 6});
  Write(dir.File("short.npy"), npy.substr(0, npy.size() - 4));
  EXPECT_THROW(ReadNpyDepth(dir.File("short.npy")), InputError);
  Write(dir.File("int.npy"), Npy(2, 3, {1, 2, 3, 4, 5, 6}, "<i4"));
  EXPECT_THROW(ReadNpyDepth(dir.File("int.npy")), InputError);
  Write(dir.File("junk.npz"), std::string("PK\x03\x04 not really a zip"));
  EXPECT_THROW(ReadNpyDepth(dir.File("junk.npz")), InputError);
  EXPECT_THROW(ReadNpyDepth(dir.File("missing.npz")), InputError);
}

TEST(MeshFromDepthMap, APlaneBackProjectsThroughK) {
  DepthMap d;
  d.width = 9;
  d.height = 7;
  d.depth.assign(63, 10.0f);
  d.depth[0] = 0;  // undefined: left out
  Eigen::Matrix3d K;
  K << 100, 0, 4, 0, 100, 3, 0, 0, 1;
  DepthReliefOptions o;
  o.stride = 1;
  const Mesh m = MeshFromDepthMap(d, K, {}, o);
  EXPECT_EQ(m.NumVertices(), 62);
  EXPECT_EQ(m.NumFaces(), 2 * 8 * 6 - 1);
  // Vertex of pixel (4, 3) (the principal point) lies on the axis.
  bool found = false;
  for (const auto& p : m.positions) found |= p.isApprox(Eigen::Vector3f(0, 0, 10));
  EXPECT_TRUE(found);
  // Normals face the camera (-z).
  for (const auto& n : m.normals) EXPECT_NEAR(n.z(), -1.0f, 1e-5);
  d.depth.assign(63, 0.0f);
  EXPECT_THROW(MeshFromDepthMap(d, K, {}, o), InputError);
}

TEST(ReadDiligentRelief, RealDepthMapMakesAMesh) {
  GLINT_SHARED_FILE_OR_SKIP(npz, "normals/diligent/bear/depth_gt.npz");
  const DepthMap d = ReadNpyDepth(npz);
  EXPECT_EQ(d.width, 612);
  EXPECT_EQ(d.height, 512);
  const std::string folder = npz.substr(0, npz.rfind('/'));
  const Mesh m = ReadDiligentRelief(folder);
  EXPECT_GT(m.NumVertices(), 2000);  // stride 4 over the bear's mask
  EXPECT_GT(m.NumFaces(), 1.8 * m.NumVertices());
  int facing = 0;
  for (const auto& n : m.normals) facing += n.z() < 0;
  EXPECT_GT(facing, 0.9 * m.NumVertices());
}

}  // namespace
}  // namespace glint
