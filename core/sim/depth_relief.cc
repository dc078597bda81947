#include "core/sim/depth_relief.h"

#include <zlib.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <regex>
#include <sstream>

#include "core/util/error.h"

namespace glint {
namespace {

uint32_t Le32(const std::string& s, std::size_t at) {
  return static_cast<uint32_t>(static_cast<uint8_t>(s[at])) | static_cast<uint32_t>(static_cast<uint8_t>(s[at + 1])) << 8 |
         static_cast<uint32_t>(static_cast<uint8_t>(s[at + 2])) << 16 |
         static_cast<uint32_t>(static_cast<uint8_t>(s[at + 3])) << 24;
}
uint16_t Le16(const std::string& s, std::size_t at) {
  return static_cast<uint16_t>(static_cast<uint8_t>(s[at]) | static_cast<uint8_t>(s[at + 1]) << 8);
}

std::string ReadAll(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  GLINT_CHECK_INPUT(f, path << ": cannot open");
  std::ostringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// The member `name` of a zip archive, inflated. Reads the central directory, so
// archives written with data descriptors work too.
std::string ZipMember(const std::string& zip, const std::string& name, const std::string& path) {
  GLINT_CHECK_INPUT(zip.size() >= 22, path << ": not a zip archive (too short)");
  std::size_t eocd = std::string::npos;
  for (std::size_t i = zip.size() - 22 + 1; i-- > 0 && zip.size() - i <= 22 + 65535;) {
    if (Le32(zip, i) == 0x06054b50u) {
      eocd = i;
      break;
    }
  }
  GLINT_CHECK_INPUT(eocd != std::string::npos, path << ": not a zip archive (no end of central directory)");
  const uint16_t entries = Le16(zip, eocd + 10);
  std::size_t at = Le32(zip, eocd + 16);
  for (int e = 0; e < entries; ++e) {
    GLINT_CHECK_INPUT(at + 46 <= zip.size() && Le32(zip, at) == 0x02014b50u, path << ": corrupt zip central directory");
    const uint16_t method = Le16(zip, at + 10);
    const uint32_t comp_size = Le32(zip, at + 20), raw_size = Le32(zip, at + 24);
    const uint16_t name_len = Le16(zip, at + 28), extra_len = Le16(zip, at + 30), comment_len = Le16(zip, at + 32);
    const uint32_t local = Le32(zip, at + 42);
    GLINT_CHECK_INPUT(at + 46 + name_len <= zip.size(), path << ": corrupt zip central directory");
    const std::string member = zip.substr(at + 46, name_len);
    at += 46 + name_len + extra_len + comment_len;
    if (member != name) continue;
    GLINT_CHECK_INPUT(comp_size != 0xFFFFFFFFu && raw_size != 0xFFFFFFFFu, path << ": zip64 members are not supported");
    GLINT_CHECK_INPUT(raw_size <= (1u << 30), path << ": member " << name << " larger than 1 GiB");
    GLINT_CHECK_INPUT(local + 30 <= zip.size() && Le32(zip, local) == 0x04034b50u, path << ": corrupt zip local header");
    const std::size_t data = local + 30 + Le16(zip, local + 26) + Le16(zip, local + 28);
    GLINT_CHECK_INPUT(data + comp_size <= zip.size(), path << ": member " << name << " truncated");
    if (method == 0) {
      GLINT_CHECK_INPUT(comp_size == raw_size, path << ": stored member " << name << " has inconsistent sizes");
      return zip.substr(data, comp_size);
    }
    GLINT_CHECK_INPUT(method == 8, path << ": member " << name << " uses zip method " << method << " (only stored and deflate)");
    std::string out(raw_size, '\0');
    z_stream zs{};
    GLINT_CHECK_INPUT(inflateInit2(&zs, -MAX_WBITS) == Z_OK, path << ": zlib init failed");
    zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(zip.data() + data));
    zs.avail_in = comp_size;
    zs.next_out = reinterpret_cast<Bytef*>(out.data());
    zs.avail_out = raw_size;
    const int rc = inflate(&zs, Z_FINISH);
    const uLong produced = zs.total_out;
    inflateEnd(&zs);
    GLINT_CHECK_INPUT(rc == Z_STREAM_END && produced == raw_size, path << ": member " << name << " does not inflate (corrupt)");
    return out;
  }
  GLINT_THROW_INPUT(path << ": no member " << name << " in the archive");
}

DepthMap ParseNpy(const std::string& npy, const std::string& what) {
  GLINT_CHECK_INPUT(npy.size() >= 10 && npy.compare(0, 6, "\x93NUMPY") == 0, what << ": not a .npy array");
  const int major = static_cast<uint8_t>(npy[6]);
  std::size_t header_len = 0, header_at = 0;
  if (major == 1) {
    header_len = Le16(npy, 8);
    header_at = 10;
  } else {
    GLINT_CHECK_INPUT(npy.size() >= 12, what << ": truncated .npy header");
    header_len = Le32(npy, 8);
    header_at = 12;
  }
  GLINT_CHECK_INPUT(header_at + header_len <= npy.size(), what << ": truncated .npy header");
  const std::string header = npy.substr(header_at, header_len);
  std::smatch m;
  GLINT_CHECK_INPUT(std::regex_search(header, m, std::regex("'descr':\\s*'([<>|=]?)([fi])(\\d)'")),
                    what << ": .npy header has no numeric 'descr': " << header);
  const char kind = m[2].str()[0];
  const int bytes = std::stoi(m[3].str());
  GLINT_CHECK_INPUT(m[1].str() != ">", what << ": big-endian arrays are not supported");
  GLINT_CHECK_INPUT(kind == 'f' && (bytes == 4 || bytes == 8), what << ": expected float32 or float64, got " << kind << bytes);
  const bool fortran = header.find("'fortran_order': True") != std::string::npos;
  GLINT_CHECK_INPUT(fortran || header.find("'fortran_order': False") != std::string::npos,
                    what << ": .npy header has no fortran_order: " << header);
  GLINT_CHECK_INPUT(std::regex_search(header, m, std::regex("'shape':\\s*\\(\\s*(\\d+)\\s*,\\s*(\\d+)\\s*,?\\s*\\)")),
                    what << ": expected a 2-D array, header: " << header);
  DepthMap d;
  const long long h = std::stoll(m[1].str()), w = std::stoll(m[2].str());
  GLINT_CHECK_INPUT(h > 0 && w > 0 && h * w <= 100'000'000, what << ": unusable shape " << h << " x " << w);
  d.height = static_cast<int>(h);
  d.width = static_cast<int>(w);
  const std::size_t n = static_cast<std::size_t>(h * w);
  const std::size_t data = header_at + header_len;
  GLINT_CHECK_INPUT(npy.size() - data >= n * bytes, what << ": array data truncated (" << (npy.size() - data) << " bytes for "
                                                         << n << " values)");
  d.depth.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    // Fortran order stores columns first: value k is (row k % h, column k / h).
    const std::size_t i = fortran ? (k % d.height) * d.width + k / d.height : k;
    const std::size_t at = data + bytes * k;
    if (bytes == 4) {
      float v;
      std::memcpy(&v, npy.data() + at, 4);
      d.depth[i] = v;
    } else {
      double v;
      std::memcpy(&v, npy.data() + at, 8);
      d.depth[i] = static_cast<float>(v);
    }
  }
  return d;
}

}  // namespace

