// shadelab explore: the page. Plain JavaScript, no build step, no
// framework: the state lives in the URL, every change asks the server for
// new panels, and the latest change wins.
'use strict';

// The command line's defaults (CONVENTIONS.md); parameters equal to them
// are left out of the URL.
const DEFAULTS = {
  mesh: 'sphere:16x8', width: '512', height: '512', eye: '0,0,3', target: '0,0,0', up: '0,1,0',
  fov: '45', 'model-scale': '1,1,1', 'light-dir': '1,1,1', albedo: '0.8,0.2,0.2', ambient: '0.05',
  kd: '1', ks: '0.5', shininess: '64', specular: 'phong', 'vertex-normals': '',
  crease: '', tessellate: '0', mirror: '0', 'reflection-fix': 'geometric',
};
const SCENE_KEYS = Object.keys(DEFAULTS);
// The raster modes the server offers (from /api/info), in the sheets'
// order, and those that need an analytic surface.
let RASTER = [];
let NEEDS_SURFACE = new Set();
const BUILTIN = ['sphere', 'icosphere', 'torus', 'cube', 'plane'];

const $ = (id) => document.getElementById(id);
const num = (x) => String(Math.round(x * 10000) / 10000);
const vec = (s) => s.split(',').map(Number);

// What the page measures and what went wrong, for people and for tests.
const explore = {
  latencies: [],       // input event -> raster panels painted, ms
  phases: [],          // per shown change: {responses, decoded, painted} ms after the input
  errors: [],          // messages shown in the status line
  shownGen: 0,         // generation of the raster panels on screen
  figuresGen: 0,       // generation of the figures table
  referenceGen: 0,     // generation of the finished reference panel
  gen: 0,              // latest generation asked for
  requests: 0,
  stats() {
    const a = [...this.latencies].sort((x, y) => x - y);
    const q = (p) => a.length ? a[Math.min(a.length - 1, Math.floor(p * a.length))] : null;
    return { count: a.length, median: q(0.5), p95: q(0.95), max: a.length ? a[a.length - 1] : null };
  },
};
window.explore = explore;

// ---- State and URL ----------------------------------------------------

let state = {};
let meshFiles = [];

function readUrl() {
  const q = new URLSearchParams(location.search);
  const s = { ...DEFAULTS };
  for (const k of SCENE_KEYS) if (q.has(k)) s[k] = q.get(k);
  const modes = q.has('modes') ? q.get('modes').split(',').filter((m) => RASTER.includes(m)) : RASTER.slice();
  s.modes = modes;
  s.heat = q.has('heat') ? q.get('heat').split(',').filter((m) => RASTER.includes(m)) : [];
  // Scene flags the page has no control for (newer ones, say) go to the
  // server as they are: it parses them as the command line does.
  s.extra = [...q].filter(([k]) => !SCENE_KEYS.includes(k) && k !== 'modes' && k !== 'heat');
  return s;
}

function sceneQuery(s) {
  const q = new URLSearchParams();
  for (const k of SCENE_KEYS) if (s[k] !== DEFAULTS[k] && s[k] !== '') q.set(k, s[k]);
  for (const [k, v] of s.extra || []) q.append(k, v);
  return q;
}

let urlTimer = 0;
function writeUrl() {
  // replaceState is rate-limited by browsers: write at most every 200 ms.
  clearTimeout(urlTimer);
  urlTimer = setTimeout(() => {
    const q = sceneQuery(state);
    if (state.modes.join(',') !== RASTER.join(',')) q.set('modes', state.modes.join(','));
    if (state.heat.length) q.set('heat', state.heat.join(','));
    const search = q.toString();
    history.replaceState(null, '', search ? '?' + search : location.pathname);
  }, 200);
}

function isObj(s) { return !BUILTIN.includes(s.mesh.split(':')[0]); }
// Modes the scene has: some need an analytic surface, which an OBJ mesh
// lacks; there `phong` is the reference.
function unavailable(s, m) { return isObj(s) && (NEEDS_SURFACE.has(m) || m === 'phong'); }
function shownModes(s) { return s.modes.filter((m) => !unavailable(s, m)); }
function referenceShading(s) { return isObj(s) ? 'phong' : 'reference'; }

