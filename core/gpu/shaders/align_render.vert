// Alignment render (core/gpu/gl_align_renderer.cc): an OpenCV pinhole camera as a GL
// projection; passes the camera-frame normal and the ambient visibility on.
layout(location = 0) in vec3 position_world;
layout(location = 1) in vec3 normal_world;
layout(location = 2) in float occlusion;

uniform mat3 rot_cam_from_world;
uniform vec3 t_cam_from_world;
uniform vec4 intrinsics;   // fx, fy, cx, cy (pixels of the render)
uniform vec2 size;         // render width, height
uniform vec2 depth_range;  // near, far (camera z)

out vec3 normal_cam;
out float visibility;

void main() {
  vec3 p = rot_cam_from_world * position_world + t_cam_from_world;
  normal_cam = rot_cam_from_world * normal_world;
  visibility = occlusion;
  // Pixel u = fx x / z + cx (integer = pixel centre); NDC -1 at the pixel edge -0.5.
  // Rows are not flipped: GL's row 0 (bottom) is read back first, i.e. image row 0.
  float u = intrinsics.x * p.x + intrinsics.z * p.z;  // (u * z)
  float v = intrinsics.y * p.y + intrinsics.w * p.z;
  float n = depth_range.x, f = depth_range.y;
  gl_Position = vec4((2.0 * (u + 0.5 * p.z) / size.x) - p.z, (2.0 * (v + 0.5 * p.z) / size.y) - p.z,
                     ((f + n) * p.z - 2.0 * f * n) / (f - n), p.z);
}
