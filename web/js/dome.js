// The lamp dome as the camera sees it: an orthographic view of the hemisphere of light
// directions (RTI frame: x right, y up, z towards the camera). The centre is straight
// from the camera (elevation 90 deg), the rim the horizon. Shows the directions already
// used, the suggested next ones, and the one the user picked by tapping.

const NS = 'http://www.w3.org/2000/svg';
const R = 100;  // dome radius in SVG units

function el(name, attrs = {}, parent = null) {
  const e = document.createElementNS(NS, name);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}

// An RTI direction (unit, z >= 0) to SVG coordinates.
export function domePoint(d) {
  const n = Math.hypot(d[0], d[1], d[2]) || 1;
  return [R * d[0] / n, -R * d[1] / n];
}

// SVG coordinates back to an RTI direction; null outside the dome.
export function domeDirection(x, y) {
  const u = x / R, v = -y / R, rr = u * u + v * v;
  if (rr > 1) return null;
  return [u, v, Math.sqrt(Math.max(0, 1 - rr))];
}

export function azEl(d) {
  const n = Math.hypot(d[0], d[1], d[2]) || 1;
  let az = Math.atan2(d[1], d[0]) * 180 / Math.PI;
  if (az < 0) az += 360;
  return { az, el: Math.asin(Math.max(-1, Math.min(1, d[2] / n))) * 180 / Math.PI };
}

export class Dome {
  constructor(svg, { onPick }) {
    this.svg = svg;
    this.onPick = onPick;
    this.used = [];
    this.suggestions = [];
    this.picked = null;
    this.minElevationDeg = 0;
    this.enabled = false;
    svg.setAttribute('viewBox', `${-R - 14} ${-R - 14} ${2 * R + 28} ${2 * R + 28}`);
    svg.addEventListener('pointerdown', (ev) => this.pick(ev));
    this.render();
  }

  setEnabled(on) { this.enabled = on; this.svg.classList.toggle('disabled', !on); }
  setUsed(list) { this.used = list; this.render(); }
  setSuggestions(list) { this.suggestions = list; this.render(); }
  setPicked(d) { this.picked = d; this.render(); }

  pick(ev) {
    if (!this.enabled) return;
    const pt = this.svg.createSVGPoint();
    pt.x = ev.clientX;
    pt.y = ev.clientY;
    const p = pt.matrixTransform(this.svg.getScreenCTM().inverse());
    let d = domeDirection(p.x, p.y);
    if (!d) {  // a tap just outside the rim picks the rim
      const s = Math.hypot(p.x, p.y);
      if (s > R * 1.12) return;
      d = domeDirection(p.x * R / s * 0.999, p.y * R / s * 0.999);
    }
    if (azEl(d).el < this.minElevationDeg) {  // keep inside the rig's limits
      const a = azEl(d).az * Math.PI / 180, e = this.minElevationDeg * Math.PI / 180;
      d = [Math.cos(e) * Math.cos(a), Math.cos(e) * Math.sin(a), Math.sin(e)];
    }
    this.picked = d;
    this.render();
    this.onPick(d);
  }

  render() {
    const svg = this.svg;
    while (svg.firstChild) svg.removeChild(svg.firstChild);
    el('circle', { cx: 0, cy: 0, r: R, class: 'dome-bg' }, svg);
    for (const e of [30, 60]) el('circle', { cx: 0, cy: 0, r: R * Math.cos(e * Math.PI / 180), class: 'dome-ring' }, svg);
    if (this.minElevationDeg > 0)
      el('circle', { cx: 0, cy: 0, r: R * Math.cos(this.minElevationDeg * Math.PI / 180), class: 'dome-limit' }, svg);
    for (let a = 0; a < 360; a += 45) {
      const t = a * Math.PI / 180;
      el('line', { x1: 0, y1: 0, x2: R * Math.cos(t), y2: -R * Math.sin(t), class: 'dome-spoke' }, svg);
    }
    const label = (x, y, text, cls) => { const t = el('text', { x, y, class: cls }, svg); t.textContent = text; };
    label(0, -R - 4, 'up', 'dome-label');
    label(0, R + 11, 'down', 'dome-label');
    label(R + 7, 3, 'R', 'dome-label');
    label(-R - 7, 3, 'L', 'dome-label');
    const used = el('g', { class: 'dome-used' }, svg);
    for (const u of this.used) {
      const [x, y] = domePoint(u.light_dir_rti);
      const c = el('circle', { cx: x, cy: y, r: 3.2, 'data-number': u.number }, used);
      el('title', {}, c).textContent = `photo ${u.number}: az ${u.azimuth_deg.toFixed(0)}°, el ${u.elevation_deg.toFixed(0)}°`;
    }
    const sugg = el('g', { class: 'dome-suggestions' }, svg);
    this.suggestions.forEach((s, i) => {
      const [x, y] = domePoint(s.light_dir_rti);
      el('circle', { cx: x, cy: y, r: i === 0 ? 9 : 6.5, class: i === 0 ? 'best' : '' }, sugg);
      label(x, y + 3.2, String(i + 1), 'dome-sugg-label');
    });
    if (this.picked) {
      const [x, y] = domePoint(this.picked);
      const g = el('g', { class: 'dome-picked' }, svg);
      el('circle', { cx: x, cy: y, r: 7 }, g);
      el('line', { x1: x - 11, y1: y, x2: x + 11, y2: y }, g);
      el('line', { x1: x, y1: y - 11, x2: x, y2: y + 11 }, g);
    }
  }
}