// ---- Requests: one in flight per channel, the latest pending ----------

class Channel {
  // `patience`: how long an in-flight request may run once a newer one
  // waits before it is aborted.
  constructor(patience, run) { this.patience = patience; this.run = run; this.inflight = null; this.pending = null; }
  ask(job) {
    if (this.inflight) {
      this.pending = job; // a newer change drops the older pending one
      if (performance.now() - this.inflight.started > this.patience) this.inflight.ctrl.abort();
      return;
    }
    this.start(job);
  }
  start(job) {
    const ctrl = new AbortController();
    this.inflight = { ctrl, started: performance.now(), job };
    this.run(job, ctrl.signal)
      .catch((e) => { if (e.name !== 'AbortError') showError(e.message); })
      .finally(() => {
        this.inflight = null;
        const next = this.pending;
        this.pending = null;
        if (next) this.start(next);
        setStatus();
      });
  }
}

async function fetchOk(url, signal) {
  explore.requests++;
  const r = await fetch(url, { signal });
  if (!r.ok) {
    let msg = r.status + ' ' + r.statusText;
    try { msg = (await r.json()).error; } catch (_) { /* not JSON */ }
    throw new Error(msg);
  }
  return r;
}

async function bitmap(url, signal) {
  const blob = await (await fetchOk(url, signal)).blob();
  return createImageBitmap(blob);
}

function api(path, s, extra) {
  const q = sceneQuery(s);
  for (const [k, v] of Object.entries(extra || {})) q.set(k, v);
  return path + '?' + q.toString();
}

// Resolves after the next frame has been painted.
function painted() {
  return new Promise((resolve) => requestAnimationFrame(() => setTimeout(resolve, 0)));
}

const raster = new Channel(250, async (job, signal) => {
  const modes = shownModes(job.s);
  let received = 0;
  const blobs = modes.map(async (m) => {
    const blob = await (await fetchOk(api('/api/render', job.s, { shading: m }), signal)).blob();
    received = Math.max(received, performance.now());
    return createImageBitmap(blob);
  });
  const maps = await Promise.all(blobs);
  const decoded = performance.now();
  if (job.gen < explore.shownGen) return;
  modes.forEach((m, i) => draw(panel(m).render, maps[i]));
  explore.shownGen = job.gen;
  await painted();
  const ms = performance.now() - job.t0;
  if (job.timed) {
    explore.latencies.push(ms);
    explore.phases.push({ responses: received - job.t0, decoded: decoded - job.t0, painted: ms });
    performance.measure('input-to-panels', { start: job.t0, duration: ms });
  }
  clearError();
  setStatus();
  // The reference and the figures of what is on screen now: asked for
  // only after the panels, so they never compete with them for it.
  preview.ask(job);
  slow.ask(job);
});

let previewGen = 0;
let referenceGen = 0;
const preview = new Channel(400, async (job, signal) => {
  const s = job.s;
  // The preview: one sample per pixel at half the size, a sixty-fourth of
  // the 4x4 reference's work.
  const half = (n) => String(Math.max(1, Math.round(Number(n) / 2)));
  const extra = isObj(s) ? { shading: 'phong' } : { shading: 'reference', samples: '1', width: half(s.width), height: half(s.height) };
  const map = await bitmap(api('/api/render', s, extra), signal);
  if (job.gen <= referenceGen || job.gen < previewGen) return;
  previewGen = job.gen;
  draw(panel('ref').render, map);
  if (isObj(s)) explore.referenceGen = job.gen;
  panel('ref').note.textContent = isObj(s) ? 'phong: the mesh has no analytic surface' : 'preview: 1 sample per pixel, half size…';
});

