// The console's WebSocket as a data API, read by an independent client:
// the `ws` package (npm, apps/live/package-lock.json) against `mocap live`
// on the simulator's drones. The client subscribes to every frame set and
// checks the schema, that every frame set arrived (a gap only where the
// station counted a drop), three rigid bodies, the markers that carry
// their index, and the tracked poses against the simulator's truth (the
// same scene from `mocap simulate`). Meanwhile another client floods
// commands: the data client and capture lose nothing by it.
//   node stream_ws_test.mjs MOCAP
import { execFileSync } from 'node:child_process';
import { mkdtempSync, readFileSync, existsSync } from 'node:fs';
import { createRequire } from 'node:module';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { startLive, stopLive, waitFor, check, kSkip, mocapBinary } from './harness.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const liveDir = path.join(here, '..', '..', 'apps', 'live');
const FRAMES = 600;
const FPS = 120;

async function loadWs() {
  if (!existsSync(path.join(liveDir, 'node_modules', 'ws'))) return null;
  const require = createRequire(path.join(liveDir, 'package.json'));
  return (await import(require.resolve('ws'))).default;
}

// props_truth.csv of the scene `mocap live --seed 1` films first (60 s).
function truthOf(dir) {
  execFileSync(mocapBinary(), ['simulate', '--default-rig', '--scene', 'props', '--seconds', '60',
    '--seed', '1', '--no-frames', '--out', dir], { stdio: 'ignore' });
  const lines = readFileSync(path.join(dir, 'props_truth.csv'), 'utf8').trim().split('\n');
  const head = lines[0].split(',');
  const col = (name) => head.indexOf(name);
  const rows = new Map();
  let lastTime = 0;
  for (const line of lines.slice(1)) {
    const v = line.split(',');
    const sample = Number(v[col('sample')]);
    lastTime = Math.max(lastTime, Number(v[col('time_s')]));
    if (!rows.has(sample)) rows.set(sample, {});
    rows.get(sample)[v[col('prop')]] = {
      p: ['x_m', 'y_m', 'z_m'].map((k) => Number(v[col(k)])),
      q: ['qw', 'qx', 'qy', 'qz'].map((k) => Number(v[col(k)])),
    };
  }
  return { rows, rate: (rows.size - 1) / lastTime };
}

function poseError(truth, frame, name, p, q) {
  const t = truth.rows.get(Math.round((frame / FPS) * truth.rate))[name];
  const dp = Math.hypot(t.p[0] - p[0], t.p[1] - p[1], t.p[2] - p[2]);
  const dot = Math.min(1, Math.abs(t.q.reduce((s, x, i) => s + x * q[i], 0)));
  return [dp, (2 * Math.acos(dot) * 180) / Math.PI];
}

function connect(WebSocket, live) {
  return new Promise((resolve, reject) => {
    const ws = new WebSocket(`ws://${live.host}/ws`);
    ws.on('open', () => resolve(ws));
    ws.on('error', reject);
  });
}

