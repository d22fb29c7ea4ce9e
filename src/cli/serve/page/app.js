// The viewer page: two panes rendered by the server's API (docs/viewer.md), compared live.
'use strict';

const $ = (sel, root = document) => root.querySelector(sel);
const el = (tag, attrs = {}, ...kids) => {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === 'text') e.textContent = v;
    else if (k === 'class') e.className = v;
    else e.setAttribute(k, v);
  }
  for (const k of kids) e.append(k);
  return e;
};

const SIZES = ['128x128', '256x256', '384x384', '512x512', '768x768', '1024x1024'];
const CHOICES = {
  model: ['ideal', 'reference', 'device'],
  method: ['flat', 'gouraud', 'phong', 'adaptive'],
  normalize: ['exact', 'znorm', 'slerp'],
  classifier: ['thesis', 'cone'],
  pow: ['exact', 'square_multiply', 'table'],
};
const POW_LABEL = { exact: 'exact', square_multiply: 'square-and-multiply', table: 'table' };
// Sliders shared by both panes: the thesis's fields for n and the light and material.
const SLIDERS = [
  { id: 'n', label: 'n', min: 1, max: 400, step: 1 },
  { id: 'ka', label: 'ka', min: 0, max: 1, step: 0.01 },
  { id: 'kd', label: 'kd', min: 0, max: 1, step: 0.01 },
  { id: 'ks', label: 'ks', min: 0, max: 1, step: 0.01 },
  { id: 'ia0', label: 'Ia red', min: 0, max: 255, step: 1 },
  { id: 'ia1', label: 'Ia green', min: 0, max: 255, step: 1 },
  { id: 'ia2', label: 'Ia blue', min: 0, max: 255, step: 1 },
  { id: 'ii0', label: 'Ii red', min: 0, max: 255, step: 1 },
  { id: 'ii1', label: 'Ii green', min: 0, max: 255, step: 1 },
  { id: 'ii2', label: 'Ii blue', min: 0, max: 255, step: 1 },
  { id: 'az', label: 'light azimuth °', min: -180, max: 180, step: 1 },
  { id: 'el', label: 'light elevation °', min: -89, max: 89, step: 1 },
];
const REASON_COLOURS = ['#000', '#e0463c', '#f0a030', '#a060e0'];

const S = { yaw: 0, pitch: 0, turning: false, seq: 0, settled: 0, scenes: [], devices: [] };
// What the page shows, for people reading the console and for the end-to-end test.
const viewer = (window.viewer = { seq: 0, settled: 0, panes: {}, compare: null, errors: [] });

function fmt(x, d = 3) {
  return Number.isFinite(x) ? x.toFixed(d) : String(x);
}

function slider(id) {
  return $('#s-' + id);
}

function buildControls() {
  const box = $('#controls');
  for (const s of SLIDERS) {
    const input = el('input', { type: 'range', id: 's-' + s.id, min: s.min, max: s.max, step: s.step });
    const out = el('output', { id: 'o-' + s.id });
    input.addEventListener('input', () => {
      out.textContent = input.value;
      update();
    });
    box.append(el('label', { class: 'slider' }, el('span', { text: s.label }), input, out));
  }
}

function setSlider(id, v) {
  const s = slider(id);
  s.value = v;
  $('#o-' + id).textContent = s.value;
}

