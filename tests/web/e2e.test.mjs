// End-to-end tests of the web console (web/) in a real browser: Debian's chromium driven
// by playwright-core, against a real glintd (simulated camera) on 127.0.0.1.
//
//   node tests/web/e2e.test.mjs --glintd BUILD/server/glintd --web web \
//        --phong-reference BUILD/tests/web/glint_web_phong_reference --artifacts BUILD/web-artifacts
//
// Exits 77 (ctest: skipped, with the reason printed) when chromium or playwright-core
// cannot be had. The browser may reach 127.0.0.1 only: every other request is aborted
// and counted, and the test fails if the page tried any.
import { spawn, spawnSync, execFileSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { test, after, before } from 'node:test';
import assert from 'node:assert/strict';
import { fileURLToPath, pathToFileURL } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const root = path.resolve(here, '../..');
const arg = (name, fallback) => {
  const i = process.argv.indexOf(`--${name}`);
  return i > 0 ? process.argv[i + 1] : fallback;
};
const opts = {
  glintd: arg('glintd', path.join(root, 'build/server/glintd')),
  web: path.resolve(arg('web', path.join(root, 'web'))),
  phongReference: arg('phong-reference', path.join(root, 'build/tests/web/glint_web_phong_reference')),
  artifacts: path.resolve(arg('artifacts', path.join(root, 'build/web-artifacts'))),
  chromium: process.env.GLINT_CHROMIUM || '/usr/bin/chromium',
  photos: 6,
};

function skip(reason) {
  console.log(`SKIPPED: web e2e: ${reason}`);
  process.exit(77);
}

// --- prerequisites (a missing one skips, visibly) ----------------------------
if (Number(process.versions.node.split('.')[0]) < 18) skip(`node ${process.version} is too old (needs 18)`);
if (!fs.existsSync(opts.chromium)) skip(`no chromium at ${opts.chromium} (apt-get install chromium)`);
for (const [what, p] of [['glintd', opts.glintd], ['the Phong reference', opts.phongReference]])
  if (!fs.existsSync(p)) throw new Error(`${what} not found at ${p} (build first)`);
const pwEntry = path.join(here, 'node_modules/playwright-core/index.mjs');
if (!fs.existsSync(pwEntry)) {
  console.log('web e2e: playwright-core missing, running npm ci in tests/web');
  const r = spawnSync('npm', ['ci', '--no-audit', '--no-fund'], { cwd: here, stdio: 'inherit' });
  if (r.status !== 0 || !fs.existsSync(pwEntry)) skip('playwright-core is not installed and npm ci failed (no npm registry?)');
}
const { chromium } = await import(pathToFileURL(pwEntry).href);
const { parsePly, parsePlyHeader } = await import(pathToFileURL(path.join(opts.web, 'js/ply.js')).href);

fs.rmSync(opts.artifacts, { recursive: true, force: true });
fs.mkdirSync(opts.artifacts, { recursive: true });

const OPERATOR = 'op-e2e-token-0123456789abcdef';
const VIEWER = 'viewer-e2e-token-0123456789ab';
const dataDir = fs.mkdtempSync(path.join(os.tmpdir(), 'glint-web-e2e-'));
let daemon = null, base = '', port = 0, browser = null;
const blocked = [];  // requests the page tried outside 127.0.0.1
const pageErrors = [];

// Starts glintd on 127.0.0.1 (port 0: a free one); resolves {proc, port} once it listens.
async function spawnDaemon({ fixedPort = 0, dir = dataDir, extra = [], logName = 'glintd.log' } = {}) {
  const args = ['--bind', '127.0.0.1', '--port', String(fixedPort), '--data-dir', dir, '--web-dir', opts.web,
    '--demo-scene', path.join(here, 'scene.json'), '--planner', 'uncertainty', '--planner-candidates', '48',
    '--tokens', `operator:${OPERATOR}:e2e-operator,viewer:${VIEWER}:e2e-viewer`, ...extra];
  const proc = spawn(opts.glintd, args, { stdio: ['ignore', 'pipe', 'pipe'] });
  const log = fs.createWriteStream(path.join(opts.artifacts, logName), { flags: 'a' });
  proc.stderr.pipe(log);
  const found = await new Promise((resolve, reject) => {
    let out = '';
    const timer = setTimeout(() => reject(new Error(`glintd did not start within 30 s: ${out}`)), 30000);
    proc.stdout.on('data', (d) => {
      out += d;
      log.write(d);
      const m = /listening on http:\/\/127\.0\.0\.1:(\d+)/.exec(out);
      if (m) { clearTimeout(timer); resolve(Number(m[1])); }
    });
    proc.on('exit', (code) => { clearTimeout(timer); reject(new Error(`glintd exited with ${code} before listening`)); });
  });
  return { proc, port: found };
}

async function killDaemon(proc) {
  if (proc.exitCode !== null || proc.signalCode !== null) return;
  const exited = new Promise((r) => proc.once('exit', r));
  proc.kill('SIGTERM');
  const t = setTimeout(() => proc.kill('SIGKILL'), 10000);
  await exited;
  clearTimeout(t);
}

async function startDaemon(fixedPort = 0) {
  const d = await spawnDaemon({ fixedPort });
  daemon = d.proc;
  port = d.port;
  base = `http://127.0.0.1:${port}`;
}

async function stopDaemon() {
  if (!daemon) return;
  const p = daemon;
  daemon = null;
  await killDaemon(p);
}

async function newContext(viewport, token) {
  const ctx = await browser.newContext({ viewport, deviceScaleFactor: 1, hasTouch: true, acceptDownloads: true });
  await ctx.route('**/*', (route) => {
    const u = new URL(route.request().url());
    if (u.hostname === '127.0.0.1' || u.protocol === 'blob:' || u.protocol === 'data:') return route.continue();
    blocked.push(route.request().url());
    return route.abort('blockedbyclient');
  });
  if (token) await ctx.addInitScript((t) => localStorage.setItem('glint.token', t), token);
  return ctx;
}

// Every answer of glintd to the page that was a 4xx or 5xx ("METHOD path -> status").
function refusals(page) {
  const list = [];
  page.on('response', (r) => {
    const u = new URL(r.url());
    if (u.hostname === '127.0.0.1' && r.status() >= 400) list.push(`${r.request().method()} ${u.pathname}${u.search} -> ${r.status()}`);
  });
  return list;
}

async function openPage(ctx, hash = '', onPage = () => {}) {
  const page = await ctx.newPage();
  onPage(page);
  page.on('pageerror', (e) => pageErrors.push(String(e)));
  page.on('console', (m) => { if (m.type() === 'error') pageErrors.push(`console: ${m.text()}`); });
  await page.goto(`${base}/${hash}`);
  await page.waitForSelector('body[data-ready=true]');
  return page;
}

// What the tablet shows (the viewport); `full` adds the whole page below it.
const shot = (page, name, full = false) => page.screenshot({ path: path.join(opts.artifacts, `${name}.png`), fullPage: full });
const api = async (method, p, token, body) => {
  const res = await fetch(`${base}/api/v1${p}`, {
    method, headers: { ...(token ? { Authorization: `Bearer ${token}` } : {}), ...(body ? { 'Content-Type': 'application/json' } : {}) },
    body: body ? JSON.stringify(body) : undefined,
  });
  return { status: res.status, json: await res.json().catch(() => null) };
};
const figure = async (page, id) => Number(await page.getAttribute(`#${id}`, 'data-value'));

before(async () => {
  await startDaemon();
  browser = await chromium.launch({
    executablePath: opts.chromium, headless: true,
    args: ['--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1', '--no-proxy-server', '--disable-background-networking',
      '--disable-component-update', '--disable-sync', '--no-first-run', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
  });
});

after(async () => {
  if (browser) await browser.close();
  await stopDaemon();
  fs.rmSync(dataDir, { recursive: true, force: true });
});

let sessionId = null;

test('the page is served by glintd from web/ and loads nothing from elsewhere', async () => {
  const ctx = await newContext({ width: 1280, height: 800 });
  const page = await openPage(ctx);
  const shader = await page.evaluate(async () => (await fetch('/shaders/phong.glsl')).text());
  assert.equal(shader, fs.readFileSync(path.join(root, 'core/gpu/shaders/phong.glsl'), 'utf8'),
    'web/shaders/phong.glsl must be core/gpu/shaders/phong.glsl');
  await shot(page, '01-empty-console');
  await ctx.close();
});

test("the page's GLSL Phong equals core/model/phong.h on sample values", async () => {
  const ref = JSON.parse(execFileSync(opts.phongReference, { encoding: 'utf8' }));
  assert.ok(ref.samples.length > 100);
  const ctx = await newContext({ width: 800, height: 600 });
  const page = await openPage(ctx);
  const got = await page.evaluate(async (samples) => (await import('/js/viewer.js')).phongProbe(samples), ref.samples);
  let worst = 0;
  ref.samples.forEach((s, i) => {
    const g = got[i];
    // Float rounding of the cosines (a few ulps) moves the lobe by shininess * lobe / (R.E) per unit.
    const cosTol = 4e-7;
    assert.ok(Math.abs(g.n_dot_l - s.n_dot_l) <= cosTol && Math.abs(g.r_dot_e - s.r_dot_e) <= cosTol, `sample ${i}: cosines`);
    const lobeTol = 1e-6 + 2e-4 * s.lobe + (s.r_dot_e > 0 ? s.shininess * s.lobe * cosTol / s.r_dot_e : 0);
    const valueTol = 1e-6 + 2e-4 * Math.abs(s.value) + s.light * (s.albedo * cosTol + s.ks * lobeTol);
    if (s.n_dot_l > 0) assert.ok(Math.abs(g.lobe - s.lobe) <= lobeTol, `sample ${i}: lobe ${g.lobe} vs ${s.lobe}`);
    assert.ok(Math.abs(g.value - s.value) <= valueTol, `sample ${i}: value ${g.value} vs ${s.value} (tol ${valueTol})`);
    worst = Math.max(worst, Math.abs(g.value - s.value) / Math.max(1e-6, Math.abs(s.value)));
  });
  // The edge cases give what the formula says, not just what C++ gives.
  const n = ref.samples.length;
  assert.equal(got[n - 6].value, 0, 'light behind the surface: 0');
  assert.ok(Math.abs(got[n - 5].value - ref.samples[n - 5].light * (0.5 * Math.SQRT1_2 + 1.0)) < 1e-5, 'mirror: full lobe');
  console.log(`phong parity: ${n} samples, worst relative difference ${worst.toExponential(2)}`);
  await ctx.close();
});

test('an operator creates a demo session and captures from the page', async () => {
  const ctx = await newContext({ width: 1280, height: 800 });
  let refused = [];
  const page = await openPage(ctx, '', (p) => { refused = refusals(p); });
  assert.equal(await page.isDisabled('#new-session'), true, 'no token: read-only');
  // Token entry.
  await page.click('#token-button');
  await page.fill('#token-input', OPERATOR);
  await page.click('#token-dialog button[value=save]');
  await page.waitForSelector('#role-state[data-role=operator]');
  // New session from the demo scene.
  await page.click('#new-session');
  await page.fill('#session-form input[name=name]', 'e2e demo');
  await shot(page, '02-new-session-dialog');
  await page.click('#session-create');
  await page.waitForFunction(() => document.querySelector('#session-select').selectedOptions[0]?.textContent.includes('e2e demo'));
  sessionId = await page.inputValue('#session-select');
  await page.waitForSelector('#stream-state[data-state=live]');
  await page.waitForFunction(() => !document.querySelector('#capture').disabled);

  const coverage = [], suggestions = [];
  const fitDone = async (n) => {
    await page.waitForFunction((k) => document.querySelectorAll('#photo-strip .thumb').length === k, n, { timeout: 60000 });
    // The fit of photo n is in, and the suggestion planned for it is shown.
    await page.waitForFunction((k) => document.querySelector('#fit-photos').dataset.fitted === String(k), n, { timeout: 60000 });
    const s = await api('GET', `/sessions/${sessionId}`);
    const plan = await api('GET', `/sessions/${sessionId}/suggestions`);
    await page.waitForFunction((pv) => Number(document.querySelector('#suggestion-list').dataset.planVersion) >= pv,
      plan.json.plan_version, { timeout: 60000 });
    await page.waitForFunction((v) => Math.abs(Number(document.querySelector('#coverage-figure').dataset.value) - v) < 1e-9,
      1 - s.json.coverage.area_fraction.none, { timeout: 30000 }).catch(() => {});
    coverage.push(await figure(page, 'coverage-figure'));
    suggestions.push(await page.$$eval('#suggestion-list li', (li) => li.map((x) => `${x.dataset.az},${x.dataset.el}`).join(';')));
  };

  // Photo 1 by the button, 2 by the keyboard, 3 from a light picked on the dome, the rest following the suggestion.
  await page.click('#capture');
  await fitDone(1);
  await shot(page, '03-first-photo');
  await page.keyboard.press('Space');
  await fitDone(2);
  const box = await page.locator('#dome').boundingBox();
  // Tap left of centre, half-way to the rim: the lamp to the left, elevation about 60 deg.
  const scale = Math.min(box.width, box.height) / 228;  // the dome's viewBox is 228 units, radius 100
  await page.mouse.click(box.x + box.width / 2 - 50 * scale, box.y + box.height / 2);
  const hint = await page.textContent('#capture-light');
  assert.match(hint, /picked on the dome/);
  await page.click('#capture');
  await fitDone(3);
  const photos = (await api('GET', `/sessions/${sessionId}/photos`)).json.photos;
  const picked = photos.find((p) => p.number === 2).light_dir_rti;
  assert.ok(picked[0] < -0.4 && Math.abs(picked[1]) < 0.1 && picked[2] > 0.8, `picked light ${picked}`);
  for (let n = 4; n <= opts.photos; ++n) {
    const want = (await api('GET', `/sessions/${sessionId}/suggestions`)).json.suggestions[0];
    await page.keyboard.press('c');
    await fitDone(n);
    if (want) {
      const got = (await api('GET', `/sessions/${sessionId}/photos`)).json.photos.find((p) => p.number === n - 1);
      const dot = got.light_dir_rti.reduce((a, x, i) => a + x * want.light_dir_rti[i], 0);
      assert.ok(dot > 0.9999, `photo ${n - 1} used suggestion 1 (${want.light_dir_rti} vs ${got.light_dir_rti})`);
    }
  }
  console.log(`coverage after each photo: ${coverage.map((c) => (100 * c).toFixed(1)).join(', ')} %`);
  assert.ok(coverage[coverage.length - 1] > coverage[0] + 0.02, `coverage rises: ${coverage}`);
  assert.ok(new Set(suggestions.filter((s) => s)).size >= 2, `the suggestion changes: ${suggestions.join(' | ')}`);
  const used = await page.$$eval('#dome .dome-used circle', (c) => c.length);
  assert.equal(used, opts.photos, 'every used light is on the dome');
  await shot(page, '04-console-landscape');
  await shot(page, '04-console-landscape-full', true);
  await page.setViewportSize({ width: 800, height: 1280 });
  await page.waitForFunction(() => window.innerWidth === 800 && window.innerHeight === 1280);
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));  // laid out and painted
  await shot(page, '05-console-portrait');
  await shot(page, '05-console-portrait-full', true);
  assert.ok(await page.evaluate(() => document.documentElement.scrollWidth <= window.innerWidth), 'portrait: nothing wider than the screen');
  // Everything at the touch size.
  for (const sel of ['#capture', '#remove-photo', '#new-session', '#token-button', '#download-ply'])
    assert.ok((await page.locator(sel).boundingBox()).height >= 56, `${sel} is a big touch target`);
  // "follow the fit" is ticked: the relight view loaded the model without a press.
  assert.equal(await page.isChecked('#relight-auto'), true);
  await page.waitForSelector('#relight[data-vertices]', { timeout: 30000 });
  // A normal session (token entry, a new session, captures, the align panel's reads):
  // no request of the page was refused (the role comes from GET /auth, not from probes).
  assert.deepEqual(refused, [], 'requests of the page answered 4xx/5xx');
  await ctx.close();
});