let lastFigures = null;
const slow = new Channel(3000, async (job, signal) => {
  const s = job.s;
  const modes = shownModes(s);
  const f = await (await fetchOk(api('/api/figures', s, { modes: modes.join(',') || 'flat' }), signal)).json();
  lastFigures = { gen: job.gen, f };
  explore.figuresGen = job.gen;
  showFigures(s, f, job.gen);
  const heat = await Promise.all(s.heat.filter((m) => modes.includes(m)).map(async (m) =>
    [m, await bitmap(api('/api/heatmap', s, { shading: m, scale: String(f.heatmap_scale) }), signal)]));
  for (const [m, map] of heat) {
    draw(panel(m).heat, map);
    panel(m).heatGen = job.gen;
  }
  markStale();
  if (!isObj(s)) {
    const map = await bitmap(api('/api/render', s, { shading: 'reference' }), signal);
    if (job.gen >= previewGen) {
      referenceGen = job.gen;
      explore.referenceGen = job.gen;
      draw(panel('ref').render, map);
      panel('ref').note.textContent = 'ground truth: ray-cast, 4×4 samples';
    }
  }
});

let t0 = 0;
let timedInput = false;
// Every change goes through here: a new generation for each channel.
function changed(opts) {
  const o = opts || {};
  explore.gen++;
  const job = { gen: explore.gen, s: structuredClone(state), t0: o.t0 || performance.now(), timed: !!o.timed };
  writeUrl();
  layoutPanels();
  updateSheetLink();
  drawLight();
  raster.ask(job);
  setStatus();
}

// ---- Panels -----------------------------------------------------------

const panels = new Map();
function panel(name) {
  if (panels.has(name)) return panels.get(name);
  const el = document.createElement('div');
  el.className = 'panel';
  el.dataset.mode = name;
  const h = document.createElement('h2');
  const title = document.createElement('span');
  const note = document.createElement('small');
  h.append(title);
  const render = document.createElement('canvas');
  render.className = 'render';
  const heat = document.createElement('canvas');
  heat.className = 'heat';
  const foot = document.createElement('footer');
  el.append(h, render, heat, foot);
  const p = { el, title, note, render, heat, foot, heatGen: 0 };
  if (name === 'ref') {
    foot.append(note);
  } else {
    const lab = document.createElement('label');
    const box = document.createElement('input');
    box.type = 'checkbox';
    box.className = 'heat-toggle';
    box.addEventListener('change', () => {
      state.heat = box.checked ? [...new Set([...state.heat, name])] : state.heat.filter((m) => m !== name);
      el.classList.toggle('show-heat', box.checked);
      changed();
    });
    lab.append(box, ' error heat map');
    const scale = document.createElement('span');
    foot.append(lab, scale);
    p.box = box;
    p.scale = scale;
  }
  for (const c of [render, heat]) orbitOn(c);
  panels.set(name, p);
  return p;
}

function layoutPanels() {
  const want = [...shownModes(state), 'ref'];
  const box = $('panels');
  for (const [name, p] of panels) if (!want.includes(name)) p.el.remove();
  box.style.setProperty('--n', want.length);
  box.style.setProperty('--aspect', state.width + ' / ' + state.height);
  for (const name of want) {
    const p = panel(name);
    p.title.textContent = name === 'ref' ? (isObj(state) ? 'phong (reference)' : 'reference') : name;
    if (p.box) {
      p.box.checked = state.heat.includes(name);
      p.el.classList.toggle('show-heat', p.box.checked);
    }
    box.append(p.el);
  }
}

function draw(canvas, map) {
  if (canvas.width !== map.width || canvas.height !== map.height) {
    canvas.width = map.width;
    canvas.height = map.height;
  }
  canvas.getContext('2d').drawImage(map, 0, 0);
  map.close();
}

function markStale() {
  for (const [name, p] of panels) if (name !== 'ref') p.heat.classList.toggle('stale', p.heatGen !== explore.gen);
  $('figures').tBodies[0].classList.toggle('stale', explore.figuresGen !== explore.gen);
}

// ---- Figures ----------------------------------------------------------