void DepthReliefOptions::Check() const {
  GLINT_CHECK_INPUT(stride >= 1, "depth relief: stride must be >= 1");
  GLINT_CHECK_INPUT(max_depth_jump > 0 && std::isfinite(max_depth_jump), "depth relief: max_depth_jump must be > 0");
}

DepthMap ReadNpyDepth(const std::string& path, const std::string& key) {
  const std::string bytes = ReadAll(path);
  if (bytes.size() >= 4 && Le32(bytes, 0) == 0x04034b50u) return ParseNpy(ZipMember(bytes, key + ".npy", path), path + ":" + key);
  return ParseNpy(bytes, path);
}

Mesh MeshFromDepthMap(const DepthMap& depth, const Eigen::Matrix3d& K, const std::vector<uint8_t>& mask,
                      const DepthReliefOptions& options) {
  options.Check();
  GLINT_CHECK_INPUT(mask.empty() || mask.size() == depth.depth.size(), "depth relief: mask size differs from the depth map");
  GLINT_CHECK_INPUT(K.allFinite() && K(0, 0) > 0 && K(1, 1) > 0, "depth relief: intrinsics must have positive focal lengths");
  const int gw = (depth.width + options.stride - 1) / options.stride;
  const int gh = (depth.height + options.stride - 1) / options.stride;
  std::vector<int> index(static_cast<std::size_t>(gw) * gh, -1);
  Mesh mesh;
  for (int gy = 0; gy < gh; ++gy) {
    for (int gx = 0; gx < gw; ++gx) {
      const int u = gx * options.stride, v = gy * options.stride;
      const std::size_t k = static_cast<std::size_t>(v) * depth.width + u;
      const float z = depth.depth[k];
      if (!(std::isfinite(z) && z > 0) || (!mask.empty() && mask[k] == 0)) continue;
      index[static_cast<std::size_t>(gy) * gw + gx] = mesh.NumVertices();
      mesh.positions.emplace_back(static_cast<float>((u - K(0, 2)) / K(0, 0) * z),
                                  static_cast<float>((v - K(1, 2)) / K(1, 1) * z), z);
    }
  }
  auto zof = [&](int i) { return mesh.positions[i].z(); };
  auto near = [&](int a, int b) { return std::abs(zof(a) - zof(b)) <= options.max_depth_jump * std::min(zof(a), zof(b)); };
  for (int gy = 0; gy + 1 < gh; ++gy) {
    for (int gx = 0; gx + 1 < gw; ++gx) {
      const int a = index[static_cast<std::size_t>(gy) * gw + gx], b = index[static_cast<std::size_t>(gy) * gw + gx + 1];
      const int c = index[static_cast<std::size_t>(gy + 1) * gw + gx], d = index[static_cast<std::size_t>(gy + 1) * gw + gx + 1];
      // Counter-clockwise as seen from the camera (y down): a, c, b then b, c, d.
      if (a >= 0 && b >= 0 && c >= 0 && near(a, b) && near(a, c) && near(b, c)) mesh.faces.emplace_back(a, c, b);
      if (b >= 0 && c >= 0 && d >= 0 && near(b, d) && near(c, d) && near(b, c)) mesh.faces.emplace_back(b, c, d);
    }
  }
  GLINT_CHECK_INPUT(mesh.NumFaces() >= 3, "depth relief: fewer than 3 faces from the depth map (empty mask or no depth)");
  MeshReport report;
  CleanMesh(&mesh, &report);
  return mesh;
}

Mesh ReadDiligentRelief(const std::string& folder, const DepthReliefOptions& options) {
  const DepthMap depth = ReadNpyDepth(folder + "/depth_gt.npz", "depth_gt");
  std::ifstream kf(folder + "/K.txt");
  GLINT_CHECK_INPUT(kf, folder << "/K.txt: cannot open");
  Eigen::Matrix3d K;
  for (int i = 0; i < 9; ++i) {
    GLINT_CHECK_INPUT(kf >> K(i / 3, i % 3), folder << "/K.txt: expected 9 numbers");
  }
  std::vector<uint8_t> mask;
  const cv::Mat m = cv::imread(folder + "/mask.png", cv::IMREAD_GRAYSCALE);
  if (!m.empty()) {
    GLINT_CHECK_INPUT(m.cols == depth.width && m.rows == depth.height,
                      folder << "/mask.png: " << m.cols << "x" << m.rows << " differs from the depth map");
    mask.assign(m.datastart, m.dataend);
  }
  return MeshFromDepthMap(depth, K, mask, options);
}

}  // namespace glint
