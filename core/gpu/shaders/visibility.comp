// Camera visibility of every vertex (core/gpu/gl_sampler.cc): the depth test of
// glint::ComputeVertexGeometry (core/fit/sampler.cc) against the rasterised camera
// depth map. A vertex is seen when the depth at each pixel of its 2x2 footprint is
// within the probe's tolerance of its own depth.
layout(local_size_x = 64) in;

struct Probe {
  int x0, y0;       // top-left pixel of the footprint
  float depth;      // the vertex's camera depth
  float tolerance;  // < 0: not seen whatever the depth map says
};
layout(std430, binding = 0) readonly buffer Probes { Probe probes[]; };
layout(std430, binding = 1) writeonly buffer Visible { uint visible[]; };
layout(binding = 0) uniform sampler2D camera_depth;  // R32F, cleared to 3e38

uniform uint num_vertices;
uniform uint vertex_offset;

void main() {
  uint i = gl_GlobalInvocationID.x + vertex_offset;
  if (i >= num_vertices) return;
  Probe p = probes[i];
  bool seen = p.tolerance >= 0.0;
  for (int k = 0; k < 4 && seen; ++k) {
    float d = texelFetch(camera_depth, ivec2(p.x0 + (k & 1), p.y0 + (k >> 1)), 0).r;
    if (!(abs(d - p.depth) <= p.tolerance)) seen = false;
  }
  visible[i] = seen ? 1u : 0u;
}