test('an operator creates a session from an uploaded mesh and camera; bad files are refused by name', async () => {
  const mesh = Buffer.from(await (await fetch(`${base}/api/v1/sessions/${sessionId}/mesh`)).arrayBuffer());
  const camera = (await api('GET', `/sessions/${sessionId}/camera`)).json;
  const ctx = await newContext({ width: 1280, height: 800 }, OPERATOR);
  const page = await openPage(ctx, `#session=${sessionId}`);
  await page.waitForSelector('#role-state[data-role=operator]');
  await page.click('#new-session');
  await page.fill('#session-form input[name=name]', 'e2e upload');
  await page.check('#session-form input[value=upload]');
  await page.setInputFiles('#session-form input[name=mesh]', { name: 'object.ply', mimeType: 'application/octet-stream', buffer: mesh });
  // A camera file that is not JSON, then one with an unknown key: each refused, saying what is wrong.
  await page.setInputFiles('#session-form input[name=camera]', { name: 'camera.json', mimeType: 'application/json', buffer: Buffer.from('{"model": "pinhole",') });
  await page.click('#session-create');
  await page.waitForFunction(() => /camera\.json: not valid JSON/.test(document.querySelector('#session-error').textContent));
  await page.setInputFiles('#session-form input[name=camera]', { name: 'camera.json', mimeType: 'application/json',
    buffer: Buffer.from(JSON.stringify({ ...camera, focal: 3 })) });
  await page.click('#session-create');
  await page.waitForFunction(() => /focal/.test(document.querySelector('#session-error').textContent));
  await page.setInputFiles('#session-form input[name=camera]', { name: 'camera.json', mimeType: 'application/json', buffer: Buffer.from(JSON.stringify(camera)) });
  await page.click('#session-create');
  await page.waitForFunction(() => document.querySelector('#session-select').selectedOptions[0]?.textContent.includes('e2e upload'));
  const id = await page.inputValue('#session-select');
  const s = (await api('GET', `/sessions/${id}`)).json;
  assert.equal(s.source, 'upload');
  assert.equal(s.state, 'ready');
  assert.equal(s.mesh.vertices, (await api('GET', `/sessions/${sessionId}`)).json.mesh.vertices);
  await page.waitForFunction(() => !document.querySelector('#capture').disabled);
  await page.click('#capture');
  await page.waitForFunction(() => document.querySelector('#fit-photos').dataset.fitted === '1', null, { timeout: 60000 });
  await ctx.close();
});

