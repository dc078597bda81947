#include "proto/demo_scene.h"

namespace glint::proto {

const char* DemoSceneJson() {
  return R"({
  "version": 1,
  "seed": 7,
  "mesh": {"builtin": "bumpy_sphere", "subdivisions": 5, "radius": 1.0},
  "material": {"type": "patches", "axis": "y", "bands": 3, "materials": [
    {"kd": 0.7, "color": [1.0, 0.55, 0.35], "ks": 0.35, "shininess": 60},
    {"kd": 0.5, "color": [0.4, 0.7, 1.0], "ks": 0.15, "shininess": 15},
    {"kd": 0.6, "color": [0.9, 0.9, 0.85], "ks": 0.5, "shininess": 200}]},
  "camera": {"width": 480, "height": 480, "hfov_deg": 30},
  "lights": {"pattern": "spiral", "count": 32, "min_elevation_deg": 15},
  "effects": {"cast_shadows": {}, "specular": {}, "sensor_noise": {"read_sigma": 0.01}}
})";
}

}  // namespace glint::proto