const fmt = (x, d) => (x === null || x === undefined ? '—' : Number(x).toFixed(d));
function showFigures(s, f, gen) {
  const body = $('figures').tBodies[0];
  body.replaceChildren();
  for (const m of f.order) {
    const r = f.modes[m];
    const tr = document.createElement('tr');
    tr.dataset.mode = m;
    const cells = [m, fmt(r.rmse, 2), fmt(r.interior_rmse, 2),
      r.highlight_px === null ? (r.highlight_peak === null ? 'n/a' : 'lost') : fmt(r.highlight_px, 2),
      fmt(r.highlight_peak, 2), String(r.coverage_px), fmt(r.frame_ms, 2)];
    for (const c of cells) {
      const td = document.createElement('td');
      td.textContent = c;
      tr.append(td);
    }
    body.append(tr);
  }
  for (const m of f.order) {
    const p = panels.get(m);
    if (p && p.scale) p.scale.textContent = 'scale 0–' + f.heatmap_scale + ' levels';
  }
  $('about-figures').textContent = `Against the ${f.reference_label} reference (${fmt(f.reference_ms, 0)} ms), ` +
    `${f.triangles} triangles at ${f.width}×${f.height}; colour figures in 8-bit sRGB levels. ` +
    `Heat maps: compare's viridis scale, saturating at ${f.heatmap_scale} levels.`;
  body.classList.toggle('stale', gen !== explore.gen);
}

// ---- Status -------------------------------------------------------------

function setStatus() {
  const st = explore.stats();
  const busy = raster.inflight || preview.inflight || slow.inflight ? ' · updating…' : '';
  const lat = st.count ? `input → panels: median ${st.median.toFixed(0)} ms, p95 ${st.p95.toFixed(0)} ms over ${st.count}` : '';
  if (!$('status').classList.contains('error')) $('status').textContent = lat + busy;
}
function showError(msg) {
  explore.errors.push(msg);
  $('status').textContent = msg;
  $('status').classList.add('error');
}
function clearError() { $('status').classList.remove('error'); }

function updateSheetLink() {
  const modes = shownModes(state);
  $('sheet').href = api('/api/sheet', state, modes.length ? { modes: modes.join(',') } : {});
}

// ---- Camera orbit: drag a render ----------------------------------------

function sub(a, b) { return a.map((x, i) => x - b[i]); }
function cross(a, b) { return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]; }
function norm(a) { const l = Math.hypot(...a) || 1; return a.map((x) => x / l); }

function orbitOn(canvas) {
  let last = null;
  canvas.addEventListener('pointerdown', (e) => {
    last = [e.clientX, e.clientY];
    canvas.setPointerCapture(e.pointerId);
    canvas.classList.add('dragging');
  });
  canvas.addEventListener('pointermove', (e) => {
    if (!last) return;
    const t = performance.now();
    const [dx, dy] = [e.clientX - last[0], e.clientY - last[1]];
    last = [e.clientX, e.clientY];
    const target = vec(state.target);
    const d = sub(vec(state.eye), target);
    const r = Math.hypot(...d);
    let yaw = Math.atan2(d[0], d[2]);
    let pitch = Math.asin(Math.max(-1, Math.min(1, d[1] / r)));
    yaw -= dx * 0.01;
    pitch = Math.max(-1.5, Math.min(1.5, pitch + dy * 0.01));
    const eye = [target[0] + r * Math.cos(pitch) * Math.sin(yaw), target[1] + r * Math.sin(pitch), target[2] + r * Math.cos(pitch) * Math.cos(yaw)];
    state.eye = eye.map(num).join(',');
    changed({ t0: t, timed: true });
  });
  const end = () => { last = null; canvas.classList.remove('dragging'); };
  canvas.addEventListener('pointerup', end);
  canvas.addEventListener('pointercancel', end);
}

// ---- The light: drag on a small sphere ----------------------------------

// The camera's basis: right, up, and back toward the viewer.
function basis() {
  const eye = vec(state.eye);
  const f = norm(sub(vec(state.target), eye));
  const right = norm(cross(f, vec(state.up)));
  const up = cross(right, f);
  return [right, up, f.map((x) => -x)];
}

const light = $('light');
// The sphere's radius on the widget; the ring outside it, out to the
// widget's edge (RING times the radius), is the back hemisphere, so a
// light from behind can be dragged to as well.
const RING = 1.6;
const widgetRadius = (w) => w / 2 / RING;