test('the live view previews under the next light without storing, and viewers see the last frame', async () => {
  const ctx = await newContext({ width: 1280, height: 800 }, OPERATOR);
  const page = await openPage(ctx, `#session=${sessionId}`);
  await page.waitForSelector('#role-state[data-role=operator]');
  await page.waitForFunction(() => !document.querySelector('#capture').disabled);
  const before = (await api('GET', `/sessions/${sessionId}/photos`)).json.photos.length;
  await page.click('#view-live');
  await page.waitForFunction(() => /preview under .* not stored/.test(document.querySelector('#frame-meta').textContent), null, { timeout: 30000 });
  const first = Number(await page.getAttribute('#frame-image', 'data-frame-id'));
  await page.waitForFunction((f) => Number(document.querySelector('#frame-image').dataset.frameId) > f, first, { timeout: 30000 });
  await shot(page, '05b-live-preview');
  assert.equal((await api('GET', `/sessions/${sessionId}/photos`)).json.photos.length, before, 'previews are never stored');
  // A viewer's live view: the camera's last frame, no preview (that needs an operator).
  const vctx = await newContext({ width: 1280, height: 800 });
  const vpage = await openPage(vctx, `#session=${sessionId}`);
  await vpage.click('#view-live');
  await vpage.waitForFunction(() => /the camera's last frame/.test(document.querySelector('#frame-meta').textContent), null, { timeout: 30000 });
  await vctx.close();
  await page.click('#view-photo');
  await page.waitForFunction(() => document.querySelector('#frame-title').textContent === 'Last photo');
  await ctx.close();
});

test('a bad photo is marked and removed, and the fit goes on without it', async () => {
  const ctx = await newContext({ width: 1280, height: 800 }, OPERATOR);
  const page = await openPage(ctx, `#session=${sessionId}`);
  await page.waitForSelector('#role-state[data-role=operator]');
  await page.waitForFunction((k) => document.querySelectorAll('#photo-strip .thumb').length === k, opts.photos);
  await page.click('#photo-strip .thumb[data-number="1"]');
  await page.waitForFunction(() => document.querySelector('#frame-meta').textContent.startsWith('#1 '));
  await page.click('#remove-photo');
  await shot(page, '06-remove-confirm');
  await page.click('#confirm-ok');
  await page.waitForFunction((k) => document.querySelectorAll('#photo-strip .thumb').length === k, opts.photos - 1);
  const photos = (await api('GET', `/sessions/${sessionId}/photos`)).json.photos.map((p) => p.number);
  assert.ok(!photos.includes(1) && photos.length === opts.photos - 1, `photo 1 removed: ${photos}`);
  await page.waitForFunction((k) => document.querySelector('#fit-photos').dataset.fitted === String(k), opts.photos - 1, { timeout: 60000 });
  // The dome redraws from its own lights request, which may land after the fit counter.
  await page.waitForFunction((k) => document.querySelectorAll('#dome .dome-used circle').length === k, opts.photos - 1,
    { timeout: 30000 }).catch(() => {});
  assert.equal(await page.$$eval('#dome .dome-used circle', (c) => c.length), opts.photos - 1);
  await ctx.close();
});

test("a bracketed capture's caption shows the clipping of the fit's samples and the bracket", async () => {
  // The demo scene here does not clip (no saturation effect), so the session brackets always.
  const created = await api('POST', '/sessions', OPERATOR, { source: 'demo', id: 'hdr-e2e', hdr: { policy: 'always' } });
  assert.equal(created.status, 201, JSON.stringify(created.json));
  const shot1 = await api('POST', '/sessions/hdr-e2e/capture?wait=fit', OPERATOR, { light_dir_rti: [0.1, 0.1, 1.0] });
  assert.equal(shot1.status, 201, JSON.stringify(shot1.json));
  const b = shot1.json.photo.bracket;
  assert.ok(b.frames.length >= 2, JSON.stringify(b));
  const ctx = await newContext({ width: 1280, height: 800 }, OPERATOR);
  const page = await openPage(ctx, '#session=hdr-e2e');
  await page.waitForFunction(() => document.querySelectorAll('#photo-strip .thumb').length === 1);
  await page.click(`#photo-strip .thumb[data-number="${shot1.json.photo.number}"]`);
  await page.waitForFunction((n) => document.querySelector('#frame-meta').textContent.includes(`after a ${n}-frame bracket`),
    b.frames.length);
  const meta = await page.textContent('#frame-meta');
  const pct = (x) => `${(100 * x).toFixed(2)}%`;
  assert.ok(meta.includes(`clipped ${pct(b.frames[b.base_index].clipped_fraction)} → ${pct(b.merged_clipped_fraction)}`), meta);
  assert.ok(meta.includes(b.frames.map((f) => `${Math.round(f.exposure_us)}`).join('/')), meta);
  assert.ok(meta.includes('32-bit'), meta);
  await shot(page, '06b-bracket-caption');
  await ctx.close();
});

test('the fitted model downloads as PLY and JSON, and relights in WebGL', async () => {
  const ctx = await newContext({ width: 1280, height: 800 }, OPERATOR);
  const page = await openPage(ctx, `#session=${sessionId}`);
  await page.waitForSelector('#download-ply:not(.disabled)');
  const session = (await api('GET', `/sessions/${sessionId}`)).json;
  for (const [sel, file] of [['#download-ply', 'model.ply'], ['#download-json', 'model.json']]) {
    const [dl] = await Promise.all([page.waitForEvent('download'), page.click(sel)]);
    const to = path.join(opts.artifacts, file);
    await dl.saveAs(to);
    const bytes = fs.readFileSync(to);
    if (file.endsWith('.ply')) {
      assert.equal(bytes.subarray(0, 4).toString(), 'ply\n');
      const header = parsePlyHeader(new Uint8Array(bytes));
      const vertex = header.elements.find((e) => e.name === 'vertex');
      assert.equal(vertex.count, session.mesh.vertices, 'PLY vertex count = the mesh');
      const ply = parsePly(bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.length));
      for (const p of ['kd', 'ks', 'shininess', 'coverage', 'determined']) assert.ok(ply.columns[p], `PLY has ${p}`);
      assert.equal(ply.indices.length, 3 * session.mesh.faces, 'PLY faces = the mesh');
      assert.ok([...ply.columns.kd].some((v) => v > 0.1), 'some albedo was fitted');
    } else {
      const j = JSON.parse(bytes.toString());
      assert.equal(j.num_vertices, session.mesh.vertices);
    }
  }
  await page.click('#relight-load');
  await page.waitForSelector('#relight[data-vertices]', { timeout: 30000 });
  const canvas = page.locator('#relight');
  await canvas.scrollIntoViewIfNeeded();
  const stats = () => page.evaluate(() => {
    const c = document.querySelector('#relight');
    const gl = c.getContext('webgl2');
    const px = new Uint8Array(c.width * c.height * 4);
    gl.readPixels(0, 0, c.width, c.height, gl.RGBA, gl.UNSIGNED_BYTE, px);
    let lit = 0, sumLeft = 0, sumRight = 0;
    for (let y = 0; y < c.height; ++y)
      for (let x = 0; x < c.width; ++x) {
        const i = 4 * (y * c.width + x), v = px[i] + px[i + 1] + px[i + 2];
        if (v > 90) ++lit;
        if (x < c.width / 2) sumLeft += v; else sumRight += v;
      }
    return { lit: lit / (c.width * c.height), sumLeft, sumRight };
  });
  const b = await canvas.boundingBox();
  await page.mouse.move(b.x + b.width * 0.1, b.y + b.height * 0.5);
  await page.mouse.down();
  await page.mouse.move(b.x + b.width * 0.12, b.y + b.height * 0.5);
  await page.mouse.up();
  const left = await stats();
  await shot(page, '07-relight-left');
  await page.mouse.move(b.x + b.width * 0.9, b.y + b.height * 0.5);
  await page.mouse.down();
  await page.mouse.move(b.x + b.width * 0.88, b.y + b.height * 0.5);
  await page.mouse.up();
  const right = await stats();
  await canvas.screenshot({ path: path.join(opts.artifacts, '08-relight-right.png') });
  assert.ok(left.lit > 0.05, `the model is drawn (${left.lit})`);
  assert.ok(left.sumLeft > left.sumRight && right.sumRight > right.sumLeft,
    `moving the light moves the shading (${JSON.stringify({ left, right })})`);
  await ctx.close();
});

