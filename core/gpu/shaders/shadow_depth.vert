// The light's shadow map (core/gpu/gl_sampler.cc): the mesh drawn orthographically
// along the light into a depth texture, in the frame of core/render/shadow_map.h
// (texel centres at integer light-space coordinates). Stored depth: (w.p - zmin) *
// depth_scale, in [0, 0.5]; the cleared 1.0 marks empty texels.
layout(location = 0) in vec3 position;  // world, relative to the mesh centre

uniform vec3 shadow_x;       // texel x per unit of position (u * scale)
uniform vec3 shadow_y;       // texel y per unit of position (v * scale)
uniform vec3 shadow_z;       // stored depth per unit of position (w * depth_scale)
uniform vec3 shadow_offset;  // added to the three
uniform vec2 size;           // viewport, texels

void main() {
  float x = dot(shadow_x, position) + shadow_offset.x;
  float y = dot(shadow_y, position) + shadow_offset.y;
  float z = dot(shadow_z, position) + shadow_offset.z;
  // Texel x covers [x - 0.5, x + 0.5): window coordinate x + 0.5.
  gl_Position = vec4(2.0 * (x + 0.5) / size.x - 1.0, 2.0 * (y + 0.5) / size.y - 1.0, 2.0 * z - 1.0, 1.0);
}
