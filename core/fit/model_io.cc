#include "core/fit/model_io.h"

#include <cmath>

#include "core/mesh/mesh_io.h"
#include "core/util/color.h"
#include "core/util/error.h"

namespace glint {

void WriteModelPly(const std::string& path, const Mesh& mesh, const std::vector<VertexModel>& model) {
  GLINT_CHECK(static_cast<int>(model.size()) == mesh.NumVertices());
  const std::size_t n = model.size();
  PlyVertexProperties props;
  auto column = [&](const char* name, auto get) {
    std::vector<float> v(n);
    for (std::size_t i = 0; i < n; ++i) {
      const double x = get(model[i]);
      v[i] = std::isfinite(x) ? static_cast<float>(x) : 0.f;
    }
    props.floats.emplace_back(name, std::move(v));
  };
  column("kd", [](const VertexModel& m) { return m.params.kd; });
  column("ks", [](const VertexModel& m) { return m.params.ks; });
  column("shininess", [](const VertexModel& m) { return m.params.shininess; });
  column("diffuse_red", [](const VertexModel& m) { return m.params.color.x(); });
  column("diffuse_green", [](const VertexModel& m) { return m.params.color.y(); });
  column("diffuse_blue", [](const VertexModel& m) { return m.params.color.z(); });
  column("fit_rms", [](const VertexModel& m) { return m.rms; });
  column("kd_sigma", [](const VertexModel& m) { return m.kd_sigma; });
  column("ks_sigma", [](const VertexModel& m) { return m.ks_sigma; });
  column("log_shininess_sigma", [](const VertexModel& m) { return m.log_shininess_sigma; });
  column("num_samples", [](const VertexModel& m) { return m.num_usable; });
  column("num_specular", [](const VertexModel& m) { return m.num_specular; });
  std::vector<uint8_t> coverage(n), determined(n);
  props.colors.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    coverage[i] = static_cast<uint8_t>(model[i].coverage);
    determined[i] = model[i].determined;
    const Eigen::Vector3d a = model[i].params.Albedo();
    for (int c = 0; c < 3; ++c) props.colors[i][c] = static_cast<uint8_t>(std::lround(255.0 * LinearToSrgb(a[c])));
  }
  props.uchars.emplace_back("coverage", std::move(coverage));
  props.uchars.emplace_back("determined", std::move(determined));
  WritePly(path, mesh, props);
}

void WriteTruthPly(const std::string& path, const Mesh& mesh, const std::vector<PhongParams>& truth) {
  std::vector<VertexModel> model(truth.size());
  for (std::size_t i = 0; i < truth.size(); ++i) {
    VertexModel& m = model[i];
    m.params = truth[i];
    m.albedo_sigma.setZero();
    m.kd_sigma = m.ks_sigma = 0;
    m.log_shininess_sigma = truth[i].ks > 0 ? 0 : 1e3;
    m.determined = kAlbedoDetermined | kKsDetermined | (truth[i].ks > 0 ? kShininessDetermined : 0);
    m.coverage = Coverage::kWellDetermined;
    m.fitted = true;
  }
  WriteModelPly(path, mesh, model);
}

ModelFile ReadModelPly(const std::string& path) {
  static const std::vector<std::string> floats = {"kd", "ks", "shininess", "diffuse_red", "diffuse_green",
                                                  "diffuse_blue", "fit_rms", "kd_sigma", "ks_sigma",
                                                  "log_shininess_sigma", "num_samples", "num_specular"};
  static const std::vector<std::string> uchars = {"coverage", "determined"};
  PlyContents c = ReadPlyProperties(path, floats, uchars);
  for (const char* required : {"kd", "ks", "shininess", "diffuse_red", "diffuse_green", "diffuse_blue"})
    GLINT_CHECK_INPUT(c.floats.count(required), path << ": PLY has no per-vertex property '" << required << "'");
  ModelFile out;
  const std::size_t n = c.mesh.positions.size();
  out.model.resize(n);
  auto get = [&](const char* name, std::size_t i, double fallback) {
    auto it = c.floats.find(name);
    return it == c.floats.end() ? fallback : static_cast<double>(it->second[i]);
  };
  for (std::size_t i = 0; i < n; ++i) {
    VertexModel& m = out.model[i];
    m.params.kd = get("kd", i, 0);
    m.params.ks = get("ks", i, 0);
    m.params.shininess = get("shininess", i, kMinShininess);
    m.params.color = Eigen::Vector3d(get("diffuse_red", i, 1), get("diffuse_green", i, 1), get("diffuse_blue", i, 1));
    m.rms = get("fit_rms", i, 0);
    m.kd_sigma = get("kd_sigma", i, 0);
    m.ks_sigma = get("ks_sigma", i, 0);
    m.log_shininess_sigma = get("log_shininess_sigma", i, 0);
    m.num_usable = static_cast<int>(get("num_samples", i, 0));
    m.num_specular = static_cast<int>(get("num_specular", i, 0));
    auto cov = c.uchars.find("coverage");
    m.coverage = cov == c.uchars.end() ? Coverage::kWellDetermined : static_cast<Coverage>(std::min<int>(3, cov->second[i]));
    auto det = c.uchars.find("determined");
    m.determined = det == c.uchars.end() ? 7 : det->second[i];
    m.fitted = true;
  }
  out.mesh = std::move(c.mesh);
  return out;
}

}  // namespace glint
