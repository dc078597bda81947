// The camera's depth map (core/gpu/gl_sampler.cc, the GL twin of the z-buffer in
// glint::ComputeVertexGeometry): an OpenCV pinhole or orthographic camera as a GL
// projection, pixel centres at integer coordinates, image rows not flipped (GL row 0
// is read back as image row 0). Passes the camera-frame depth on.
layout(location = 0) in vec3 position;  // world, relative to the mesh centre

uniform mat3 rot_cam_from_world;
uniform vec3 t_cam;         // camera-frame position of the mesh centre
uniform int perspective;    // 1 pinhole, 0 orthographic
uniform vec4 intrinsics;    // pinhole: fx, fy, cx, cy; orthographic: ppu, ppu, cx, cy
uniform vec2 size;          // image width, height
uniform vec2 depth_range;   // near, far (camera z)

out float view_z;

void main() {
  vec3 p = rot_cam_from_world * position + t_cam;
  view_z = p.z;
  float n = depth_range.x, f = depth_range.y;
  if (perspective != 0) {
    // Pixel u = fx x / z + cx; clip x = (2 (u + 0.5) / width - 1) z.
    float u = intrinsics.x * p.x + intrinsics.z * p.z;  // u * z
    float v = intrinsics.y * p.y + intrinsics.w * p.z;
    gl_Position = vec4(2.0 * (u + 0.5 * p.z) / size.x - p.z, 2.0 * (v + 0.5 * p.z) / size.y - p.z,
                       ((f + n) * p.z - 2.0 * f * n) / (f - n), p.z);
  } else {
    float u = intrinsics.z + intrinsics.x * p.x;
    float v = intrinsics.w + intrinsics.y * p.y;
    gl_Position = vec4(2.0 * (u + 0.5) / size.x - 1.0, 2.0 * (v + 0.5) / size.y - 1.0,
                       2.0 * (p.z - n) / (f - n) - 1.0, 1.0);
  }
}