function buildPane(root, defaults) {
  const name = root.dataset.pane;
  const p = { name, root, tag: name + '-' + Math.random().toString(36).slice(2, 10), ctrl: null, window: null };
  root.append(el('h2', { text: 'pane ' + name }));
  const row = el('div', { class: 'choices' });
  for (const [k, opts] of Object.entries(CHOICES)) {
    const sel = el('select', { 'data-k': k, 'aria-label': name + ' ' + k });
    for (const o of opts) sel.append(el('option', { value: o, text: k === 'pow' ? POW_LABEL[o] : o }));
    sel.value = defaults[k];
    sel.addEventListener('change', () => {
      p.window = null;
      fixChoices(p);
      update();
    });
    row.append(el('label', {}, k + ' ', sel));
  }
  const hw = el('select', { 'data-k': 'hw', 'aria-label': name + ' device file' });
  for (const d of S.devices) hw.append(el('option', { value: d.name, text: d.name }));
  hw.addEventListener('change', () => {
    p.window = null;
    update();
  });
  row.append(el('label', {}, 'hw ', hw));
  root.append(row);
  const view = el('div', { class: 'view' });
  p.img = el('img', { class: 'render', alt: 'pane ' + name + ' image', draggable: 'false' });
  p.progress = el('div', { class: 'progress', hidden: '' });
  view.append(p.img, p.progress);
  root.append(view);
  p.error = el('p', { class: 'error', role: 'alert' });
  p.timing = el('p', { class: 'timing' });
  p.tris = el('p', { class: 'tris' });
  p.skipped = el('p', { class: 'skipped' });
  root.append(p.error, p.timing, p.tris, p.skipped);
  p.device = el('div', { class: 'device', hidden: '' });
  root.append(p.device);
  attachDrag(p.img);
  fixChoices(p);
  return p;
}

function choice(p, k) {
  return $(`select[data-k="${k}"]`, p.root).value;
}

// The ideal model has no adaptive method; pow and hw do not change it. Slerp is the ideal
// renderer's counterpart of znorm: the fixed-point models have no slerp unit.
function fixChoices(p) {
  const ideal = choice(p, 'model') === 'ideal';
  const m = $('select[data-k="method"]', p.root);
  m.querySelector('option[value="adaptive"]').disabled = ideal;
  if (ideal && m.value === 'adaptive') m.value = 'phong';
  const nz = $('select[data-k="normalize"]', p.root);
  nz.querySelector('option[value="slerp"]').disabled = !ideal;
  if (!ideal && nz.value === 'slerp') nz.value = 'znorm';
  $('select[data-k="pow"]', p.root).disabled = ideal;
  $('select[data-k="hw"]', p.root).disabled = ideal;
}

function lightVector() {
  const az = (+slider('az').value * Math.PI) / 180;
  const e = (+slider('el').value * Math.PI) / 180;
  return [Math.cos(e) * Math.sin(az), Math.sin(e), Math.cos(e) * Math.cos(az)].map((x) => x.toFixed(4));
}

function query(p) {
  const q = new URLSearchParams();
  q.set('scene', $('#scene').value);
  for (const k of Object.keys(CHOICES)) q.set(k, choice(p, k));
  q.set('hw', choice(p, 'hw'));
  q.set('size', $('#size').value);
  for (const k of ['n', 'ka', 'kd', 'ks']) q.set(k, slider(k).value);
  q.set('ia', [0, 1, 2].map((i) => slider('ia' + i).value).join(','));
  q.set('ii', [0, 1, 2].map((i) => slider('ii' + i).value).join(','));
  q.set('light', lightVector().join(','));
  q.set('rotate', `${S.yaw.toFixed(1)},${S.pitch.toFixed(1)}`);
  if (p.window && choice(p, 'model') === 'device') q.set('vcd_window', `${p.window[0]}..${p.window[1]}`);
  return q.toString();
}

async function errorOf(r) {
  try {
    return (await r.json()).error || r.statusText;
  } catch (_) {
    return `HTTP ${r.status}`;
  }
}