test('the read-only view shows everything and refuses capture', async () => {
  const ctx = await newContext({ width: 1280, height: 800 });
  const page = await openPage(ctx, `#session=${sessionId}`);
  await page.waitForFunction((k) => document.querySelectorAll('#photo-strip .thumb').length === k, opts.photos - 1);
  await page.waitForSelector('#coverage-image[src]');
  assert.equal(await page.textContent('#role-state'), 'read-only');
  for (const sel of ['#capture', '#new-session', '#remove-photo', '#use-suggestion', '#align-run', '#align-adopt'])
    assert.equal(await page.isDisabled(sel), true, `${sel} disabled`);
  // Space is the capture key: the console takes it (its handler runs and marks the
  // event handled) and sends no capture. Its capture sends the request while the key
  // is handled, so a listener added after the console's sees any capture request.
  await page.evaluate(() => {
    window.glintCaptureRequests = 0;
    const fetch0 = window.fetch;
    window.fetch = (input, init) => {
      if (/\/capture$/.test(String(input))) ++window.glintCaptureRequests;
      return fetch0(input, init);
    };
    document.addEventListener('keydown', (e) => {
      if (e.key === ' ') window.glintSpace = { handled: e.defaultPrevented, captureRequests: window.glintCaptureRequests };
    });
  });
  await page.keyboard.press('Space');
  const space = await (await page.waitForFunction(() => window.glintSpace)).jsonValue();
  assert.equal(space.handled, true, 'the console took the capture key');
  assert.equal(space.captureRequests, 0, 'the read-only console sent no capture');
  // The server refuses too, without a token and with a viewer's.
  const none = await page.evaluate(async (id) => (await fetch(`/api/v1/sessions/${id}/capture`, {
    method: 'POST', headers: { 'Content-Type': 'application/json' }, body: '{"light_dir_rti": [0, 0, 1]}' })).status, sessionId);
  assert.equal(none, 401);
  assert.equal((await api('POST', `/sessions/${sessionId}/capture`, VIEWER, { light_dir_rti: [0, 0, 1] })).status, 403);
  assert.equal((await api('GET', `/sessions/${sessionId}/photos`)).json.photos.length, opts.photos - 1, 'nothing was captured');
  assert.equal((await api('POST', `/sessions/${sessionId}/align`, VIEWER, { pairs: [], photo: 0 })).status, 403, 'viewers cannot align');
  await shot(page, '09-read-only');
  // A viewer's token: still read-only, and said so.
  const vctx = await newContext({ width: 800, height: 1280 }, VIEWER);
  const vpage = await openPage(vctx, `#session=${sessionId}`);
  await vpage.waitForSelector('#role-state[data-role=viewer]');
  assert.equal(await vpage.isDisabled('#capture'), true);
  await vctx.close();
  await ctx.close();
});