function lightFromPointer(e) {
  const rect = light.getBoundingClientRect();
  const R = widgetRadius(rect.width);
  let x = (e.clientX - rect.left - rect.width / 2) / R;
  let y = -(e.clientY - rect.top - rect.height / 2) / R;
  const rho = Math.hypot(x, y);
  let z;
  if (rho <= 1) {
    z = Math.sqrt(1 - rho * rho);
  } else {
    // At the rim: sideways; at the widget's edge: straight from behind.
    const t = Math.min(1, (rho - 1) / (RING - 1));
    const back = 1 - t;
    x = (x / rho) * back;
    y = (y / rho) * back;
    z = -Math.sqrt(Math.max(0, 1 - back * back));
  }
  const [r, u, b] = basis();
  const d = [0, 1, 2].map((i) => x * r[i] + y * u[i] + z * b[i]);
  state['light-dir'] = norm(d).map(num).join(',');
}

let lightDrag = false;
light.addEventListener('pointerdown', (e) => {
  lightDrag = true;
  light.setPointerCapture(e.pointerId);
  const t = performance.now();
  lightFromPointer(e);
  changed({ t0: t, timed: true });
});
light.addEventListener('pointermove', (e) => {
  if (!lightDrag) return;
  const t = performance.now();
  lightFromPointer(e);
  changed({ t0: t, timed: true });
});
for (const ev of ['pointerup', 'pointercancel']) light.addEventListener(ev, () => { lightDrag = false; });

function drawLight() {
  const ctx = light.getContext('2d');
  const W = light.width;
  const R = widgetRadius(W);
  const c = W / 2;
  const [r, u, b] = basis();
  const l = norm(vec(state['light-dir']));
  // The light in the camera's frame: x right, y up, z toward the viewer.
  const lv = [r, u, b].map((axis) => axis[0] * l[0] + axis[1] * l[1] + axis[2] * l[2]);
  const img = ctx.createImageData(W, W);
  for (let j = 0; j < W; j++) {
    for (let i = 0; i < W; i++) {
      const x = (i + 0.5 - c) / R;
      const y = -(j + 0.5 - c) / R;
      const rr = x * x + y * y;
      const k = (j * W + i) * 4;
      if (rr > RING * RING) continue;
      let v = 236;
      if (rr <= 1) {
        const z = Math.sqrt(1 - rr);
        const d = Math.max(0, x * lv[0] + y * lv[1] + z * lv[2]);
        v = Math.round(255 * Math.pow(0.06 + 0.8 * d, 1 / 2.2));
      }
      img.data[k] = v; img.data[k + 1] = v; img.data[k + 2] = v; img.data[k + 3] = 255;
    }
  }
  ctx.putImageData(img, 0, 0);
  // The light's mark: solid in front, hollow behind (on the ring).
  const front = lv[2] >= 0;
  const planar = Math.hypot(lv[0], lv[1]);
  const dir = planar > 1e-9 ? [lv[0] / planar, lv[1] / planar] : [0, 1];
  const rho = front ? planar : 1 + (1 - planar) * (RING - 1);
  const px = c + dir[0] * rho * R;
  const py = c - dir[1] * rho * R;
  ctx.beginPath();
  ctx.arc(px, py, 6, 0, 2 * Math.PI);
  ctx.lineWidth = 2.5;
  ctx.strokeStyle = front ? '#1d1d1f' : '#b3261e';
  ctx.fillStyle = '#fde725';
  ctx.fill();
  ctx.stroke();
  $('light-readout').textContent = 'light-dir ' + state['light-dir'] + (front ? '' : ' (from behind)');
}

// ---- Controls -------------------------------------------------------------

function bindSlider(id, get, set) {
  const input = $(id);
  const out = document.querySelector(`output[for="${id}"]`);
  input.addEventListener('input', () => {
    const t = performance.now();
    set(input.value);
    out.value = input.value;
    changed({ t0: t, timed: true });
  });
  return () => { input.value = get(); out.value = input.value; };
}

function setComponent(key, i, v) {
  const a = state[key].split(',');
  a[i] = num(Number(v));
  state[key] = a.join(',');
}

function meshParts() {
  const [kind, args] = state.mesh.split(':');
  const [a, b] = (args || '').split('x').map(Number);
  return { kind, a, b };
}

function setMesh(kind, a, b) {
  if (kind === 'sphere' || kind === 'torus') state.mesh = `${kind}:${a}x${b}`;
  else if (kind === 'icosphere') state.mesh = `icosphere:${a}`;
  else state.mesh = kind;
}