// Renders one pane: its statistics and image for this sequence number. A newer call aborts
// the older one's requests (AbortController) and the server drops a superseded one that is
// still waiting for a render slot.
async function renderPane(p, seq, t0) {
  if (p.ctrl) p.ctrl.abort();
  const ctrl = (p.ctrl = new AbortController());
  const q = query(p);
  const tag = `&supersede=${encodeURIComponent(p.tag)}&seq=${seq}`;
  const started = performance.now();
  const tick = setInterval(() => {
    p.progress.hidden = false;
    p.progress.textContent = `rendering… ${((performance.now() - started) / 1000).toFixed(1)} s`;
  }, 200);
  try {
    const [sr, ir] = await Promise.all([
      fetch('/api/stats?' + q + tag, { signal: ctrl.signal }),
      fetch('/api/render?' + q + tag, { signal: ctrl.signal }),
    ]);
    if (!sr.ok || !ir.ok) {
      const bad = !sr.ok ? sr : ir;
      if (bad.status === 409) return null;
      throw new Error(await errorOf(bad));
    }
    const stats = await sr.json();
    const blob = await ir.blob();
    const url = URL.createObjectURL(blob);
    await new Promise((res, rej) => {
      p.img.onload = res;
      p.img.onerror = () => rej(new Error('the image did not decode'));
      p.img.src = url;
    });
    if (p.url) URL.revokeObjectURL(p.url);
    p.url = url;
    if (ctrl.signal.aborted) return null;
    const latency = performance.now() - t0;
    p.query = q;
    p.error.textContent = '';
    showStats(p, stats, latency);
    viewer.panes[p.name] = { hash: stats.image_hash, stats, latency_ms: latency, query: q };
    return q;
  } catch (e) {
    if (e.name === 'AbortError') return null;
    p.error.textContent = e.message;
    viewer.errors.push(p.name + ': ' + e.message);
    return null;
  } finally {
    clearInterval(tick);
    if (p.ctrl === ctrl) p.progress.hidden = true;
  }
}

function showStats(p, s, latency) {
  const secs = s.render_seconds;
  p.timing.textContent =
    `${s.width}×${s.height}, ${s.method}: render ${(secs * 1000).toFixed(1)} ms on the server ` +
    `(${fmt(1 / Math.max(secs, 1e-6), 1)} frames/s); on screen ${latency.toFixed(0)} ms after the change`;
  const t = s.stats.triangles;
  p.tris.textContent =
    `triangles: ${t.input} in; culled ${t.culled_backface} back-facing, ${t.culled_offscreen} off-screen, ` +
    `${t.culled_zero_area} zero-area; shaded ${t.shaded_flat} flat, ${t.shaded_gouraud} Gouraud, ${t.shaded_phong} Phong`;
  const st = s.stats;
  p.skipped.textContent =
    `skipped: ${st.specular_skipped} pow evaluations (specular rounds to 0), ${st.phong_skipped_triangles} triangles kept off Phong, ` +
    `${st.interp_skipped_triangles} flat triangles without interpolators; ${st.pixels} fragments, ${st.writes} written`;
  if (s.device) {
    p.device.hidden = false;
    showDevice(p, s.device);
  } else {
    p.device.hidden = true;
    p.device.textContent = '';
  }
}

function bar(parts) {
  const b = el('div', { class: 'bar' });
  for (const [frac, cls, title] of parts) {
    const seg = el('span', { class: cls, title });
    seg.style.width = (100 * frac).toFixed(2) + '%';
    b.append(seg);
  }
  return b;
}

