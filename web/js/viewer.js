// The relightable view of the fitted model: WebGL2, per-vertex Phong parameters from the
// result PLY, seen through the session's camera (the view the photos were taken from).
// Drag on the view to move a virtual light over the object.
//
// The reflectance is the project's one formula: shaders/phong.glsl is core/gpu/shaders/
// phong.glsl itself (a link in web/), prepended to the fragment shader, so the page
// cannot drift from core/model/phong.h; tests/web holds the two equal on sample values.

let phongSourcePromise = null;
export function phongSource() {
  if (!phongSourcePromise)
    phongSourcePromise = fetch(new URL('../shaders/phong.glsl', import.meta.url)).then((r) => {
      if (!r.ok) throw new Error(`shaders/phong.glsl: HTTP ${r.status}`);
      return r.text();
    });
  return phongSourcePromise;
}

const VERTEX = `#version 300 es
in vec3 a_pos;
in vec3 a_normal;
in vec3 a_albedo;
in vec2 a_spec;       // ks, shininess
in float a_coverage;  // 0 none .. 3 well determined
uniform mat4 u_cam_from_world;
uniform vec4 u_intrinsics;  // fx, fy, cx, cy (orthographic: ppu, ppu, cx, cy)
uniform vec2 u_size;        // image width, height in pixels
uniform int u_ortho;
uniform vec2 u_depth;       // near, far along the camera's z
uniform vec3 u_zoom;        // scale, offset x, offset y (NDC)
out vec3 v_pos_rti;
out vec3 v_normal_rti;
out vec3 v_albedo;
out vec2 v_spec;
out float v_coverage;
void main() {
  vec3 pc = (u_cam_from_world * vec4(a_pos, 1.0)).xyz;   // OpenCV camera frame
  vec3 nc = mat3(u_cam_from_world) * a_normal;
  v_pos_rti = vec3(pc.x, -pc.y, -pc.z);                  // RTI: x right, y up, z to camera
  v_normal_rti = vec3(nc.x, -nc.y, -nc.z);
  v_albedo = a_albedo;
  v_spec = a_spec;
  v_coverage = a_coverage;
  float n = u_depth.x, f = u_depth.y;
  vec2 px;
  float w;
  float zndc;
  if (u_ortho == 1) {
    px = u_intrinsics.xy * pc.xy + u_intrinsics.zw;
    w = 1.0;
    zndc = (pc.z - n) / (f - n) * 2.0 - 1.0;
  } else {
    float z = max(pc.z, 1e-6);
    px = u_intrinsics.xy * pc.xy / z + u_intrinsics.zw;
    w = z;
    zndc = (f + n) / (f - n) - 2.0 * f * n / ((f - n) * z);
  }
  vec2 ndc = vec2((px.x + 0.5) / u_size.x * 2.0 - 1.0, 1.0 - (px.y + 0.5) / u_size.y * 2.0);
  ndc = ndc * u_zoom.x + u_zoom.yz;
  gl_Position = vec4(ndc * w, zndc * w, w);
}`;

const FRAGMENT_HEAD = `#version 300 es
precision highp float;
precision highp int;
`;

const FRAGMENT_MAIN = `
uniform vec3 u_light_rti;
uniform float u_intensity;
uniform float u_exposure;
uniform int u_ortho;
uniform int u_mark_undetermined;
in vec3 v_pos_rti;
in vec3 v_normal_rti;
in vec3 v_albedo;
in vec2 v_spec;
in float v_coverage;
out vec4 o_color;
float LinearToSrgb(float v) {
  v = clamp(v, 0.0, 1.0);
  return v <= 0.0031308 ? 12.92 * v : 1.055 * pow(v, 1.0 / 2.4) - 0.055;
}
void main() {
  vec3 n = normalize(v_normal_rti);
  vec3 l = normalize(u_light_rti);
  vec3 e = u_ortho == 1 ? vec3(0.0, 0.0, 1.0) : normalize(-v_pos_rti);
  float nl = dot(n, l);
  float re = dot(ReflectAbout(l, n), e);
  vec3 c = vec3(PhongChannel(v_albedo.r, v_spec.x, v_spec.y, nl, re, u_intensity),
                PhongChannel(v_albedo.g, v_spec.x, v_spec.y, nl, re, u_intensity),
                PhongChannel(v_albedo.b, v_spec.x, v_spec.y, nl, re, u_intensity)) * u_exposure;
  vec3 srgb = vec3(LinearToSrgb(c.r), LinearToSrgb(c.g), LinearToSrgb(c.b));
  if (u_mark_undetermined == 1 && v_coverage < 0.5) {
    float stripe = mod(floor((gl_FragCoord.x + gl_FragCoord.y) / 6.0), 2.0);
    srgb = mix(srgb, vec3(0.55, 0.1, 0.55), 0.35 + 0.25 * stripe);
  }
  o_color = vec4(srgb, 1.0);
}`;