const refreshers = [];
function setup() {
  const kind = $('mesh-kind');
  for (const k of [...BUILTIN, ...meshFiles]) {
    const o = document.createElement('option');
    o.value = k;
    o.textContent = BUILTIN.includes(k) ? k : k + ' (OBJ)';
    kind.append(o);
  }
  const memory = { sphere: [16, 8], torus: [24, 12], icosphere: [2] };
  kind.addEventListener('change', () => {
    const k = kind.value;
    const m = memory[k] || [];
    setMesh(k, m[0], m[1]);
    refresh();
    changed();
  });
  refreshers.push(() => {
    const { kind: k, a, b } = meshParts();
    kind.value = [...BUILTIN, ...meshFiles].includes(k) ? k : state.mesh;
    for (const lab of document.querySelectorAll('label[data-for]')) lab.classList.toggle('hidden', !lab.dataset.for.split(' ').includes(k));
    if (k === 'sphere' || k === 'torus') { $('segments').value = a; $('rings').value = b; memory[k] = [a, b]; }
    if (k === 'icosphere') { $('levels').value = a; memory[k] = [a]; }
    for (const id of ['segments', 'rings', 'levels']) document.querySelector(`output[for="${id}"]`).value = $(id).value;
    for (const box of document.querySelectorAll('#modes input')) box.disabled = unavailable(state, box.value);
  });
  for (const id of ['segments', 'rings', 'levels']) {
    $(id).addEventListener('input', () => {
      const t = performance.now();
      const { kind: k } = meshParts();
      if (id === 'levels') setMesh(k, Number($('levels').value));
      else setMesh(k, Number($('segments').value), Math.max(k === 'torus' ? 3 : 2, Number($('rings').value)));
      document.querySelector(`output[for="${id}"]`).value = $(id).value;
      changed({ t0: t, timed: true });
    });
  }
  for (const k of ['vertex-normals', 'crease', 'specular', 'reflection-fix']) {
    const sel = $(k);
    sel.addEventListener('change', () => { state[k] = sel.value; changed(); });
    refreshers.push(() => {
      // A value from the URL that the list lacks (a crease of 20°, say)
      // gets an option of its own.
      if (![...sel.options].some((o) => o.value === state[k])) {
        const o = document.createElement('option');
        o.value = state[k];
        o.textContent = state[k];
        sel.append(o);
      }
      sel.value = state[k];
    });
  }
  ['x', 'y', 'z'].forEach((c, i) => refreshers.push(bindSlider('scale-' + c, () => vec(state['model-scale'])[i], (v) => setComponent('model-scale', i, v))));
  ['r', 'g', 'b'].forEach((c, i) => refreshers.push(bindSlider('albedo-' + c, () => vec(state.albedo)[i], (v) => setComponent('albedo', i, v))));
  for (const k of ['ambient', 'kd', 'ks', 'shininess', 'mirror', 'tessellate', 'fov']) refreshers.push(bindSlider(k, () => state[k], (v) => { state[k] = v; }));
  const size = $('size');
  size.addEventListener('change', () => { state.width = size.value; state.height = size.value; changed(); });
  refreshers.push(() => { size.value = state.width; });
  const modes = $('modes');
  for (const m of RASTER) {
    const lab = document.createElement('label');
    const box = document.createElement('input');
    box.type = 'checkbox';
    box.value = m;
    box.addEventListener('change', () => {
      state.modes = RASTER.filter((x) => document.querySelector(`#modes input[value="${x}"]`).checked);
      changed();
    });
    lab.append(box, ' ' + m);
    modes.append(lab);
    refreshers.push(() => { box.checked = state.modes.includes(m); });
  }
  $('reset').addEventListener('click', () => {
    state = { ...DEFAULTS, modes: RASTER.slice(), heat: [], extra: [] };
    refresh();
    changed();
  });
}

function refresh() { for (const f of refreshers) f(); }

async function main() {
  try {
    const info = await (await fetchOk('/api/info')).json();
    meshFiles = info.meshes;
    RASTER = info.modes.map((m) => m.name);
    NEEDS_SURFACE = new Set(info.modes.filter((m) => m.needs_surface).map((m) => m.name));
  } catch (e) {
    showError(e.message);
  }
  state = readUrl();
  setup();
  refresh();
  changed();
}

main();