function showDevice(p, d) {
  const s = d.stats;
  const box = p.device;
  box.textContent = '';
  box.append(
    el('p', {
      class: 'device-summary',
      text:
        `device ${s.device}: ${s.cycles} cycles · ${fmt(s.pixels_per_cycle)} pixels/cycle · ` +
        `${fmt(s.frames_per_second, 1)} frames/s at ${s.clock_mhz} MHz`,
    }),
  );
  box.append(el('h3', { text: 'units: busy / stalled / idle' }));
  const units = el('div', { class: 'units' });
  for (const [name, u] of Object.entries(s.units)) {
    const c = Math.max(1, u.busy + u.stalled + u.idle);
    const why = [];
    if (u.stalled_output_full) why.push(`output full ${u.stalled_output_full}`);
    if (u.stalled_resource) why.push(`resource ${u.stalled_resource}`);
    if (u.stalled_order) why.push(`order ${u.stalled_order}`);
    units.append(
      el('span', { class: 'uname', text: name }),
      bar([
        [u.busy / c, 'busy', `busy ${u.busy}`],
        [u.stalled_output_full / c, 'st1', `output full ${u.stalled_output_full}`],
        [u.stalled_resource / c, 'st2', `resource ${u.stalled_resource}`],
        [u.stalled_order / c, 'st3', `order ${u.stalled_order}`],
        [u.idle / c, 'idle', `idle ${u.idle}`],
      ]),
      el('span', {
        class: 'unum',
        text: `${(100 * u.busy / c).toFixed(0)}% busy, ${(100 * u.stalled / c).toFixed(0)}% stalled` +
          (why.length ? ` (${why.join(', ')})` : ''),
      }),
    );
  }
  box.append(units);
  box.append(el('h3', { text: 'lanes: pixels against the mean' }));
  const lanes = el('div', { class: 'units' });
  const maxb = Math.max(1, ...s.lanes.map((l) => l.balance));
  s.lanes.forEach((l, i) => {
    lanes.append(
      el('span', { class: 'uname', text: 'lane ' + i }),
      bar([[l.balance / maxb, 'busy', `${l.pixels} pixels`]]),
      el('span', { class: 'unum', text: `balance ${fmt(l.balance, 2)}, ${l.pixels} pixels, ${l.items} items` }),
    );
  });
  box.append(lanes);
  box.append(timeline(p, d.timeline));
}

// The strip chart: one row per unit, one column per bin; green busy, red/orange/purple
// stalled by main reason, dark idle. Drag across it to zoom into those cycles.
function timeline(p, t) {
  const wrap = el('div', { class: 'timeline' });
  const head = el('div', { class: 'tl-head' });
  head.append(
    el('h3', { text: `activity over cycles ${t.from}–${t.to} (${t.bin_cycles} cycles a column)` }),
  );
  const zoomIn = el('button', { type: 'button', text: 'zoom in' });
  const zoomOut = el('button', { type: 'button', text: 'zoom out' });
  const whole = el('button', { type: 'button', text: 'whole run' });
  head.append(zoomIn, zoomOut, whole);
  wrap.append(head);
  const rowH = 12;
  const labelW = 120;
  const w = 600;
  const c = el('canvas', { width: labelW + w, height: t.units.length * rowH + 14, class: 'tl' });
  const g = c.getContext('2d');
  g.fillStyle = '#111';
  g.fillRect(0, 0, c.width, c.height);
  g.font = '10px sans-serif';
  t.units.forEach((u, r) => {
    const y = r * rowH;
    g.fillStyle = '#bbb';
    g.fillText(u.name, 2, y + rowH - 1);
    for (let b = 0; b < t.bins; b++) {
      const x0 = labelW + Math.floor((b * w) / t.bins);
      const x1 = labelW + Math.floor(((b + 1) * w) / t.bins);
      const busy = u.busy[b] / 1000;
      const st = u.stalled[b] / 1000;
      const h = rowH - 1;
      g.fillStyle = '#2a2a2a';
      g.fillRect(x0, y, Math.max(1, x1 - x0), h);
      g.fillStyle = '#3cb371';
      g.fillRect(x0, y + h * (1 - busy), Math.max(1, x1 - x0), h * busy);
      if (st > 0) {
        g.fillStyle = REASON_COLOURS[u.reason[b]] || '#e0463c';
        g.fillRect(x0, y, Math.max(1, x1 - x0), h * st);
      }
    }
  });
  g.fillStyle = '#bbb';
  const yAxis = t.units.length * rowH + 11;
  g.fillText(String(t.from), labelW, yAxis);
  const endLabel = String(t.to);
  g.fillText(endLabel, labelW + w - g.measureText(endLabel).width, yAxis);
  wrap.append(c);
  const span = Math.max(1, t.to - t.from);
  const cycleAt = (x) => Math.round(t.from + (Math.min(Math.max(x - labelW, 0), w) / w) * span);
  const setWindow = (a, b) => {
    if (b - a < 8) b = a + 8;
    p.window = [a, b];
    refreshPane(p);
  };
  let down = null;
  c.addEventListener('pointerdown', (e) => {
    down = e.offsetX;
  });
  c.addEventListener('pointerup', (e) => {
    if (down === null) return;
    const a = Math.min(down, e.offsetX);
    const b = Math.max(down, e.offsetX);
    down = null;
    if (b - a > 4) setWindow(cycleAt(a), cycleAt(b));
  });
  zoomIn.addEventListener('click', () => setWindow(t.from + Math.floor(span / 4), t.from + Math.ceil((3 * span) / 4)));
  zoomOut.addEventListener('click', () => {
    const a = Math.max(0, t.from - Math.floor(span / 2));
    setWindow(a, a + 2 * span);
  });
  whole.addEventListener('click', () => {
    p.window = null;
    refreshPane(p);
  });
  wrap.append(
    el('p', {
      class: 'legend',
      text: 'green busy · red stalled: output full · orange: resource · purple: order · dark idle; drag across the chart to zoom',
    }),
  );
  return wrap;
}

