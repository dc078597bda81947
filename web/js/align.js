// The align panel: click a point on the mesh (the daemon names the vertex under it,
// GET .../align/pick on its view .../align/view.png), then the same point in the
// photo; the pairs are listed with their residuals (a likely wrong click in red);
// Align posts them (POST .../align: the clicks' camera and residuals at once, the
// refinement as a background job followed through the event stream); the overlay
// shows the mesh's edges over the photo; Adopt makes the aligned camera the session's
// (POST .../align/adopt: stored, the photos refitted with it).

const $ = (id) => document.getElementById(id);

function fmtPx(v) { return Number.isFinite(v) ? v.toFixed(2) : '–'; }

// Photo pixel (integer = pixel centre) of a pointer event on an <img> shown scaled.
function eventPixel(img, e) {
  const r = img.getBoundingClientRect();
  return [(e.clientX - r.left) / r.width * img.naturalWidth - 0.5,
    (e.clientY - r.top) / r.height * img.naturalHeight - 0.5];
}

// A numbered marker at a pixel of an image box (positioned in % so it follows resizing).
function marker(box, img, pixel, label, kind) {
  const m = document.createElement('span');
  m.className = `align-marker ${kind}`;
  m.textContent = label;
  m.style.left = `${(pixel[0] + 0.5) / img.naturalWidth * 100}%`;
  m.style.top = `${(pixel[1] + 0.5) / img.naturalHeight * 100}%`;
  m.dataset.pixel = `${pixel[0]},${pixel[1]}`;
  box.appendChild(m);
  return m;
}

export class AlignPanel {
  // hooks: canChange() -> bool, toast(text, kind), reportError(what, e), photos() -> records,
  // selectedPhoto() -> number | null, onAdopted()
  constructor(api, hooks) {
    this.api = api;
    this.hooks = hooks;
    this.id = null;
    this.pairs = [];        // {vertex, pixel: [x, y] in the photo, viewPixel: [x, y] in the mesh view}
    this.pending = null;    // a picked vertex waiting for its photo pixel
    this.photo = null;      // the photo number the pairs are clicked on
    this.job = null;        // the latest alignment (GET .../align)
    this.urls = {};
    $('align-view').addEventListener('click', (e) => this.pickOnMesh(e));
    $('align-photo').addEventListener('click', (e) => this.clickOnPhoto(e));
    $('align-run').addEventListener('click', () => this.run());
    $('align-clear').addEventListener('click', () => { this.pairs = []; this.pending = null; this.render(); });
    $('align-adopt').addEventListener('click', () => this.adopt());
    $('align-photo-select').addEventListener('change', (e) => this.setPhoto(Number(e.target.value)));
  }

  setUrl(key, img, url) {
    if (this.urls[key]) URL.revokeObjectURL(this.urls[key]);
    this.urls[key] = url;
    if (url) img.src = url; else img.removeAttribute('src');
  }

  // A new session (or none): everything starts over.
  open(id) {
    this.id = id;
    this.pairs = [];
    this.pending = null;
    this.job = null;
    this.photo = null;
    this.viewLoaded = false;
    for (const [key, img] of [['overlay', $('align-overlay')], ['view', $('align-view')], ['photo', $('align-photo')]])
      this.setUrl(key, img, null);
    $('align-overlay-box').hidden = true;
    $('align-view-empty').hidden = false;
    $('align-photo-empty').hidden = false;
    $('align-status').textContent = '';
    this.render();
  }

  // The session's object was (re)read: the mesh view once there is a mesh, and the
  // latest alignment.
  async sessionLoaded(session) {
    const id = this.id;
    if (!id || !session || !session.mesh || !session.camera || this.viewLoaded) return;
    this.viewLoaded = true;
    await this.loadView();
    try {
      const j = await this.api.get(`/sessions/${id}/align`);  // "align": null before the first
      if (id !== this.id || this.job || !j.align) return;
      this.job = j.align;
      this.showJob();
    } catch (e) {
      this.hooks.reportError('Alignment', e);
    }
  }

  async loadView() {
    if (!this.id) return;
    try {
      const url = await this.api.blobUrl(`/sessions/${this.id}/align/view.png?camera=session`);
      this.setUrl('view', $('align-view'), url);
      $('align-view-empty').hidden = true;
    } catch (e) {
      this.hooks.reportError('Mesh view', e);
    }
  }