test('the live stream reconnects after the daemon restarts, and the session is still there', async () => {
  const ctx = await newContext({ width: 1280, height: 800 }, OPERATOR);
  const page = await openPage(ctx, `#session=${sessionId}`);
  await page.waitForSelector('#stream-state[data-state=live]');
  const keep = port;
  await stopDaemon();
  await page.waitForSelector('#stream-state[data-state=reconnecting]', { timeout: 15000 });
  await page.waitForSelector('#problems .problem[data-key=stream]');
  await shot(page, '10-reconnecting');
  await startDaemon(keep);
  await page.waitForSelector('#stream-state[data-state=live]', { timeout: 30000 });
  await page.waitForFunction(() => !document.querySelector('#problems .problem[data-key=stream]'));
  // Every photo is back (replayed from disk), then capture goes on.
  await page.waitForFunction((k) => document.querySelectorAll('#photo-strip .thumb').length === k &&
    document.querySelector('#fit-photos').dataset.fitted === String(k), opts.photos - 1, { timeout: 60000 });
  await page.waitForFunction(() => !document.querySelector('#capture').disabled, null, { timeout: 60000 });
  await page.click('#capture');
  // The new daemon's events reach the page (its fit of the new photo arrives only by the stream).
  await page.waitForFunction((k) => document.querySelectorAll('#photo-strip .thumb').length === k &&
    document.querySelector('#fit-photos').dataset.fitted === String(k), opts.photos, { timeout: 60000 });
  await ctx.close();
});