function refreshPane(p) {
  const seq = ++S.seq;
  renderPane(p, seq, performance.now());
}

// Re-renders both panes, then compares them. Only the newest update's results are shown.
async function update() {
  const seq = ++S.seq;
  viewer.seq = seq;
  const t0 = performance.now();
  $('#angle').textContent = `turned ${S.yaw.toFixed(0)}°, tilted ${S.pitch.toFixed(0)}°`;
  const [qa, qb] = await Promise.all(PANES.map((p) => renderPane(p, seq, t0)));
  if (seq !== S.seq) return;
  if (qa && qb) await compareNow(qa, qb, seq);
  if (seq !== S.seq) return;
  viewer.settled = seq;
  viewer.frame_ms = performance.now() - t0;
  if (S.turning) {
    requestAnimationFrame(() => {
      if (!S.turning) return;
      S.yaw = (S.yaw + 5) % 360;
      update();
    });
  }
}

let compareCtrl = null;
async function compareNow(qa, qb, seq) {
  if (compareCtrl) compareCtrl.abort();
  const ctrl = (compareCtrl = new AbortController());
  const q = `a=${encodeURIComponent(qa)}&b=${encodeURIComponent(qb)}`;
  try {
    const r = await fetch('/api/compare?' + q, { signal: ctrl.signal });
    if (!r.ok) throw new Error(await errorOf(r));
    const c = await r.json();
    if (seq !== S.seq) return;
    $('#nmse').textContent = c.nmse === null ? 'undefined' : c.nmse.toExponential(3);
    const v = $('#verdict');
    v.textContent = c.verdict;
    v.className = 'verdict ' + c.verdict;
    $('#psnr').textContent = c.psnr_db === 'inf' ? '∞ (identical)' : fmt(c.psnr_db, 2) + ' dB';
    $('#maxerr').textContent = `${c.max_abs_error} of 255`;
    $('#differing').textContent = `${c.differing_pixels} of ${c.pixels}`;
    viewer.compare = c;
    const heat = $('#heatmap');
    if ($('#heat').checked) {
      const hr = await fetch('/api/diff?' + q, { signal: ctrl.signal });
      if (!hr.ok) throw new Error(await errorOf(hr));
      const url = URL.createObjectURL(await hr.blob());
      await new Promise((res) => {
        heat.onload = res;
        heat.onerror = res;
        heat.src = url;
      });
      if (heat.dataset.url) URL.revokeObjectURL(heat.dataset.url);
      heat.dataset.url = url;
      heat.hidden = false;
    } else {
      heat.hidden = true;
    }
  } catch (e) {
    if (e.name === 'AbortError') return;
    $('#nmse').textContent = e.message;
    viewer.errors.push('compare: ' + e.message);
  }
}