function compile(gl, type, source) {
  const s = gl.createShader(type);
  gl.shaderSource(s, source);
  gl.compileShader(s);
  if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(`shader: ${gl.getShaderInfoLog(s)}`);
  return s;
}

function program(gl, vs, fs) {
  const p = gl.createProgram();
  gl.attachShader(p, compile(gl, gl.VERTEX_SHADER, vs));
  gl.attachShader(p, compile(gl, gl.FRAGMENT_SHADER, fs));
  gl.linkProgram(p);
  if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error(`shader link: ${gl.getProgramInfoLog(p)}`);
  return p;
}

const REQUIRED = ['x', 'y', 'z', 'nx', 'ny', 'nz', 'kd', 'diffuse_red', 'diffuse_green', 'diffuse_blue', 'ks', 'shininess'];

export class RelightView {
  constructor(canvas, { onLight } = {}) {
    this.canvas = canvas;
    this.onLight = onLight || (() => {});
    this.gl = canvas.getContext('webgl2', { antialias: true, preserveDrawingBuffer: true });
    this.light = [0.4, 0.4, Math.sqrt(1 - 0.32)];
    this.intensity = 1;
    this.exposure = 1;
    this.markUndetermined = true;
    this.zoom = [1, 0, 0];
    this.count = 0;
    this.ready = false;
    if (!this.gl) return;
    canvas.addEventListener('pointerdown', (e) => { canvas.setPointerCapture(e.pointerId); this.drag(e); });
    canvas.addEventListener('pointermove', (e) => { if (e.buttons) this.drag(e); });
  }

  get supported() { return !!this.gl; }

  async init() {
    if (!this.gl || this.prog) return;
    const gl = this.gl;
    this.prog = program(gl, VERTEX, FRAGMENT_HEAD + (await phongSource()) + FRAGMENT_MAIN);
    this.vao = gl.createVertexArray();
  }

  // Moves the light to the direction under the pointer, as if the view were the dome.
  drag(e) {
    const r = this.canvas.getBoundingClientRect();
    const u = ((e.clientX - r.left) / r.width) * 2 - 1, v = 1 - ((e.clientY - r.top) / r.height) * 2;
    const rr = u * u + v * v;
    const s = rr > 0.98 ? Math.sqrt(0.98 / rr) : 1;
    this.setLight([u * s, v * s, Math.sqrt(Math.max(0, 1 - rr * s * s))]);
  }

  setLight(d) {
    const n = Math.hypot(...d);
    this.light = d.map((x) => x / n);
    this.onLight(this.light);
    this.draw();
  }