test('an operator aligns the mesh to a photo by clicked pairs, sees the overlay and adopts the camera', async () => {
  const ctx = await newContext({ width: 1280, height: 800 }, OPERATOR);
  const page = await openPage(ctx, `#session=${sessionId}`);
  await page.waitForSelector('#role-state[data-role=operator]');
  await page.waitForFunction(() => document.querySelector('#align-view').naturalWidth > 0 &&
    document.querySelector('#align-photo').naturalWidth > 0, null, { timeout: 30000 });
  const [W, H] = await page.$eval('#align-view', (i) => [i.naturalWidth, i.naturalHeight]);
  // Points spread over the object; the demo session's camera took the photos, so each
  // picked vertex lies at the same pixel in the photo: clicked 0.4 px off, the last
  // one 30 px off (a wrong click). Clicks go to the images (Playwright scrolls them
  // into view and checks nothing covers them), at positions in CSS pixels.
  const targets = [[0.35, 0.35], [0.65, 0.35], [0.5, 0.5], [0.35, 0.65], [0.65, 0.65], [0.5, 0.27], [0.27, 0.5], [0.72, 0.52]];
  for (let i = 0; i < targets.length; ++i) {
    const view = await page.locator('#align-view').boundingBox();
    await page.locator('#align-view').click({ position: { x: targets[i][0] * view.width, y: targets[i][1] * view.height } });
    await page.waitForSelector('#align-view-box .align-marker.pending', { timeout: 15000 }).catch(async (e) => {
      throw new Error(`no vertex picked at ${targets[i]}: ${await page.textContent('#toast')} (${e.message})`);
    });
    const px = (await page.getAttribute('#align-view-box .align-marker.pending', 'data-pixel')).split(',').map(Number);
    const off = i === targets.length - 1 ? 30 : 0.4;
    const photo = await page.locator('#align-photo').boundingBox();
    await page.locator('#align-photo').click({ position: { x: (px[0] + 0.5 + off) / W * photo.width, y: (px[1] + 0.5) / H * photo.height } });
    await page.waitForFunction((k) => document.querySelectorAll('#align-pairs li').length === k, i + 1);
  }
  assert.equal(await page.isDisabled('#align-adopt'), true, 'nothing to adopt before an alignment');
  await page.click('#align-run');
  // The clicks' camera and residuals come at once: the wrong click stands out.
  await page.waitForSelector('#align-pairs li.outlier', { timeout: 30000 });
  const flagged = await page.$$eval('#align-pairs li', (li) => li.map((x) => x.classList.contains('outlier')));
  assert.deepEqual(flagged, targets.map((_, i) => i === targets.length - 1), 'only the wrong click is flagged');
  await page.waitForSelector('#align-overlay-box:not([hidden])', { timeout: 60000 });
  await page.waitForFunction(() => document.querySelector('#align-status').dataset.state === 'done', null, { timeout: 240000 });
  await page.waitForFunction(() => document.querySelector('#align-overlay-box').dataset.state === 'done' &&
    document.querySelector('#align-overlay').naturalWidth > 0, null, { timeout: 60000 });
  const job = (await api('GET', `/sessions/${sessionId}/align`)).json.align;
  assert.equal(job.state, 'done');
  for (const [i, p] of job.pairs.entries()) {
    if (i === targets.length - 1) assert.ok(p.outlier && p.residual_final_px > 20, `pair ${i}: ${JSON.stringify(p)}`);
    else assert.ok(!p.outlier && p.residual_final_px < 2, `pair ${i} residual ${p.residual_final_px} px`);
  }
  assert.ok(job.reprojection_rms_px.final < 1.5, `pairs RMS ${job.reprojection_rms_px.final}`);
  assert.match(await page.textContent('#align-pairs li:first-child'), /final \d+\.\d\d px/);
  // The overlay shows the mesh's edges (green) over the photo.
  const green = await page.$eval('#align-overlay', (img) => {
    const c = document.createElement('canvas');
    c.width = img.naturalWidth; c.height = img.naturalHeight;
    const g = c.getContext('2d');
    g.drawImage(img, 0, 0);
    const d = g.getImageData(0, 0, c.width, c.height).data;
    let n = 0;
    for (let i = 0; i < d.length; i += 4) n += d[i] === 0 && d[i + 1] === 255 && d[i + 2] === 0;
    return n;
  });
  assert.ok(green > 300, `edge pixels in the overlay: ${green}`);
  console.log(`alignment: ${job.seconds.toFixed(1)} s on ${job.renderer}, pairs RMS ${job.reprojection_rms_px.clicks.toFixed(2)} -> ${job.reprojection_rms_px.final.toFixed(2)} px`);
  await shot(page, '12-align-overlay');
  await page.locator('#panel-align').screenshot({ path: path.join(opts.artifacts, '12-align-panel.png') });
  // Adopt: the aligned camera becomes the session's and the photos are refitted.
  await page.click('#align-adopt');
  await page.waitForFunction(() => document.querySelector('#align-status').dataset.state === 'adopted', null, { timeout: 30000 });
  const camera = (await api('GET', `/sessions/${sessionId}/camera`)).json;
  assert.deepEqual(camera, job.camera);
  const deadline = Date.now() + 120000;
  let s;
  do {
    s = (await api('GET', `/sessions/${sessionId}`)).json;
    if (s.state === 'ready' && s.fit && s.fit.num_photos === s.num_photos && s.fit.queue_depth === 0) break;
    await new Promise((r) => setTimeout(r, 200));
  } while (Date.now() < deadline);
  assert.equal(s.state, 'ready');
  assert.equal(s.alignment.alignment_id, job.id);
  assert.equal(s.fit.num_photos, s.num_photos, 'every photo refitted with the adopted camera');
  await ctx.close();
});

