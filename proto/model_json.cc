#include "proto/model_json.h"

namespace glint::proto {

Json ModelToJson(const std::vector<VertexModel>& model) {
  Json kd = Json::array(), ks = Json::array(), shin = Json::array(), color = Json::array(), rms = Json::array(),
       cov = Json::array(), det = Json::array(), kd_sigma = Json::array(), ks_sigma = Json::array(),
       shin_sigma = Json::array(), nsamp = Json::array();
  static const char* kCoverage[] = {"none", "diffuse", "specular", "well_determined"};
  for (const auto& m : model) {
    const bool a = m.determined & kAlbedoDetermined, k = m.determined & kKsDetermined,
               s = m.determined & kShininessDetermined;
    kd.push_back(a ? Json(m.params.kd) : Json());
    color.push_back(a ? Json{m.params.color.x(), m.params.color.y(), m.params.color.z()} : Json());
    ks.push_back(k ? Json(m.params.ks) : Json());
    shin.push_back(s ? Json(m.params.shininess) : Json());
    kd_sigma.push_back(a ? Json(m.kd_sigma) : Json());
    ks_sigma.push_back(k ? Json(m.ks_sigma) : Json());
    shin_sigma.push_back(s ? Json(m.log_shininess_sigma) : Json());
    rms.push_back(m.rms);
    cov.push_back(kCoverage[static_cast<int>(m.coverage)]);
    det.push_back(m.determined);
    nsamp.push_back(m.num_usable);
  }
  return Json{{"format", "glint-model"},  {"version", 1},          {"num_vertices", model.size()},
              {"kd", kd},                 {"diffuse_color", color}, {"ks", ks},
              {"shininess", shin},        {"kd_sigma", kd_sigma},   {"ks_sigma", ks_sigma},
              {"log_shininess_sigma", shin_sigma}, {"fit_rms", rms}, {"coverage", cov},
              {"determined", det},        {"num_samples", nsamp}};
}

}  // namespace glint::proto
