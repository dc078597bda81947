// A PLY reader for the result PLY of `glint fit` / GET .../model.ply (binary little or
// big endian, or ascii): every vertex property as a Float32Array column, faces as
// triangle indices (polygons fanned, tristrips unrolled). Throws naming what is wrong.

const TYPES = {
  char: ['Int8', 1], int8: ['Int8', 1], uchar: ['Uint8', 1], uint8: ['Uint8', 1],
  short: ['Int16', 2], int16: ['Int16', 2], ushort: ['Uint16', 2], uint16: ['Uint16', 2],
  int: ['Int32', 4], int32: ['Int32', 4], uint: ['Uint32', 4], uint32: ['Uint32', 4],
  float: ['Float32', 4], float32: ['Float32', 4], double: ['Float64', 8], float64: ['Float64', 8],
};

function typeOf(name, where) {
  const t = TYPES[name];
  if (!t) throw new Error(`PLY: unknown type "${name}" (${where})`);
  return t;
}

export function parsePlyHeader(bytes) {
  const head = new TextDecoder('latin1').decode(bytes.subarray(0, Math.min(bytes.length, 65536)));
  if (!/^ply\r?\n/.test(head)) throw new Error('PLY: the file does not start with "ply"');
  const end = head.search(/end_header\r?\n/);
  if (end < 0) throw new Error('PLY: no end_header in the first 64 KiB');
  const headerLength = end + head.slice(end).indexOf('\n') + 1;
  const lines = head.slice(0, end).split(/\r?\n/);
  let format = null;
  const elements = [];
  for (const raw of lines.slice(1)) {
    const w = raw.trim().split(/\s+/);
    if (!w[0] || w[0] === 'comment' || w[0] === 'obj_info') continue;
    if (w[0] === 'format') format = w[1];
    else if (w[0] === 'element') {
      const count = Number(w[2]);
      if (!Number.isInteger(count) || count < 0) throw new Error(`PLY: element ${w[1]} has a bad count "${w[2]}"`);
      elements.push({ name: w[1], count, properties: [] });
    } else if (w[0] === 'property') {
      const el = elements[elements.length - 1];
      if (!el) throw new Error('PLY: a property before any element');
      if (w[1] === 'list') el.properties.push({ name: w[4], list: true, countType: typeOf(w[2], w[4]), type: typeOf(w[3], w[4]) });
      else el.properties.push({ name: w[2], list: false, type: typeOf(w[1], w[2]) });
    }
  }
  if (!['ascii', 'binary_little_endian', 'binary_big_endian'].includes(format))
    throw new Error(`PLY: unknown format "${format}"`);
  return { format, elements, headerLength };
}

export function parsePly(buffer) {
  const bytes = new Uint8Array(buffer);
  const header = parsePlyHeader(bytes);
  const out = { format: header.format, vertexCount: 0, columns: {}, indices: [] };
  const triangles = [];
  const addPolygon = (idx) => {
    for (let k = 1; k + 1 < idx.length; ++k) triangles.push(idx[0], idx[k], idx[k + 1]);
  };
  const addStrip = (idx) => {
    let a = -1, b = -1, flip = false;
    for (const v of idx) {
      if (v < 0) { a = b = -1; flip = false; continue; }
      if (a >= 0 && b >= 0) triangles.push(...(flip ? [b, a, v] : [a, b, v]));
      a = b; b = v; flip = !flip;
    }
  };
  if (header.format === 'ascii') {
    const text = new TextDecoder('latin1').decode(bytes.subarray(header.headerLength));
    const tokens = text.split(/\s+/).filter((t) => t.length);
    let at = 0;
    const next = () => {
      if (at >= tokens.length) throw new Error('PLY: the file ends before its declared elements');
      return Number(tokens[at++]);
    };
    for (const el of header.elements) readElement(el, () => ({ scalar: next, count: next }));
  } else {
    const view = new DataView(buffer, header.headerLength);
    const little = header.format === 'binary_little_endian';
    let at = 0;
    const read = (t) => {
      if (at + t[1] > view.byteLength) throw new Error('PLY: the file ends before its declared elements');
      const v = view[`get${t[0]}`](at, little);
      at += t[1];
      return v;
    };
    for (const el of header.elements) readElement(el, () => ({ scalar: read, count: read }));
  }
  out.indices = Uint32Array.from(triangles);
  for (const i of out.indices)
    if (i >= out.vertexCount) throw new Error(`PLY: a face refers to vertex ${i} of ${out.vertexCount}`);
  return out;

  function readElement(el, reader) {
    const r = reader();
    const isVertex = el.name === 'vertex';
    if (isVertex) {
      out.vertexCount = el.count;
      for (const p of el.properties) if (!p.list) out.columns[p.name] = new Float32Array(el.count);
    }
    for (let i = 0; i < el.count; ++i) {
      for (const p of el.properties) {
        if (p.list) {
          const n = r.count(p.countType);
          const idx = new Array(n);
          for (let k = 0; k < n; ++k) idx[k] = r.scalar(p.type);
          if (el.name === 'face') addPolygon(idx);
          else if (el.name === 'tristrips') addStrip(idx);
        } else {
          const v = r.scalar(p.type);
          if (isVertex) out.columns[p.name][i] = v;
        }
      }
    }
  }
}
