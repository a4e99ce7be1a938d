// How the console's calibration defaults were chosen: the guided flow
// (wand wave until every camera has N wand frames, Calibrate, the floor
// from 5 s of L-frame) over several simulator seeds and values of N,
// against the simulator's true rig. Prints one line per run and a table.
//   node --experimental-websocket scripts/live-calibration-sweep.mjs build/release/apps/mocap \
//     [seeds=1,2,3,4] [frames=400,1500,3000]
import { startLive, stopLive, waitFor } from '../tests/live/harness.mjs';

const seeds = (process.argv[3] || '1,2,3,4').split(',').map(Number);
const frameCounts = (process.argv[4] || '400,1500,3000').split(',').map(Number);

async function flow(seed, frames) {
  const live = await startLive(['--scene', 'wand', '--seed', String(seed), '--wand-frames', String(frames)]);
  const ws = new WebSocket(`ws://${live.host}/ws`);
  const last = {};
  ws.onmessage = (e) => {
    const m = JSON.parse(e.data);
    last[m.type === 'report' ? 'report_' + m.kind : m.type] = m;
  };
  await new Promise((r) => { ws.onopen = r; });
  let id = 0;
  const send = (command, args = {}) => ws.send(JSON.stringify({ type: 'command', id: ++id, command, ...args }));
  try {
    await waitFor('coverage', () => last.status && last.status.coverage.cameras.length > 0 &&
      last.status.coverage.cameras.every((c) => c.samples >= frames), 12000);
    send('calibrate');
    const wand = await waitFor('calibration', () => last.report_calibrate, 12000);
    send('floor');
    const floor = await waitFor('floor', () => last.report_floor, 12000);
    return { seed, frames, grade: wand.grade, wand_mm: wand.vs_truth.position_mm,
      wand_deg: wand.vs_truth.rotation_deg, floor_mm: floor.vs_truth.position_mm,
      floor_deg: floor.vs_truth.rotation_deg };
  } finally {
    ws.close();
    await stopLive(live);
  }
}

const rows = [];
for (const frames of frameCounts) {
  for (const seed of seeds) {
    const row = await flow(seed, frames);
    console.log(JSON.stringify(row));
    rows.push(row);
  }
}
console.log('\n| wand frames | seeds | grades | wand rig vs truth, worst camera (mm) | with the floor (mm) |');
console.log('|---|---|---|---|---|');
for (const frames of frameCounts) {
  const r = rows.filter((x) => x.frames === frames);
  const range = (k) => `${Math.min(...r.map((x) => x[k])).toFixed(2)}-${Math.max(...r.map((x) => x[k])).toFixed(2)}`;
  console.log(`| ${frames} | ${r.length} | ${[...new Set(r.map((x) => x.grade))].join(', ')} | ${range('wand_mm')} | ${range('floor_mm')} |`);
}
process.exit(0);
