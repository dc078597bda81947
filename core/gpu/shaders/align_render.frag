// Alignment render: unit camera-frame normal and visibility; w < 0 marks background.
in vec3 normal_cam;
in float visibility;
layout(location = 0) out vec4 out_normal_visibility;

void main() {
  float len = length(normal_cam);
  if (!(len > 1e-12)) discard;
  out_normal_visibility = vec4(normal_cam / len, clamp(visibility, 0.0, 1.0));
}