  // model: parsePly() of the result PLY; camera: the session's camera JSON.
  async setModel(model, camera) {
    if (!this.gl) throw new Error('WebGL2 is not available in this browser');
    await this.init();
    for (const name of REQUIRED)
      if (!model.columns[name]) throw new Error(`model PLY: no vertex property "${name}"`);
    const gl = this.gl, c = model.columns, nv = model.vertexCount;
    const pos = new Float32Array(nv * 3), nor = new Float32Array(nv * 3), alb = new Float32Array(nv * 3),
      spec = new Float32Array(nv * 2), cov = new Float32Array(nv);
    for (let i = 0; i < nv; ++i) {
      pos.set([c.x[i], c.y[i], c.z[i]], 3 * i);
      nor.set([c.nx[i], c.ny[i], c.nz[i]], 3 * i);
      alb.set([c.kd[i] * c.diffuse_red[i], c.kd[i] * c.diffuse_green[i], c.kd[i] * c.diffuse_blue[i]], 3 * i);
      spec.set([c.ks[i], c.shininess[i]], 2 * i);
      cov[i] = c.coverage ? c.coverage[i] : 3;
    }
    gl.bindVertexArray(this.vao);
    const attr = (name, data, size) => {
      const loc = gl.getAttribLocation(this.prog, name);
      if (loc < 0) return;
      const b = gl.createBuffer();
      gl.bindBuffer(gl.ARRAY_BUFFER, b);
      gl.bufferData(gl.ARRAY_BUFFER, data, gl.STATIC_DRAW);
      gl.enableVertexAttribArray(loc);
      gl.vertexAttribPointer(loc, size, gl.FLOAT, false, 0, 0);
    };
    attr('a_pos', pos, 3);
    attr('a_normal', nor, 3);
    attr('a_albedo', alb, 3);
    attr('a_spec', spec, 2);
    attr('a_coverage', cov, 1);
    const ib = gl.createBuffer();
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, ib);
    gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, model.indices, gl.STATIC_DRAW);
    gl.bindVertexArray(null);
    this.count = model.indices.length;
    this.setCamera(camera, pos);
    this.ready = true;
    this.draw();
  }

  setCamera(cam, pos) {
    const m = cam.cam_from_world;  // row-major 4x4
    this.camFromWorld = new Float32Array([m[0], m[4], m[8], m[12], m[1], m[5], m[9], m[13],
      m[2], m[6], m[10], m[14], m[3], m[7], m[11], m[15]]);  // column-major for GL
    this.ortho = cam.model === 'orthographic';
    this.intrinsics = this.ortho ? [cam.pixels_per_unit, cam.pixels_per_unit, cam.cx, cam.cy] : [cam.fx, cam.fy, cam.cx, cam.cy];
    this.size = [cam.width, cam.height];
    let zmin = Infinity, zmax = -Infinity;
    for (let i = 0; i < pos.length; i += 3) {
      const z = m[8] * pos[i] + m[9] * pos[i + 1] + m[10] * pos[i + 2] + m[11];
      if (Number.isFinite(z)) { zmin = Math.min(zmin, z); zmax = Math.max(zmax, z); }
    }
    const span = Math.max(1e-6, zmax - zmin);
    this.depth = this.ortho ? [zmin - 0.1 * span, zmax + 0.1 * span] : [Math.max(1e-4, zmin - 0.1 * span), zmax + 0.1 * span];
    if (!this.ortho && this.depth[0] <= 0) this.depth[0] = 1e-4 * this.depth[1];
    this.canvas.style.aspectRatio = `${cam.width} / ${cam.height}`;
  }

  draw() {
    const gl = this.gl;
    if (!gl || !this.ready) return;
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(this.canvas.clientWidth * dpr)), h = Math.max(1, Math.round(this.canvas.clientHeight * dpr));
    if (this.canvas.width !== w || this.canvas.height !== h) { this.canvas.width = w; this.canvas.height = h; }
    gl.viewport(0, 0, w, h);
    gl.clearColor(0.09, 0.1, 0.12, 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST);
    gl.useProgram(this.prog);
    const u = (n) => gl.getUniformLocation(this.prog, n);
    gl.uniformMatrix4fv(u('u_cam_from_world'), false, this.camFromWorld);
    gl.uniform4fv(u('u_intrinsics'), this.intrinsics);
    gl.uniform2fv(u('u_size'), this.size);
    gl.uniform1i(u('u_ortho'), this.ortho ? 1 : 0);
    gl.uniform2fv(u('u_depth'), this.depth);
    gl.uniform3fv(u('u_zoom'), this.zoom);
    gl.uniform3fv(u('u_light_rti'), this.light);
    gl.uniform1f(u('u_intensity'), this.intensity);
    gl.uniform1f(u('u_exposure'), this.exposure);
    gl.uniform1i(u('u_mark_undetermined'), this.markUndetermined ? 1 : 0);
    gl.bindVertexArray(this.vao);
    gl.drawElements(gl.TRIANGLES, this.count, gl.UNSIGNED_INT, 0);
    gl.bindVertexArray(null);
  }
}

