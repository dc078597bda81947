// Samples one photo at every vertex (core/gpu/gl_sampler.cc): the GL twin of
// glint::SamplePhoto (core/fit/sampler.cc), held equal to it by
// tests/core/gpu/gl_sampler_test.cc. FLAG_*, PIXEL_* and VERTEX_* are #defined by the
// C++ prelude from core/fit/samples.h and core/photo/photo.h.
layout(local_size_x = 64) in;

struct Vertex {
  vec4 normal;   // world, unit (xyz)
  vec4 view;     // world, unit, towards the camera (xyz)
  vec4 weights;  // bilinear weights of the footprint's 4 taps; 0: the tap is not read
  ivec4 info;    // x0, y0 (top-left tap), VERTEX_* bits, unused
};
layout(std430, binding = 0) readonly buffer Positions { float positions[]; };  // xyz, relative to the centre
layout(std430, binding = 1) readonly buffer Vertices { Vertex vertices[]; };
layout(std430, binding = 2) writeonly buffer OutRgb { float out_rgb[]; };
layout(std430, binding = 3) writeonly buffer OutFlags { uint out_flags[]; };
layout(binding = 0) uniform sampler2D shadow_depth;    // the light's depth map
layout(binding = 1) uniform sampler2D photo_rgb;       // RGB32F, linear
layout(binding = 2) uniform usampler2D photo_unusable; // R8UI, PIXEL_* bits

uniform uint num_vertices;
uniform uint vertex_offset;
uniform vec3 light_dir;        // world, unit, towards the light
uniform vec4 lamp;             // a near lamp: xyz its position relative to the centre, w > 0; w = 0: distant
uniform float cos_light;       // grazing below this N.L
uniform float cos_highlight;   // highlight above this R.E
uniform int cast_shadows;
uniform vec3 shadow_x, shadow_y, shadow_z, shadow_offset;  // as in shadow_depth.vert
uniform ivec2 shadow_size;     // texels drawn
uniform vec3 shadow_bias;      // constant, slope (per unit tan), max; texels
uniform float depth_per_texel; // stored-depth units per texel

// core/render/shadow_map.cc's 3x3 percentage-closer test: occluded when any tap
// occludes by more than the bias.
bool Occluded(vec3 p, float n_dot_l) {
  float x = dot(shadow_x, p) + shadow_offset.x;
  float y = dot(shadow_y, p) + shadow_offset.y;
  float depth = dot(shadow_z, p) + shadow_offset.z;
  float c = clamp(abs(n_dot_l), 0.05, 1.0);
  float tan_theta = sqrt(1.0 - c * c) / c;
  float bias = min(shadow_bias.z, shadow_bias.x + shadow_bias.y * tan_theta) * depth_per_texel;
  int cx = int(floor(x + 0.5)), cy = int(floor(y + 0.5));  // lround: x, y >= 1 here
  for (int dy = -1; dy <= 1; ++dy) {
    for (int dx = -1; dx <= 1; ++dx) {
      ivec2 t = ivec2(cx + dx, cy + dy);
      if (t.x < 0 || t.y < 0 || t.x >= shadow_size.x || t.y >= shadow_size.y) continue;
      if (depth > texelFetch(shadow_depth, t, 0).r + bias) return true;
    }
  }
  return false;
}

void main() {
  uint i = gl_GlobalInvocationID.x + vertex_offset;
  if (i >= num_vertices) return;
  Vertex v = vertices[i];
  int bits = v.info.z;
  uint f = 0u;
  if ((bits & VERTEX_VISIBLE) == 0) f |= FLAG_HIDDEN;
  vec3 n = v.normal.xyz;
  bool normal_ok = (bits & VERTEX_NORMAL_FINITE) != 0;  // NaN normals: N.L is NaN on the CPU
  vec3 p = vec3(positions[3u * i], positions[3u * i + 1u], positions[3u * i + 2u]);
  vec3 l = light_dir;
  if (lamp.w > 0.0) {  // a near lamp: its direction from this vertex (LightAt)
    vec3 to_lamp = lamp.xyz - p;
    float d2 = dot(to_lamp, to_lamp);
    if (d2 > 1e-30) l = to_lamp * inversesqrt(d2);
  }
  float nl = dot(n, l);
  if (!normal_ok || !(nl > 0.0)) f |= FLAG_SHADOWED;
  else if (nl < cos_light) f |= FLAG_GRAZING;
  if (normal_ok && (bits & VERTEX_VIEW_FINITE) != 0) {
    vec3 r = 2.0 * nl * n - l;  // Reflect (core/model/phong.h)
    if (dot(r, v.view.xyz) > cos_highlight) f |= FLAG_HIGHLIGHT;
  }
  // (A near lamp's cast shadows: the map along light_dir, as the CPU sampler's.)
  if ((f & (FLAG_HIDDEN | FLAG_SHADOWED)) == 0u && cast_shadows != 0) {
    if (Occluded(p, nl)) f |= FLAG_SHADOWED;
  }
  vec3 rgb = vec3(0.0);
  if ((f & FLAG_HIDDEN) == 0u) {
    if ((bits & VERTEX_FOOTPRINT) != 0) {
      uint pf = 0u;
      vec3 acc = vec3(0.0);
      for (int k = 0; k < 4; ++k) {
        float w = v.weights[k];
        if (w == 0.0) continue;
        ivec2 q = v.info.xy + ivec2(k & 1, k >> 1);
        pf |= texelFetch(photo_unusable, q, 0).r;
        acc += w * texelFetch(photo_rgb, q, 0).rgb;
      }
      if (pf == 0u) {
        rgb = acc;
      } else {
        if ((pf & PIXEL_SATURATED) != 0u) f |= FLAG_SATURATED;
        if ((pf & PIXEL_NONFINITE) != 0u) f |= FLAG_BAD_PIXEL;
      }
    } else {
      f |= FLAG_HIDDEN;  // the footprint leaves the image
    }
    if (any(isnan(rgb)) || any(isinf(rgb))) {
      rgb = vec3(0.0);
      f |= FLAG_BAD_PIXEL;
    }
  }
  out_rgb[3u * i] = rgb.r;
  out_rgb[3u * i + 1u] = rgb.g;
  out_rgb[3u * i + 2u] = rgb.b;
  out_flags[i] = f;
}
