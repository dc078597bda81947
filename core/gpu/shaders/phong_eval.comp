// Evaluates PhongChannel on a table of inputs (the formula parity test).
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Inputs { float inputs[]; };   // 6 per case
layout(std430, binding = 1) writeonly buffer Outputs { float outputs[]; };
uniform uint num_cases;
void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= num_cases) return;
  outputs[i] = PhongChannel(inputs[6 * i], inputs[6 * i + 1], inputs[6 * i + 2], inputs[6 * i + 3],
                            inputs[6 * i + 4], inputs[6 * i + 5]);
}