async function main() {
  const WebSocket = await loadWs();
  if (!WebSocket) {
    console.log('SKIP: apps/live/node_modules/ws missing (bash scripts/setup.sh runs npm ci)');
    process.exit(kSkip);
  }
  const truth = truthOf(path.join(mkdtempSync(path.join(tmpdir(), 'mocap-ws-')), 'truth'));
  const live = await startLive(['--scene', 'props', '--seed', '1']);
  const data = await connect(WebSocket, live);
  const frames = [];
  const stats = { bodies: 0, tracked: 0, off: 0, worstMm: 0, badSchema: 0, badMarkers: 0 };
  let status = null;
  let dataId = null;  // the server's id of this client, from the reply to subscribe
  data.on('message', (raw) => {
    const m = JSON.parse(raw.toString());
    if (m.type === 'status') status = m;
    if (m.type === 'reply' && m.id === 1) dataId = Number((m.message.match(/client (\d+)/) || [])[1]);
    // Frames before the subscription took effect come at the display rate.
    if (m.type !== 'frame' || dataId === null || frames.length >= FRAMES) return;
    frames.push(m.frame);
    if (m.schema !== 1 || !(m.sent_us >= m.complete_us && m.complete_us >= m.exposure_us)) {
      stats.badSchema++;
    }
    const carry = new Map();
    for (const mk of m.markers) carry.set(mk[4], (carry.get(mk[4]) || 0) + 1);
    for (const b of m.bodies) {
      stats.bodies++;
      if ((b.state === 'tracked' || b.state === 'two_markers') && carry.get(b.id) !== b.markers) {
        stats.badMarkers++;
      }
      if (b.state !== 'tracked') continue;
      stats.tracked++;
      const [dp, da] = poseError(truth, m.frame, b.name, b.p, b.q);
      stats.worstMm = Math.max(stats.worstMm, dp * 1e3);
      if (dp > 0.002 || da > 1.0) console.log(`frame ${m.frame} ${b.name}: off by ${(dp * 1e3).toFixed(2)} mm ${da.toFixed(2)} deg (${b.markers} markers, residual ${b.residual_mm} mm)`);
      if (dp > 0.002 || da > 1.0) stats.off++;
    }
  });
  data.send(JSON.stringify({ type: 'command', id: 1, command: 'subscribe', every_frame: true }));
  // The flooder: 10000 commands a second, never reading a reply.
  const flood = await connect(WebSocket, live);
  const floodTimer = setInterval(() => {
    for (let i = 0; i < 100; ++i) flood.send('{"type":"command","id":1,"command":"takes"}');
  }, 10);
  await waitFor(`${FRAMES} frame sets`, () => frames.length >= FRAMES, 3600);
  status = null;  // the counts as of after the frames
  const seen = await waitFor('a status after the frames', () => status);
  clearInterval(floodTimer);
  flood.terminate();
  data.close();
  const code = await stopLive(live);

  const sorted = [...new Set(frames)].sort((a, b) => a - b);
  const missing = [];
  for (let i = 1; i < sorted.length; ++i) for (let f = sorted[i - 1] + 1; f < sorted[i]; ++f) missing.push(f);
  if (missing.length) console.log(`missing frame sets: ${missing.slice(0, 20).join(' ')}; sync ${JSON.stringify(seen.sync)}`);
  const gaps = sorted[sorted.length - 1] - sorted[0] + 1 - sorted.length;
  const dataClient = seen.clients.find((c) => c.id === dataId);
  check(dataClient, `no client ${dataId} in the status: ${JSON.stringify(seen.clients)}`);
  const dropped = seen.console.sets_dropped + dataClient.dropped;
  console.log(`ws: ${frames.length} frame sets, gaps ${gaps} (station dropped ${dropped}: console ${seen.console.sets_dropped}, client ${dataClient.dropped}); bodies ` +
    `tracked ${stats.tracked}/${stats.bodies}, worst ${stats.worstMm.toFixed(2)} mm; capture drops ` +
    `${seen.cameras.map((c) => c.drops).join(' ')}`);
  check(code === 0, `mocap live exited ${code}:\n${live.stderr()}`);
  check(stats.badSchema === 0, `${stats.badSchema} frames not schema 1 or with times out of order`);
  check(stats.badMarkers === 0, `${stats.badMarkers} bodies whose markers-used count differs`);
  check(gaps <= dropped, `${gaps} frame sets missing, the station dropped ${dropped}`);
  check(stats.bodies === 3 * FRAMES, `${stats.bodies} bodies in ${FRAMES} frames, not 3 each`);
  check(stats.tracked >= 0.9 * stats.bodies, `tracked ${stats.tracked} of ${stats.bodies}`);
  check(stats.off <= 0.01 * stats.tracked, `${stats.off} tracked poses off the truth by > 2 mm / 1 deg`);
  check(seen.console.bad_commands > 1000, `the flood was not refused: ${JSON.stringify(seen.console)}`);
  // Capture beside the flood: none dropped on an idle machine; a busy one
  // (the suite beside stress-ng) may drop a few of its own (2% seen beside a
  // clang build), a flood that held the pipeline would drop most.
  check(seen.cameras.every((c) => c.drops <= 0.1 * c.frames),
    `capture dropped frames beside the flood: ${JSON.stringify(seen.cameras)}`);
  console.log('PASS');
}

main().catch((e) => {
  console.error('FAIL:', e.message);
  process.exit(1);
});
