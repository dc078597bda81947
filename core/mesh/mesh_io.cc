#include "core/mesh/mesh_io.h"

#include <OpenMesh/Core/IO/IOManager.hh>
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/IO/importer/BaseImporter.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/util/error.h"

namespace glint {
namespace {

using OpenMesh::EdgeHandle;
using OpenMesh::FaceHandle;
using OpenMesh::HalfedgeHandle;
using OpenMesh::VertexHandle;
using OpenMesh::Vec2f;
using OpenMesh::Vec3d;
using OpenMesh::Vec3f;
using OpenMesh::Vec3uc;
using OpenMesh::Vec4f;
using OpenMesh::Vec4uc;

// An OpenMesh importer that keeps the file's vertex order and every face, even the
// non-manifold ones OpenMesh's own mesh kernels would drop (a reflectance fit needs
// each face for visibility, not a manifold connectivity).
class SoupImporter : public OpenMesh::IO::BaseImporter {
 public:
  explicit SoupImporter(Mesh* mesh, int* polygons) : mesh_(mesh), polygons_(polygons) {}

  VertexHandle add_vertex(const Vec3f& p) override {
    mesh_->positions.emplace_back(p[0], p[1], p[2]);
    return VertexHandle(static_cast<int>(mesh_->positions.size()) - 1);
  }
  VertexHandle add_vertex() override { return add_vertex(Vec3f(0, 0, 0)); }
  HalfedgeHandle add_edge(VertexHandle, VertexHandle) override { return HalfedgeHandle(); }
  FaceHandle add_face(const VHandles& idx) override {
    if (idx.size() < 3) return FaceHandle();
    if (idx.size() > 3) ++*polygons_;
    for (std::size_t k = 1; k + 1 < idx.size(); ++k) {
      mesh_->faces.emplace_back(idx[0].idx(), idx[k].idx(), idx[k + 1].idx());
    }
    return FaceHandle(static_cast<int>(mesh_->faces.size()) - 1);
  }
  FaceHandle add_face(HalfedgeHandle) override { return FaceHandle(); }
  void add_face_texcoords(FaceHandle, VertexHandle, const std::vector<Vec2f>&) override {}
  void add_face_texcoords(FaceHandle, VertexHandle, const std::vector<Vec3f>&) override {}
  void set_face_texindex(FaceHandle, int) override {}
  void set_point(VertexHandle vh, const Vec3f& p) override {
    if (InRange(vh)) mesh_->positions[vh.idx()] = Eigen::Vector3f(p[0], p[1], p[2]);
  }
  void set_halfedge(VertexHandle, HalfedgeHandle) override {}
  void set_normal(VertexHandle vh, const Vec3f& n) override {
    if (!InRange(vh)) return;
    normals_.resize(mesh_->positions.size(), Eigen::Vector3f::Zero());
    normals_[vh.idx()] = Eigen::Vector3f(n[0], n[1], n[2]);
    ++normals_set_;
  }
  void set_normal(VertexHandle vh, const Vec3d& n) override { set_normal(vh, Vec3f(n)); }
  void set_color(VertexHandle, const Vec3uc&) override {}
  void set_color(VertexHandle, const Vec4uc&) override {}
  void set_color(VertexHandle, const Vec3f&) override {}
  void set_color(VertexHandle, const Vec4f&) override {}
  void set_texcoord(VertexHandle, const Vec2f&) override {}
  void set_status(VertexHandle, const OpenMesh::Attributes::StatusInfo&) override {}
  void set_next(HalfedgeHandle, HalfedgeHandle) override {}
  void set_face(HalfedgeHandle, FaceHandle) override {}
  void request_face_texcoords2D() override {}
  void set_texcoord(HalfedgeHandle, const Vec2f&) override {}
  void set_texcoord(VertexHandle, const Vec3f&) override {}
  void set_texcoord(HalfedgeHandle, const Vec3f&) override {}
  void set_status(HalfedgeHandle, const OpenMesh::Attributes::StatusInfo&) override {}
  void set_color(EdgeHandle, const Vec3uc&) override {}
  void set_color(EdgeHandle, const Vec4uc&) override {}
  void set_color(EdgeHandle, const Vec3f&) override {}
  void set_color(EdgeHandle, const Vec4f&) override {}
  void set_status(EdgeHandle, const OpenMesh::Attributes::StatusInfo&) override {}
  void set_normal(FaceHandle, const Vec3f&) override {}
  void set_normal(FaceHandle, const Vec3d&) override {}
  void set_color(FaceHandle, const Vec3uc&) override {}
  void set_color(FaceHandle, const Vec4uc&) override {}
  void set_color(FaceHandle, const Vec3f&) override {}
  void set_color(FaceHandle, const Vec4f&) override {}
  void set_status(FaceHandle, const OpenMesh::Attributes::StatusInfo&) override {}
  void add_texture_information(int, std::string) override {}
  bool is_triangle_mesh() const override { return false; }
  size_t n_vertices() const override { return mesh_->positions.size(); }
  size_t n_faces() const override { return mesh_->faces.size(); }
  size_t n_edges() const override { return 0; }

