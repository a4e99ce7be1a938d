// The live console page: one connection, messages dispatched to the panels,
// one render loop (3-D view, camera tiles, playback clock).

import { Connection } from './connection.js';
import { wsUrl, apiUrl } from './protocol.js';
import { createState, pushBounded, MAX_REPLIES, MAX_ERRORS } from './state.js';
import { $, setText } from './ui/dom.js';
import { createToaster } from './ui/toast.js';
import { createTopbar } from './ui/topbar.js';
import { createCameraTiles } from './ui/camera_tiles.js';
import { createCalibration } from './ui/calibration.js';
import { createTakes } from './ui/takes.js';
import { createHealth } from './ui/health.js';
import { createPlayer } from './ui/player.js';
import { createRigidBodies } from './ui/rigid_bodies.js';
import { createView } from './view/view3d.js';

const state = createState();
const toast = createToaster($('#toasts'));
const search = location.search; // carries ?token=T when the server wants one
let latestLatencyUs = null; // of the last frame, for the top bar

function error(text) {
  pushBounded(state.errors, { time: Date.now(), text }, MAX_ERRORS);
  console.warn('[mocap]', text);
}
window.addEventListener('error', (e) => error(`page: ${e.message}`));
window.addEventListener('unhandledrejection', (e) => error(`page: ${e.reason && e.reason.message ? e.reason.message : e.reason}`));

const conn = new Connection({
  url: wsUrl(location),
  createSocket: (url) => new WebSocket(url),
  onMessage: dispatch,
  onError: (text, unknown) => (unknown ? console.debug('[mocap]', text) : error(`server message rejected: ${text}`)),
  onState: onConnection,
});

// Commands from the page's own controls: failures are toasted (failing
// replies in dispatch, lost connections here); resolves to the reply or null.
async function command(name, args = {}) {
  try {
    return await conn.send(name, args);
  } catch (e) {
    toast(e.message);
    error(e.message);
    return null;
  }
}

// Resolves once pred() holds (checked every 100 ms) or after timeoutMs.
function waitFor(pred, timeoutMs) {
  return new Promise((resolve) => {
    const t0 = performance.now();
    const check = () => (pred() || performance.now() - t0 >= timeoutMs ? resolve(pred()) : setTimeout(check, 100));
    check();
  });
}

const ctx = {
  state, command, toast, error, waitFor, search,
  apiUrl: (path) => apiUrl(path, search),
  startPlayback: (take) => player.start(take),
};
const view = createView($('#view3d'), state, { onSelect: (sel) => rigidBodies.onSelection(sel) });
const topbar = createTopbar(ctx);
const tiles = createCameraTiles($('#camera-tiles'), ctx);
const calibration = createCalibration(ctx);
const takes = createTakes(ctx);
const health = createHealth(ctx);
const player = createPlayer(ctx, view);
const rigidBodies = createRigidBodies(ctx, view);

function onConnection(c) {
  state.connection = { state: c.state, retryInMs: c.retryInMs };
  state.connected = c.state === 'open';
  topbar.onConnection(c);
  rigidBodies.onConnection(c);
  if (state.connected) command('takes');
}

function dispatch(msg, commandName) {
  switch (msg.type) {
    case 'hello':
      state.hello = msg;
      topbar.onHello(msg);
      tiles.onHello(msg);
      view.onHello(msg);
      calibration.onHello(msg);
      rigidBodies.onHello(msg);
      break;
    case 'frame':
      state.framesReceived++;
      state.framesDropped += msg.dropped;
      state.bodiesDropped += msg.bodies_dropped;
      state.lastFrame = msg;
      tiles.onFrame(msg);
      view.onFrame(msg);
      rigidBodies.onFrame(msg);
      latestLatencyUs = msg.latency_us;
      break;
    case 'status':
      state.lastStatus = msg;
      topbar.onStatus(msg);
      tiles.onStatus(msg);
      calibration.onStatus(msg);
      takes.onStatus(msg);
      health.onStatus(msg);
      break;
    case 'takes':
      state.takes = msg.takes;
      takes.onTakes(msg.takes);
      break;
    case 'report':
      state.lastReport[msg.kind] = msg;
      calibration.onReport(msg);
      break;
    case 'rigid_body_defined':
      state.lastRigidBodyDefined = msg;
      rigidBodies.onDefined(msg);
      break;
    case 'thumbnail':
      tiles.onThumbnail(msg);
      break;
    case 'reply':
      pushBounded(state.replies, { ...msg, command: commandName }, MAX_REPLIES);
      if (!msg.ok) {
        const what = commandName || (msg.id === null ? 'malformed command' : `command ${msg.id}`);
        toast(`${what}: ${msg.message || 'failed'}`);
        error(`${what} failed: ${msg.message}`);
      }
      break;
    default:
      break;
  }
}

// View toolbar toggles: each button carries data-option and aria-pressed.
for (const btn of document.querySelectorAll('#view-toolbar [data-option]')) {
  btn.addEventListener('click', () => {
    const on = btn.getAttribute('aria-pressed') !== 'true';
    btn.setAttribute('aria-pressed', String(on));
    view.setOption(btn.dataset.option, on);
  });
}
$('#reset-view').addEventListener('click', () => view.resetView());
$('#mask').addEventListener('click', async () => {
  const r = await command('mask');
  if (r && r.ok) toast(r.message || 'learning static reflections…', 'info');
});
$('#clear-mask').addEventListener('click', () => command('clear_mask'));

// Render fps over the last second, from requestAnimationFrame itself.
let fpsFrames = 0;
let fpsSince = performance.now();
function loop(now) {
  player.tick(now);
  view.render();
  tiles.render();
  fpsFrames++;
  if (now - fpsSince >= 1000) {
    state.view.fps = Math.round((fpsFrames * 1000) / (now - fpsSince));
    fpsFrames = 0;
    fpsSince = now;
    topbar.onView(state.view.fps, latestLatencyUs);
    const v = state.view;
    setText($('#view-stats'), `${v.markersShown} markers · ${v.labelledShown} labelled · ${v.bonesShown} bones · ` +
      `${v.trailsShown} trails` + (v.bodiesShown ? ` · ${v.bodiesShown} bodies` : ''));
  }
  requestAnimationFrame(loop);
}
requestAnimationFrame(loop);

window.mocapConsole = state;
// For tests: the raw command, resolving to the server's reply (ok or not).
state.send = (name, args) => conn.send(name, args);
// For tests: select a point as a click on a marker there would ([x, y, z] in
// metres, or null to clear); and where a world point is on the page.
state.selectPoint = (p) => view.select(p);
state.projectPoint = (p) => view.projectPoint(p);
conn.start();