  // The photo list changed: keep the chosen photo, else take the selected or the last one.
  photosChanged() {
    if (!this.id) return;
    const photos = this.hooks.photos();
    const sel = $('align-photo-select');
    sel.replaceChildren(...photos.map((p) => {
      const o = document.createElement('option');
      o.value = p.number;
      o.textContent = `photo #${p.number}`;
      return o;
    }));
    if (!photos.length) { this.photo = null; this.render(); return; }
    if (this.photo === null || !photos.some((p) => p.number === this.photo)) {
      const s = this.hooks.selectedPhoto();
      this.setPhoto(s !== null && photos.some((p) => p.number === s) ? s : photos[photos.length - 1].number);
    } else {
      sel.value = String(this.photo);
    }
  }

  async setPhoto(number) {
    if (this.photo !== number && this.pairs.length) this.pairs = [];  // pixels belong to one photo
    this.photo = number;
    $('align-photo-select').value = String(number);
    try {
      const url = await this.api.blobUrl(`/sessions/${this.id}/photos/${number}/image?format=png`);
      if (this.photo !== number) return;
      this.setUrl('photo', $('align-photo'), url);
      $('align-photo-empty').hidden = true;
    } catch (e) {
      this.hooks.reportError(`Photo ${number}`, e);
    }
    this.render();
  }

  async pickOnMesh(e) {
    const img = $('align-view');
    if (!this.id || !img.naturalWidth) return;
    const [x, y] = eventPixel(img, e);
    try {
      const p = await this.api.get(`/sessions/${this.id}/align/pick?camera=session&x=${x.toFixed(2)}&y=${y.toFixed(2)}`);
      if (p.vertex === null) { this.hooks.toast('No surface there: tap on the mesh', 'error'); return; }
      if (this.pairs.some((q) => q.vertex === p.vertex)) { this.hooks.toast(`Vertex ${p.vertex} is already paired`, 'error'); return; }
      this.pending = { vertex: p.vertex, viewPixel: p.pixel };
      this.render();
    } catch (err) {
      this.hooks.reportError('Pick', err);
    }
  }

  clickOnPhoto(e) {
    const img = $('align-photo');
    if (!this.pending || !img.naturalWidth) return;
    this.pairs.push({ ...this.pending, pixel: eventPixel(img, e) });
    this.pending = null;
    this.job = null;  // the residuals shown belong to the previous pairs
    this.render();
  }

  removePair(i) {
    this.pairs.splice(i, 1);
    this.job = null;
    this.render();
  }

  async run() {
    if (!this.hooks.canChange() || this.photo === null) return;
    const body = { pairs: this.pairs.map((p) => ({ vertex: p.vertex, pixel: p.pixel })), photo: this.photo };
    $('align-run').disabled = true;
    try {
      const j = await this.api.json('POST', `/sessions/${this.id}/align`, body);
      this.job = j.align;
      this.showJob();
    } catch (e) {
      $('align-status').textContent = e.message;
      $('align-status').dataset.state = 'error';
      this.hooks.reportError('Align', e);
    }
    this.render();
  }

  async adopt() {
    if (!this.job || this.job.state !== 'done') return;
    $('align-adopt').disabled = true;
    try {
      await this.api.json('POST', `/sessions/${this.id}/align/adopt`, { id: this.job.id });
      this.hooks.toast(`Camera adopted: the ${this.hooks.photos().length} photos are refitted with it`);
      $('align-status').textContent = `alignment ${this.job.id} adopted as the session's camera`;
      $('align-status').dataset.state = 'adopted';
      this.hooks.onAdopted();
      await this.loadView();
    } catch (e) {
      this.hooks.reportError('Adopt', e);
    }
    this.render();
  }

  // align_* events of the session's stream.
  onEvent(type, data) {
    if (!this.job || data.id !== this.job.id) {
      if (type === 'align_started') { this.job = data; this.showJob(); this.render(); }
      return;
    }
    if (type === 'align_progress') {
      this.job.progress = data;
      this.showStatus();
    } else if (type === 'align_done' || type === 'align_failed' || type === 'align_cancelled') {
      this.job = data;
      this.showJob();
      this.render();
    }
  }

