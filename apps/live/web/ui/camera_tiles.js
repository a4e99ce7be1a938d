// One tile per rig camera: its latest blobs at their sub-pixel centres, an
// optional greyscale thumbnail behind them, its health, and its settings.

import { el, setText, setClass } from './dom.js';
import { formatUs, formatNumber } from '../format.js';

const TILE_W = 320; // canvas pixels; the CSS scales it to the tile
const THUMB_EVERY_MS = 2000; // the server sends at most 2 per second anyway

// Settings the `camera` command takes, with the checks the server applies.
const FIELDS = [
  { key: 'exposure_us', cls: 'exposure', label: 'Exp µs', step: 10, min: 1, check: (v) => v > 0 },
  { key: 'gain', cls: 'gain', label: 'Gain', step: 0.1, min: 0, check: (v) => v >= 0 },
  { key: 'threshold', cls: 'threshold', label: 'Thr', step: 1, min: 1, max: 255,
    check: (v) => Number.isInteger(v) && v >= 1 && v <= 255 },
];

function makeTile(cam, ctx) {
  const h = Math.round((TILE_W * cam.height_px) / cam.width_px);
  const canvas = el('canvas', { class: 'blobs', width: TILE_W, height: h });
  const stats = el('span', { class: 'tile-stats', text: 'no status yet' });
  const sync = el('span', { class: 'sync-dot', title: 'sync' });
  const thumbBtn = el('button', {
    class: 'thumb-toggle small', 'aria-pressed': 'false', text: 'Thumbnail', title: 'greyscale image behind the blobs, every 2 s',
  });
  const tile = {
    cam, canvas, stats, sync, thumbBtn, g: canvas.getContext('2d'),
    blobs: [], thumb: null, thumbOn: false, timer: null, dirty: true, state: { id: cam.id, blobsDrawn: 0 },
    inputs: {},
  };
  const controls = FIELDS.map((f) => {
    const input = el('input', {
      type: 'number', class: f.cls, id: `${cam.id}-${f.cls}`, step: f.step, min: f.min, max: f.max,
      title: f.key, dataset: { camera: cam.id, key: f.key },
    });
    input.addEventListener('change', () => sendSetting(tile, f, input, ctx));
    tile.inputs[f.key] = input;
    return el('label', { class: 'field' }, f.label, input);
  });
  thumbBtn.addEventListener('click', () => setThumbnail(tile, !tile.thumbOn, ctx));
  tile.node = el('div', { class: 'camera-tile', id: `tile-${cam.id}`, dataset: { camera: cam.id } },
    el('div', { class: 'tile-head', title: `${cam.id}: ${cam.width_px}×${cam.height_px} px` }, sync,
      el('span', { class: 'cam-name', text: cam.id }), thumbBtn),
    canvas, stats, el('div', { class: 'tile-controls' }, controls));
  return tile;
}

async function sendSetting(tile, f, input, ctx) {
  const v = Number(input.value);
  if (input.value === '' || !Number.isFinite(v) || !f.check(v)) {
    ctx.toast(`${tile.cam.id}: ${f.key} ${input.value || '(empty)'} is out of range`);
    input.value = input.dataset.server ?? '';
    return;
  }
  input.classList.add('pending');
  await ctx.command('camera', { camera: tile.cam.id, [f.key]: v });
  input.classList.remove('pending');
}

function setThumbnail(tile, on, ctx) {
  tile.thumbOn = on;
  tile.thumbBtn.setAttribute('aria-pressed', String(on));
  setClass(tile.thumbBtn, 'active', on);
  clearInterval(tile.timer);
  tile.timer = null;
  if (on) {
    const ask = () => ctx.state.connected && ctx.command('thumbnail', { camera: tile.cam.id });
    ask();
    tile.timer = setInterval(ask, THUMB_EVERY_MS);
  } else {
    tile.thumb = null;
  }
  tile.dirty = true;
}

// Pixel (0,0) is the centre of the top-left pixel while canvas (0,0) is its
// corner, hence the +0.5 before scaling.
function draw(tile) {
  const { g, canvas, cam } = tile;
  const s = canvas.width / cam.width_px;
  g.fillStyle = '#07090c';
  g.fillRect(0, 0, canvas.width, canvas.height);
  if (tile.thumb) {
    g.globalAlpha = 0.85;
    g.drawImage(tile.thumb, 0, 0, canvas.width, canvas.height);
    g.globalAlpha = 1;
  }
  g.fillStyle = '#f5f7fa';
  g.strokeStyle = 'rgba(80, 200, 255, 0.9)';
  g.lineWidth = 1;
  for (const b of tile.blobs) {
    const x = (b[0] + 0.5) * s;
    const y = (b[1] + 0.5) * s;
    const r = Math.max(1.5, (b[2] || 1) * s);
    g.beginPath();
    g.arc(x, y, r, 0, Math.PI * 2);
    g.fill();
    g.beginPath();
    g.arc(x, y, r + 2, 0, Math.PI * 2);
    g.stroke();
  }
  setText(tile.stats, tile.statsText || 'no status yet');
  tile.state.blobsDrawn = tile.blobs.length;
  tile.dirty = false;
}

export function createCameraTiles(container, ctx) {
  let tiles = new Map();

  function onHello(h) {
    for (const t of tiles.values()) clearInterval(t.timer);
    tiles = new Map(h.rig.cameras.map((c) => [c.id, makeTile(c, ctx)]));
    container.replaceChildren(...[...tiles.values()].map((t) => t.node));
    ctx.state.cameraTiles = [...tiles.values()].map((t) => t.state);
    setText(document.querySelector('#camera-count'), `${tiles.size}`);
  }

  function onFrame(f) {
    for (const c of f.cameras) {
      const t = tiles.get(c.id);
      if (!t) continue;
      t.blobs = c.blobs;
      t.dirty = true;
    }
  }

  function onStatus(s) {
    for (const c of s.cameras) {
      const t = tiles.get(c.id);
      if (!t) continue;
      t.statsText = `${formatNumber(c.fps, 0)} fps · ${formatNumber(c.drops, 0)} drops · ` +
        `${formatUs(c.latency_us)} · ${formatNumber(c.blobs_per_frame, 1)} blobs` +
        (c.masked_px > 0 ? ` · ${c.masked_px} px masked` : '');
      t.sync.dataset.sync = c.sync || 'unknown';
      t.sync.title = `sync: ${c.sync || 'unknown'}`;
      for (const f of FIELDS) {
        const input = t.inputs[f.key];
        const v = c[f.key];
        // The detector may run on an automatic threshold: shown, not a number.
        input.placeholder = typeof v === 'string' ? v : '';
        if (typeof v === 'string' && document.activeElement !== input) input.value = '';
        if (typeof v !== 'number') continue;
        input.dataset.server = String(v);
        // Never overwrite what the operator is typing.
        if (document.activeElement !== input && !input.classList.contains('pending')) input.value = String(v);
      }
      t.dirty = true;
    }
  }

  function onThumbnail(m) {
    const t = tiles.get(m.camera);
    if (!t || !t.thumbOn) return;
    const img = new Image();
    img.onload = () => {
      if (!t.thumbOn) return;
      t.thumb = img;
      t.dirty = true;
    };
    img.onerror = () => ctx.error(`thumbnail of ${m.camera} is not a PNG`);
    img.src = `data:image/png;base64,${m.png_base64}`;
  }

  // From the render loop: redraw only tiles whose content changed.
  function render() {
    for (const t of tiles.values()) if (t.dirty) draw(t);
  }

  return { onHello, onFrame, onStatus, onThumbnail, render };
}