  // Per-vertex normals when the file gave one for every vertex.
  bool TakeNormals() {
    if (normals_set_ == 0 || normals_.size() != mesh_->positions.size()) return false;
    mesh_->normals = std::move(normals_);
    return true;
  }

 private:
  bool InRange(VertexHandle vh) const {
    return vh.idx() >= 0 && vh.idx() < static_cast<int>(mesh_->positions.size());
  }
  Mesh* mesh_;
  int* polygons_;
  std::vector<Eigen::Vector3f> normals_;
  std::size_t normals_set_ = 0;
};

// --- PLY `tristrips` -------------------------------------------------------
// OpenMesh reads the vertices of such a file but ignores the strips element, so
// this small reader walks the body to it and decodes the strips (-1 restarts).

struct PlyProperty {
  std::string type;        // scalar type, or the list's item type
  std::string count_type;  // non-empty for a list
  std::string name;
};
struct PlyElement {
  std::string name;
  long long count = 0;
  std::vector<PlyProperty> props;
};

int TypeSize(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" || t == "float32")
    return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

double ReadBinaryValue(std::istream& in, const std::string& t, bool swap) {
  unsigned char buf[8];
  const int n = TypeSize(t);
  in.read(reinterpret_cast<char*>(buf), n);
  if (swap) std::reverse(buf, buf + n);
  if (t == "char" || t == "int8") return static_cast<int8_t>(buf[0]);
  if (t == "uchar" || t == "uint8") return buf[0];
  if (t == "short" || t == "int16") { int16_t v; std::memcpy(&v, buf, 2); return v; }
  if (t == "ushort" || t == "uint16") { uint16_t v; std::memcpy(&v, buf, 2); return v; }
  if (t == "int" || t == "int32") { int32_t v; std::memcpy(&v, buf, 4); return v; }
  if (t == "uint" || t == "uint32") { uint32_t v; std::memcpy(&v, buf, 4); return v; }
  if (t == "float" || t == "float32") { float v; std::memcpy(&v, buf, 4); return v; }
  double v;
  std::memcpy(&v, buf, 8);
  return v;
}

// Appends the triangles of the file's tristrips element to mesh->faces. Returns
// false when the file has no such element.
bool ReadPlyTristrips(const std::string& path, Mesh* mesh) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  if (!std::getline(in, line) || line.rfind("ply", 0) != 0) return false;
  std::string format;
  std::vector<PlyElement> elements;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ls(line);
    std::string word;
    ls >> word;
    if (word == "format") {
      ls >> format;
    } else if (word == "element") {
      PlyElement e;
      ls >> e.name >> e.count;
      elements.push_back(e);
    } else if (word == "property" && !elements.empty()) {
      PlyProperty p;
      std::string t;
      ls >> t;
      if (t == "list") {
        ls >> p.count_type >> p.type >> p.name;
      } else {
        p.type = t;
        ls >> p.name;
      }
      elements.back().props.push_back(p);
    } else if (word == "end_header") {
      break;
    }
  }
  bool has_strips = false;
  for (const auto& e : elements) has_strips |= (e.name == "tristrips");
  if (!has_strips) return false;
  const bool ascii = format == "ascii";
  const bool big_endian = format == "binary_big_endian";
  const bool swap = big_endian;  // this code runs on little-endian hosts only
  const int nv = mesh->NumVertices();
  for (const auto& e : elements) {
    const bool strips = e.name == "tristrips";
    for (long long i = 0; i < e.count; ++i) {
      for (const auto& p : e.props) {
        if (p.count_type.empty()) {
          if (ascii) {
            double v;
            in >> v;
          } else {
            in.ignore(TypeSize(p.type));
          }
          continue;
        }
        double count_d = 0;
        if (ascii) in >> count_d; else count_d = ReadBinaryValue(in, p.count_type, swap);
        if (!in) GLINT_THROW_INPUT(path << ": truncated PLY body in element " << e.name);
        const long long count = static_cast<long long>(count_d);
        if (count < 0) GLINT_THROW_INPUT(path << ": negative list length in element " << e.name);
        std::vector<int> idx;
        if (strips && p.name == "vertex_indices") idx.reserve(count);
        for (long long k = 0; k < count; ++k) {
          double v;
          if (ascii) in >> v; else v = ReadBinaryValue(in, p.type, swap);
          if (strips && p.name == "vertex_indices") idx.push_back(static_cast<int>(v));
        }
        if (!in) GLINT_THROW_INPUT(path << ": truncated PLY body in element " << e.name);
        if (!(strips && p.name == "vertex_indices")) continue;
        // Decode: -1 restarts a strip; odd triangles flip to keep the winding.
        int a = -1, b = -1, parity = 0;
        for (int v : idx) {
          if (v < 0) {
            a = b = -1;
            parity = 0;
            continue;
          }
          if (a < 0) { a = v; continue; }
          if (b < 0) { b = v; continue; }
          const int c = v;
          if (a != b && b != c && a != c) {
            if (parity == 0) mesh->faces.emplace_back(a, b, c);
            else mesh->faces.emplace_back(b, a, c);
          }
          (void)nv;
          a = b;
          b = c;
          parity ^= 1;
        }
      }
    }
  }
  return true;
}

}  // namespace