// Evaluates the page's GLSL Phong (shaders/phong.glsl, as the view uses it) on the GPU
// for sample inputs {n, l, e, albedo, ks, shininess, light}: returns, per sample,
// {value: PhongChannel(albedo, ks, shininess, N.L, R.E, light), lobe: SpecularLobe(R.E,
// shininess)} with N.L and R.E computed exactly as the view's fragment shader does.
// The parity test (tests/web) compares this with core/model/phong.h.
export async function phongProbe(samples) {
  const canvas = document.createElement('canvas');
  const gl = canvas.getContext('webgl2');
  if (!gl) throw new Error('WebGL2 is not available');
  if (!gl.getExtension('EXT_color_buffer_float')) throw new Error('EXT_color_buffer_float is not available');
  const n = samples.length;
  // texel 0: n, albedo; texel 1: l, ks; texel 2: e, shininess; texel 3: light
  const tex = new Float32Array(n * 16);
  samples.forEach((s, i) => tex.set([...s.n, s.albedo, ...s.l, s.ks, ...s.e, s.shininess, s.light, 0, 0, 0], 16 * i));
  const fs = FRAGMENT_HEAD + (await phongSource()) + `
uniform highp sampler2D u_in;
out vec4 o;
void main() {
  int i = int(gl_FragCoord.x);
  vec4 t0 = texelFetch(u_in, ivec2(4 * i, 0), 0), t1 = texelFetch(u_in, ivec2(4 * i + 1, 0), 0);
  vec4 t2 = texelFetch(u_in, ivec2(4 * i + 2, 0), 0), t3 = texelFetch(u_in, ivec2(4 * i + 3, 0), 0);
  vec3 nrm = t0.xyz, l = t1.xyz, e = t2.xyz;
  float nl = dot(nrm, l);
  float re = dot(ReflectAbout(l, nrm), e);
  o = vec4(PhongChannel(t0.w, t1.w, t2.w, nl, re, t3.x), SpecularLobe(re, t2.w), nl, re);
}`;
  const vs = `#version 300 es
in vec2 a; void main() { gl_Position = vec4(a, 0.0, 1.0); }`;
  const prog = program(gl, vs, fs);
  const t = gl.createTexture();
  gl.bindTexture(gl.TEXTURE_2D, t);
  gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA32F, 4 * n, 1, 0, gl.RGBA, gl.FLOAT, tex);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
  const target = gl.createTexture();
  gl.bindTexture(gl.TEXTURE_2D, target);
  gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA32F, n, 1, 0, gl.RGBA, gl.FLOAT, null);
  const fb = gl.createFramebuffer();
  gl.bindFramebuffer(gl.FRAMEBUFFER, fb);
  gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, target, 0);
  gl.viewport(0, 0, n, 1);
  gl.useProgram(prog);
  gl.activeTexture(gl.TEXTURE0);
  gl.bindTexture(gl.TEXTURE_2D, t);
  gl.uniform1i(gl.getUniformLocation(prog, 'u_in'), 0);
  const b = gl.createBuffer();
  gl.bindBuffer(gl.ARRAY_BUFFER, b);
  gl.bufferData(gl.ARRAY_BUFFER, new Float32Array([-1, -1, 3, -1, -1, 3]), gl.STATIC_DRAW);
  const loc = gl.getAttribLocation(prog, 'a');
  gl.enableVertexAttribArray(loc);
  gl.vertexAttribPointer(loc, 2, gl.FLOAT, false, 0, 0);
  gl.drawArrays(gl.TRIANGLES, 0, 3);
  const out = new Float32Array(4 * n);
  gl.readPixels(0, 0, n, 1, gl.RGBA, gl.FLOAT, out);
  return samples.map((_, i) => ({ value: out[4 * i], lobe: out[4 * i + 1], n_dot_l: out[4 * i + 2], r_dot_e: out[4 * i + 3] }));
}