test('a full disk is shown as a storage problem, and the photo is refused whole', async () => {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'glint-web-e2e-full-'));
  // The daemon keeps ~9.5 TB free: every photo is refused with 507, as on a full disk.
  const full = await spawnDaemon({ dir, extra: ['--min-free-mb', '9000000'], logName: 'glintd-full-disk.log' });
  try {
    const fullBase = `http://127.0.0.1:${full.port}`;
    const created = await fetch(`${fullBase}/api/v1/sessions`, { method: 'POST',
      headers: { Authorization: `Bearer ${OPERATOR}`, 'Content-Type': 'application/json' }, body: '{"source": "demo", "name": "full disk"}' });
    assert.equal(created.status, 201);
    const id = (await created.json()).id;
    const ctx = await newContext({ width: 1280, height: 800 }, OPERATOR);
    const page = await ctx.newPage();
    page.on('pageerror', (e) => pageErrors.push(String(e)));
    await page.goto(`${fullBase}/#session=${id}`);
    await page.waitForSelector('body[data-ready=true]');
    await page.waitForFunction(() => !document.querySelector('#capture').disabled);
    await page.click('#capture');
    await page.waitForSelector('#problems .problem[data-key=storage]');
    assert.match(await page.textContent('#problems .problem[data-key=storage]'), /disk full.*nothing of this photo was stored/);
    assert.equal(await page.$$eval('#photo-strip .thumb', (t) => t.length), 0);
    const photos = await (await fetch(`${fullBase}/api/v1/sessions/${id}/photos`)).json();
    assert.equal(photos.photos.length, 0);
    await shot(page, '11-storage-problem');
    await ctx.close();
  } finally {
    await killDaemon(full.proc);
    fs.rmSync(dir, { recursive: true, force: true });
  }
});