Mesh ReadMesh(const std::string& path, MeshReport* report) {
  MeshReport local;
  MeshReport& r = report ? *report : local;
  r = MeshReport();
  if (!std::filesystem::exists(path)) GLINT_THROW_INPUT(path << ": mesh file does not exist");
  std::string ext = std::filesystem::path(path).extension().string();
  for (auto& c : ext) c = static_cast<char>(std::tolower(c));
  if (ext != ".ply" && ext != ".obj" && ext != ".off" && ext != ".stl")
    GLINT_THROW_INPUT(path << ": unsupported mesh format '" << ext << "' (use PLY or OBJ)");
  Mesh mesh;
  int polygons = 0;
  SoupImporter importer(&mesh, &polygons);
  OpenMesh::IO::Options opt = OpenMesh::IO::Options::VertexNormal;
  if (!OpenMesh::IO::IOManager().read(path, importer, opt))
    GLINT_THROW_INPUT(path << ": OpenMesh could not read the mesh (corrupt or unsupported file)");
  if (mesh.positions.empty()) GLINT_THROW_INPUT(path << ": mesh has no vertices");
  const bool has_normals = opt.check(OpenMesh::IO::Options::VertexNormal) && importer.TakeNormals();
  if (!has_normals) mesh.normals.clear();
  if (ext == ".ply" && mesh.faces.empty()) ReadPlyTristrips(path, &mesh);
  r.non_triangle_faces = polygons;
  CleanMesh(&mesh, &r);
  return mesh;
}

namespace {
using OmMesh = OpenMesh::TriMesh_ArrayKernelT<>;
}

