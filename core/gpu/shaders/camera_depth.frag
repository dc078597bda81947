// Camera depth (perspective-correct, so exact on the triangle's plane) as a float.
in float view_z;
layout(location = 0) out float out_depth;

void main() { out_depth = view_z; }