test('with read_requires_token, a browser EventSource reads the stream with a ticket', async () => {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'glint-web-e2e-closed-'));
  const closed = await spawnDaemon({ dir, extra: ['--read-requires-token'], logName: 'glintd-closed.log' });
  try {
    const b = `http://127.0.0.1:${closed.port}`;
    const call = async (method, p, token, body) => {
      const res = await fetch(`${b}/api/v1${p}`, {
        method, headers: { ...(token ? { Authorization: `Bearer ${token}` } : {}), 'Content-Type': 'application/json' },
        body: body ? JSON.stringify(body) : undefined,
      });
      return { status: res.status, json: await res.json().catch(() => null) };
    };
    assert.equal((await call('POST', '/sessions', OPERATOR, { source: 'demo', id: 'closed' })).status, 201);
    const ctx = await newContext({ width: 800, height: 600 });
    const page = await ctx.newPage();
    page.on('pageerror', (e) => pageErrors.push(String(e)));
    await page.goto(`${b}/api/v1/health`);
    // Without a ticket the stream is refused (EventSource gives up on a 401).
    const without = await page.evaluate(() => new Promise((resolve) => {
      const es = new EventSource('/api/v1/sessions/closed/events');
      es.onopen = () => { es.close(); resolve('open'); };
      es.onerror = () => { const st = es.readyState; es.close(); resolve(st === EventSource.CLOSED ? 'refused' : 'retrying'); };
    }));
    assert.equal(without, 'refused');
    // With one (fetched with the viewer's token), it opens and delivers a photo_stored event.
    const got = page.evaluate(async (token) => {
      const t = await (await fetch('/api/v1/sessions/closed/events/ticket',
        { method: 'POST', headers: { Authorization: `Bearer ${token}` } })).json();
      return await new Promise((resolve, reject) => {
        const es = new EventSource(t.events);
        const timer = setTimeout(() => { es.close(); reject(new Error('no photo_stored event')); }, 60000);
        es.addEventListener('photo_stored', (e) => { clearTimeout(timer); es.close(); resolve(JSON.parse(e.data)); });
        es.onopen = () => { window.__streamOpen = true; };
      });
    }, VIEWER);
    await page.waitForFunction(() => window.__streamOpen === true, null, { timeout: 30000 });
    assert.equal((await call('POST', '/sessions/closed/capture', OPERATOR, { light_dir_rti: [0, 0, 1] })).status, 201);
    const stored = await got;
    assert.equal(stored.number, 0, JSON.stringify(stored));
    assert.equal(stored.session, 'closed');
    await ctx.close();
  } finally {
    await killDaemon(closed.proc);
    fs.rmSync(dir, { recursive: true, force: true });
  }
});

test('the page made no request outside 127.0.0.1 and threw no error', () => {
  assert.deepEqual(blocked, []);
  assert.deepEqual(pageErrors.filter((e) => !/Failed to load resource|net::ERR_/.test(e)), []);
});