int WritePly(const std::string& path, const Mesh& mesh, const PlyVertexProperties& props,
             bool binary) {
  OmMesh om;
  om.request_vertex_normals();
  const bool colors = !props.colors.empty();
  if (colors) om.request_vertex_colors();
  for (int i = 0; i < mesh.NumVertices(); ++i) {
    const auto& p = mesh.positions[i];
    auto vh = om.add_vertex(OmMesh::Point(p.x(), p.y(), p.z()));
    if (i < static_cast<int>(mesh.normals.size())) {
      const auto& n = mesh.normals[i];
      om.set_normal(vh, OmMesh::Normal(n.x(), n.y(), n.z()));
    }
    if (colors) {
      const auto& c = props.colors[i];
      om.set_color(vh, OmMesh::Color(c[0], c[1], c[2]));
    }
  }
  int dropped = 0;
  for (const auto& f : mesh.faces) {
    auto fh = om.add_face(om.vertex_handle(f[0]), om.vertex_handle(f[1]), om.vertex_handle(f[2]));
    if (!fh.is_valid()) ++dropped;
  }
  std::vector<OpenMesh::VPropHandleT<float>> fh(props.floats.size());
  for (std::size_t k = 0; k < props.floats.size(); ++k) {
    assert(static_cast<int>(props.floats[k].second.size()) == mesh.NumVertices());
    om.add_property(fh[k], props.floats[k].first);
    om.property(fh[k]).set_persistent(true);
    for (int i = 0; i < mesh.NumVertices(); ++i)
      om.property(fh[k], om.vertex_handle(i)) = props.floats[k].second[i];
  }
  std::vector<OpenMesh::VPropHandleT<unsigned char>> uh(props.uchars.size());
  for (std::size_t k = 0; k < props.uchars.size(); ++k) {
    assert(static_cast<int>(props.uchars[k].second.size()) == mesh.NumVertices());
    om.add_property(uh[k], props.uchars[k].first);
    om.property(uh[k]).set_persistent(true);
    for (int i = 0; i < mesh.NumVertices(); ++i)
      om.property(uh[k], om.vertex_handle(i)) = props.uchars[k].second[i];
  }
  OpenMesh::IO::Options opt = OpenMesh::IO::Options::VertexNormal | OpenMesh::IO::Options::Custom;
  if (binary) opt += OpenMesh::IO::Options::Binary;
  if (colors) opt += OpenMesh::IO::Options::VertexColor;
  const std::string tmp = path + ".tmp.ply";
  if (!OpenMesh::IO::write_mesh(om, tmp, opt))
    GLINT_THROW_INPUT(path << ": could not write PLY (directory missing or not writable?)");
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) GLINT_THROW_INPUT(path << ": could not move the written PLY into place: " << ec.message());
  return dropped;
}

PlyContents ReadPlyProperties(const std::string& path, const std::vector<std::string>& float_names,
                              const std::vector<std::string>& uchar_names) {
  if (!std::filesystem::exists(path)) GLINT_THROW_INPUT(path << ": PLY file does not exist");
  OmMesh om;
  om.request_vertex_normals();
  OpenMesh::IO::Options opt = OpenMesh::IO::Options::Custom | OpenMesh::IO::Options::VertexNormal;
  if (!OpenMesh::IO::read_mesh(om, path, opt)) GLINT_THROW_INPUT(path << ": could not read PLY");
  PlyContents out;
  for (auto vh : om.vertices()) {
    const auto p = om.point(vh);
    out.mesh.positions.emplace_back(p[0], p[1], p[2]);
    const auto n = om.normal(vh);
    out.mesh.normals.emplace_back(n[0], n[1], n[2]);
  }
  for (auto fh : om.faces()) {
    Eigen::Vector3i f;
    int k = 0;
    for (auto vh : om.fv_range(fh)) f[k++] = vh.idx();
    out.mesh.faces.push_back(f);
  }
  out.mesh.valid.assign(out.mesh.positions.size(), 1);
  for (const auto& name : float_names) {
    OpenMesh::VPropHandleT<float> h;
    if (!om.get_property_handle(h, name)) continue;
    auto& v = out.floats[name];
    for (auto vh : om.vertices()) v.push_back(om.property(h, vh));
  }
  for (const auto& name : uchar_names) {
    OpenMesh::VPropHandleT<unsigned char> h;
    if (!om.get_property_handle(h, name)) continue;
    auto& v = out.uchars[name];
    for (auto vh : om.vertices()) v.push_back(om.property(h, vh));
  }
  return out;
}

}  // namespace glint
