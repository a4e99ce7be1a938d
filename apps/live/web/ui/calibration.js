// Calibration as four numbered steps: wand wave (coverage), calibrate, floor,
// save. Each step shows when it is done (status.rig flags), so the person
// always knows what comes next.

import { $, el, setText, setClass, setProgress } from './dom.js';
import { cellColor, cellTarget, normaliseCells, coveredFraction, samplesEnough, cellRects } from '../coverage.js';
import { formatNumber } from '../format.js';

const GRID_W = 96;
const SCENE_WAIT_MS = 3000; // longest wait for the simulator to show the L-frame

function drawGrid(canvas, cells, grid, target) {
  const g = canvas.getContext('2d');
  g.clearRect(0, 0, canvas.width, canvas.height);
  for (const r of cellRects(grid, canvas.width, canvas.height)) {
    g.fillStyle = cellColor(cells[r.index], target);
    g.fillRect(r.x + 0.5, r.y + 0.5, r.w - 1, r.h - 1);
  }
}

export function createCalibration(ctx) {
  const grids = $('#coverage-grids');
  const wandHint = $('#wand-hint');
  const floorHint = $('#floor-hint');
  const calProgress = $('#calibrate-progress');
  const floorProgress = $('#floor-progress');
  let cams = new Map();
  let floorBusy = false;

  // The server offers scenes only for the simulator.
  const isSim = () => Boolean(ctx.state.hello && (ctx.state.hello.source === 'sim' || ctx.state.hello.scenes.length > 0));
  const scene = () => (ctx.state.lastStatus && ctx.state.lastStatus.scene) || (ctx.state.hello && ctx.state.hello.scene);

  $('#reset-coverage').addEventListener('click', () => ctx.command('reset_coverage'));
  $('#calibrate').addEventListener('click', () => ctx.command('calibrate'));
  $('#save-rig').addEventListener('click', async () => {
    const r = await ctx.command('save_rig');
    if (r && r.ok) ctx.toast(r.message || 'rig saved', 'info');
  });
  $('#wand-scene').addEventListener('click', () => ctx.command('scene', { scene: 'wand' }));
  $('#floor').addEventListener('click', setFloor);

  // The floor is found from the L-frame in view; in the simulator that needs
  // the lframe scene, so switch to it first and wait until it is running.
  async function setFloor() {
    if (floorBusy) return;
    floorBusy = true;
    $('#floor').disabled = true;
    try {
      if (isSim() && scene() !== 'lframe' && ctx.state.hello.scenes.includes('lframe')) {
        setText(floorHint, 'Switching the simulator to the L-frame scene first…');
        const r = await ctx.command('scene', { scene: 'lframe' });
        if (!r || !r.ok) return;
        await ctx.waitFor(() => scene() === 'lframe', SCENE_WAIT_MS);
        await new Promise((r) => setTimeout(r, 500)); // a few frame sets of the L-frame
      }
      setText(floorHint, 'Finding the floor from the L-frame…');
      await ctx.command('floor');
    } finally {
      floorBusy = false;
      $('#floor').disabled = false;
      updateHints();
    }
  }

  function updateHints() {
    const sim = isSim();
    const sc = scene();
    wandHint.hidden = !(sim && sc !== 'wand');
    if (!floorBusy) {
      setText(floorHint, sim && sc !== 'lframe'
        ? 'Simulator: Set floor switches the scene to the L-frame first.'
        : 'Place the L-frame on the floor at the origin, in view of the cameras.');
    }
  }

  function onHello(h) {
    cams = new Map(h.rig.cameras.map((c) => {
      const canvas = el('canvas', { width: GRID_W, height: Math.round((GRID_W * c.height_px) / c.width_px) });
      const samples = el('span', { class: 'samples', text: '0' });
      const node = el('div', { class: 'coverage-cam', dataset: { camera: c.id } },
        el('div', { class: 'coverage-label' }, el('span', { text: c.id }), samples), canvas);
      return [c.id, { canvas, samples, node }];
    }));
    grids.replaceChildren(...[...cams.values()].map((c) => c.node));
    updateHints();
  }

  function onStatus(s) {
    const cov = s.coverage;
    let allEnough = cov.cameras.length > 0;
    for (const c of cov.cameras) {
      const v = cams.get(c.id);
      if (!v) continue;
      const cells = normaliseCells(c.cells, cov.grid);
      drawGrid(v.canvas, cells, cov.grid, cellTarget(cov.needed, cells.length));
      const enough = samplesEnough(c.samples, cov.needed);
      allEnough = allEnough && enough;
      setText(v.samples, `${formatNumber(c.samples)} / ${formatNumber(cov.needed)}`);
      setClass(v.samples, 'enough', enough);
      v.canvas.title = `${Math.round(coveredFraction(cells) * 100)}% of the image covered`;
    }
    const rig = s.rig;
    setClass($('#step-wand'), 'done', allEnough);
    setClass($('#step-calibrate'), 'done', rig.calibrated === true);
    setClass($('#step-floor'), 'done', rig.floor_set === true);
    setClass($('#step-save'), 'done', rig.saved === true);
    const flags = [['calibrated', 'Calibrated'], ['floor_set', 'Floor set'], ['saved', 'Saved']];
    $('#rig-flags').replaceChildren(...flags.map(([k, label]) =>
      el('span', { class: `flag ${rig[k] ? 'on' : 'off'}`, dataset: { flag: k }, text: label })));
    setText($('#rig-path'), rig.path ? `rig file: ${rig.path}` : '');

    const job = s.job;
    const running = job && job.state === 'running';
    $('#calibrate').disabled = Boolean(running);
    $('#floor').disabled = floorBusy || Boolean(running);
    showJob(calProgress, job && job.kind === 'calibrate' ? job : null);
    showJob(floorProgress, job && job.kind === 'floor' ? job : null);
    updateHints();
  }

  function showJob(node, job) {
    node.hidden = !job;
    if (!job) return;
    const text = job.state === 'failed' ? `failed: ${job.message || job.progress}`
      : job.state === 'done' ? (job.message || 'done') : (job.progress || 'running…');
    setProgress(node, job.state === 'running' ? job.fraction : 1, text);
    node.dataset.state = job.state;
  }

  const truthText = (vt) => vt && el('div', { class: 'vs-truth', text:
    `vs truth: ${formatNumber(vt.position_mm, 2)} mm, ${formatNumber(vt.rotation_deg, 3)}°` });

  function onReport(r) {
    if (r.kind === 'floor') {
      $('#floor-report').replaceChildren(el('div', { class: `report ${r.ok ? 'ok' : 'bad'}` },
        el('strong', { text: r.ok ? 'Floor set' : 'Floor not set' }),
        r.fit_rms_mm !== null && el('span', { class: 'muted', text: ` plane fit ${formatNumber(r.fit_rms_mm, 2)} mm RMS` }),
        truthText(r.vs_truth), r.text && el('pre', { text: r.text })));
      return;
    }
    if (r.kind !== 'calibrate') return;
    if (!r.ok) {
      $('#calibrate-report').replaceChildren(el('div', { class: 'report bad' },
        el('strong', { text: 'Calibration failed' }), el('pre', { text: r.text })));
      return;
    }
    const withCoverage = r.cameras.some((c) => c.coverage_fraction !== null);
    const rows = r.cameras.map((c) => el('tr', {},
      el('td', { text: c.id }), el('td', { text: formatNumber(c.rms_px, 3) }), el('td', { text: formatNumber(c.observations) }),
      withCoverage && el('td', { text: c.coverage_fraction === null ? '–' : `${Math.round(c.coverage_fraction * 100)}%` })));
    const images = r.coverage_images.map((src) => el('a', {
      class: 'file', href: ctx.apiUrl(src), target: '_blank', rel: 'noopener', text: src.split('/').pop(),
    }));
    $('#calibrate-report').replaceChildren(el('div', { class: 'report' },
      el('div', { class: 'report-head' },
        el('span', { class: `grade grade-${r.grade || 'unknown'}`, text: r.grade || '?' }),
        el('span', { text: `RMS ${formatNumber(r.rms_px, 3)} px` }),
        r.frames_used !== null && el('span', { class: 'muted', text: `${formatNumber(r.frames_used)} frames` })),
      el('table', { class: 'rms-table' },
        el('thead', {}, el('tr', {}, el('th', { text: 'camera' }), el('th', { text: 'RMS px' }), el('th', { text: 'obs.' }),
          withCoverage && el('th', { text: 'coverage' }))),
        el('tbody', {}, rows)),
      truthText(r.vs_truth),
      images.length > 0 && el('div', { class: 'take-actions' }, 'coverage images:', images),
      r.text && el('details', {}, el('summary', { text: 'solver report' }), el('pre', { text: r.text }))));
  }

  return { onHello, onStatus, onReport };
}