function attachDrag(img) {
  let last = null;
  img.addEventListener('pointerdown', (e) => {
    last = [e.clientX, e.clientY];
    img.setPointerCapture(e.pointerId);
  });
  img.addEventListener('pointermove', (e) => {
    if (!last) return;
    S.yaw = (S.yaw + (e.clientX - last[0]) * 0.5 + 360) % 360;
    S.pitch = Math.max(-89, Math.min(89, S.pitch + (e.clientY - last[1]) * 0.5));
    last = [e.clientX, e.clientY];
    update();
  });
  const end = () => {
    last = null;
  };
  img.addEventListener('pointerup', end);
  img.addEventListener('pointercancel', end);
}

function applyScene(id) {
  const s = S.scenes.find((x) => x.id === id);
  if (!s) return;
  setSlider('n', s.n);
  setSlider('ka', s.ka);
  setSlider('kd', s.kd);
  setSlider('ks', s.ks);
  [0, 1, 2].forEach((i) => {
    setSlider('ia' + i, s.ia[i]);
    setSlider('ii' + i, s.ii[i]);
  });
  const [x, y, z] = s.light;
  setSlider('el', Math.round((Math.asin(Math.max(-1, Math.min(1, y))) * 180) / Math.PI));
  setSlider('az', Math.round((Math.atan2(x, z) * 180) / Math.PI));
  const size = $('#size');
  let side = s.size;
  const [w, h] = side.split('x').map(Number);
  if (w > 1024 || h > 1024) side = '512x512';
  if (![...size.options].some((o) => o.value === side)) size.append(el('option', { value: side, text: side }));
  size.value = side;
  for (const p of PANES) p.window = null;
}

function fillScenes(selected) {
  const sel = $('#scene');
  sel.textContent = '';
  for (const s of S.scenes) {
    sel.append(el('option', { value: s.id, text: `${s.name} (${s.origin}, ${s.triangles} triangles)` }));
  }
  sel.value = selected;
}

async function upload(file) {
  const status = $('#upload-status');
  status.className = '';
  status.textContent = `loading ${file.name}…`;
  try {
    const r = await fetch('/api/scene?name=' + encodeURIComponent(file.name), { method: 'POST', body: file });
    if (!r.ok) throw new Error(await errorOf(r));
    const s = await r.json();
    S.scenes.push(s);
    fillScenes(s.id);
    applyScene(s.id);
    status.className = 'ok';
    status.textContent = `loaded ${s.name}: ${s.triangles} triangles` + (s.warnings.length ? ` (${s.warnings.join(' ')})` : '');
    viewer.upload = { ok: true, id: s.id, text: status.textContent };
    update();
  } catch (e) {
    status.className = 'bad';
    status.textContent = e.message;
    viewer.upload = { ok: false, text: e.message };
  }
}

let PANES = [];

async function main() {
  buildControls();
  const size = $('#size');
  for (const s of SIZES) size.append(el('option', { value: s, text: s }));
  const r = await fetch('/api/scenes');
  const info = await r.json();
  S.scenes = info.scenes;
  S.devices = info.devices;
  fillScenes(info.default_scene);
  PANES = [
    buildPane($('#pane-A'), { model: 'ideal', method: 'phong', normalize: 'exact', classifier: 'thesis', pow: 'exact' }),
    buildPane($('#pane-B'), { model: 'reference', method: 'adaptive', normalize: 'znorm', classifier: 'thesis', pow: 'square_multiply' }),
  ];
  applyScene(info.default_scene);
  $('#scene').addEventListener('change', (e) => {
    applyScene(e.target.value);
    update();
  });
  size.addEventListener('change', update);
  $('#heat').addEventListener('change', update);
  $('#upload').addEventListener('change', (e) => {
    if (e.target.files.length) upload(e.target.files[0]);
    e.target.value = '';
  });
  const turn = $('#turn');
  turn.addEventListener('click', () => {
    S.turning = !S.turning;
    turn.textContent = S.turning ? 'pause' : 'turn on its own';
    if (S.turning) update();
  });
  update();
}

main();