  showStatus() {
    const j = this.job, st = $('align-status');
    if (!j) { st.textContent = ''; st.dataset.state = ''; return; }
    st.dataset.state = j.state;
    const clicks = `clicks: RMS ${fmtPx(j.reprojection_rms_px.clicks)} px, held out ${fmtPx(j.held_out_rms_px)} px`;
    if (j.state === 'queued' || j.state === 'running') {
      const p = j.progress || {};
      st.textContent = `alignment ${j.id} ${j.state}: level ${(p.level || 0) + 1} of ${p.levels || '?'}, ` +
        `${p.evaluations || 0} of ≤ ${p.max_evaluations || '?'} renders · ${clicks}`;
    } else if (j.state === 'done') {
      st.textContent = `alignment ${j.id} done in ${j.seconds.toFixed(1)} s (${j.renderer}): pairs RMS ` +
        `${fmtPx(j.reprojection_rms_px.final)} px, MI ${j.mutual_information.clicks.toFixed(3)} → ` +
        `${j.mutual_information.final.toFixed(3)} · ${clicks}`;
    } else {
      st.textContent = `alignment ${j.id} ${j.state}${j.error ? `: ${j.error}` : ''}`;
    }
  }

  async showJob() {
    this.showStatus();
    const j = this.job;
    if (!j || !this.id) return;
    // Residuals of the pairs as the daemon saw them (same order as sent).
    if (j.pairs.length === this.pairs.length) {
      j.pairs.forEach((r, i) => { if (this.pairs[i].vertex === r.vertex) this.pairs[i].residual = r; });
    } else if (!this.pairs.length) {
      this.pairs = j.pairs.map((r) => ({ vertex: r.vertex, pixel: r.pixel, viewPixel: null, residual: r }));
    }
    if (j.state === 'done' || j.state === 'queued' || j.state === 'running') {
      try {
        const url = await this.api.blobUrl(`/sessions/${this.id}/align/overlay.png`);
        if (this.job !== j) { URL.revokeObjectURL(url); return; }
        this.setUrl('overlay', $('align-overlay'), url);
        $('align-overlay-box').hidden = false;
        $('align-overlay-box').dataset.state = j.state;
      } catch (e) {
        this.hooks.reportError('Overlay', e);
      }
    }
    this.render();
  }

  render() {
    const op = this.hooks.canChange();
    const list = $('align-pairs');
    list.replaceChildren(...this.pairs.map((p, i) => {
      const li = document.createElement('li');
      const r = p.residual;
      li.dataset.vertex = p.vertex;
      if (r && r.outlier) li.classList.add('outlier');
      const text = document.createElement('span');
      text.textContent = `vertex ${p.vertex} → (${p.pixel[0].toFixed(1)}, ${p.pixel[1].toFixed(1)})` +
        (r ? ` · residual ${fmtPx(r.residual_clicks_px)} px, left out ${fmtPx(r.loo_residual_px)} px` +
          (r.residual_final_px !== null ? `, final ${fmtPx(r.residual_final_px)} px` : '') +
          (r.outlier ? ' · likely wrong click (left out)' : '') : '');
      const b = document.createElement('button');
      b.className = 'secondary small';
      b.textContent = 'Remove';
      b.disabled = !op;
      b.addEventListener('click', () => this.removePair(i));
      li.append(text, b);
      return li;
    }));
    // Markers: paired points on both images, the pending vertex on the mesh.
    const viewBox = $('align-view-box'), photoBox = $('align-photo-box');
    for (const m of document.querySelectorAll('.align-marker')) m.remove();
    const view = $('align-view'), photo = $('align-photo');
    this.pairs.forEach((p, i) => {
      if (view.naturalWidth && p.viewPixel) marker(viewBox, view, p.viewPixel, i + 1, 'paired');
      if (photo.naturalWidth) marker(photoBox, photo, p.pixel, i + 1, p.residual && p.residual.outlier ? 'outlier' : 'paired');
    });
    if (this.pending && view.naturalWidth) marker(viewBox, view, this.pending.viewPixel, this.pairs.length + 1, 'pending');
    $('align-hint').textContent = !this.id ? '' : this.pending
      ? `Now tap vertex ${this.pending.vertex}'s point in the photo`
      : `Tap a point on the mesh, then the same point in the photo (${this.pairs.length} pairs; 4 or more with the session's camera, 6 to estimate the focal length)`;
    const running = this.job && (this.job.state === 'queued' || this.job.state === 'running');
    $('align-run').disabled = !op || this.pairs.length < 4 || this.photo === null || !!this.pending;
    $('align-run').textContent = running ? 'Align again' : 'Align';
    $('align-adopt').disabled = !op || !this.job || this.job.state !== 'done';
    $('align-clear').disabled = !this.pairs.length && !this.pending;
  }
}
