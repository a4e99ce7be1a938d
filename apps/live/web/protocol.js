// Checks and normalises the live console's messages (docs/live-protocol.md).
// The server is written separately from this page, so shapes are checked once
// here, at the boundary: a message that fails is reported and never half
// applied, and the UI code after it can rely on fields being present.

export class ProtocolError extends Error {}

const isObj = (v) => v !== null && typeof v === 'object' && !Array.isArray(v);
const isNum = (v) => typeof v === 'number' && Number.isFinite(v);
const isStr = (v) => typeof v === 'string';
const num = (v, d = null) => (isNum(v) ? v : d);
const integer = (v, d = null) => (Number.isInteger(v) ? v : d);
const str = (v, d = '') => (isStr(v) ? v : d);
const bool = (v) => v === true;
const strings = (v) => (Array.isArray(v) ? v.filter(isStr) : []);

function need(cond, what) {
  if (!cond) throw new ProtocolError(what);
}

// An optional field may be absent or null, but when present it must have the
// right kind: a present-but-wrong field means the two sides disagree.
function optArray(msg, key) {
  const v = msg[key];
  if (v === undefined || v === null) return [];
  need(Array.isArray(v), `${key} is not an array`);
  return v;
}

function numbers(v, n) {
  return Array.isArray(v) && v.length >= n && v.slice(0, n).every(isNum);
}

// (0,0) is the centre of the top-left pixel, so the principal point of an
// ideal camera sits at ((w-1)/2, (h-1)/2).
function rigCamera(c, i) {
  need(isObj(c) && isStr(c.id) && c.id !== '', `rig.cameras[${i}] has no id`);
  const w = num(c.width_px);
  const h = num(c.height_px);
  need(w > 0 && h > 0, `rig camera ${c.id} has no size`);
  const pose = c.cam_from_world;
  const hasPose = isObj(pose) && numbers(pose.rotation_wxyz, 4) && numbers(pose.translation_m, 3);
  return {
    id: c.id,
    width_px: w,
    height_px: h,
    fx_px: num(c.fx_px, w),
    fy_px: num(c.fy_px, num(c.fx_px, w)),
    cx_px: num(c.cx_px, (w - 1) / 2),
    cy_px: num(c.cy_px, (h - 1) / 2),
    cam_from_world: hasPose
      ? { rotation_wxyz: pose.rotation_wxyz.slice(0, 4), translation_m: pose.translation_m.slice(0, 3) }
      : null,
    position_in_world_m: numbers(c.position_in_world_m, 3) ? c.position_in_world_m.slice(0, 3) : null,
  };
}

// Rigid bodies as the station defined them: name and markers in the body
// frame (mm). One bad body is dropped and counted, never the hello.
function rigidBodies(v) {
  const out = { bodies: [], problems: [], dropped: 0 };
  if (v === undefined || v === null) return out;
  if (!isObj(v)) { out.dropped++; return out; }
  out.problems = strings(v.problems);
  if (v.bodies === undefined || v.bodies === null) return out;
  if (!Array.isArray(v.bodies)) { out.dropped++; return out; }
  const names = new Set();
  for (const b of v.bodies) {
    const ok = isObj(b) && isStr(b.name) && b.name !== '' && !names.has(b.name) &&
      Array.isArray(b.markers_mm) && b.markers_mm.every((p) => numbers(p, 3));
    if (!ok) { out.dropped++; continue; }
    names.add(b.name);
    out.bodies.push({ name: b.name, markers_mm: b.markers_mm.map((p) => p.slice(0, 3)) });
  }
  return out;
}


function hello(m) {
  need(isObj(m.rig) && Array.isArray(m.rig.cameras), 'hello has no rig.cameras');
  const cameras = m.rig.cameras.map(rigCamera);
  need(new Set(cameras.map((c) => c.id)).size === cameras.length, 'hello has duplicate camera ids');
  const bones = optArray(m, 'bones').filter(
    (b) => Array.isArray(b) && Number.isInteger(b[0]) && Number.isInteger(b[1]) && b[0] >= 0 && b[1] >= 0,
  );
  return {
    type: 'hello',
    version: num(m.version, 1),
    source: str(m.source),
    scene: str(m.scene),
    scenes: strings(m.scenes),
    rig: { up_axis: str(m.rig.up_axis, 'Z'), cameras },
    marker_names: strings(m.marker_names),
    bones: bones.map((b) => [b[0], b[1]]),
    segment_names: strings(m.segment_names),
    schema: integer(m.schema),
    rigid_bodies: rigidBodies(m.rigid_bodies),
  };
}

export const BODY_STATES = ['tracked', 'two_markers', 'predicted', 'lost'];

// One rigid body's pose in a frame. A lost body may come without a pose; any
// other needs a position and a usable quaternion (normalised here).
function frameBody(b) {
  if (!isObj(b) || !Number.isInteger(b.id) || b.id < 0 || !isStr(b.state)) return null;
  const lost = b.state === 'lost';
  let p = null;
  let q = null;
  if (numbers(b.p, 3) && numbers(b.q, 4)) {
    const n = Math.hypot(b.q[0], b.q[1], b.q[2], b.q[3]);
    if (n > 1e-6) {
      p = b.p.slice(0, 3);
      q = [b.q[0] / n, b.q[1] / n, b.q[2] / n, b.q[3] / n];
    }
  }
  if (!p && !lost) return null;
  return {
    id: b.id,
    name: str(b.name),
    state: b.state,
    markers: Number.isInteger(b.markers) && b.markers >= 0 ? b.markers : 0,
    p,
    q,
    residual_mm: num(b.residual_mm),
  };
}

// Frames arrive up to 60 times a second: a single bad entry is dropped (and
// counted) rather than losing the whole frame set.
function frame(m) {
  need(Number.isInteger(m.frame), 'frame has no frame number');
  let dropped = 0;
  const cameras = optArray(m, 'cameras').filter((c) => isObj(c) && isStr(c.id)).map((c) => {
    const blobs = Array.isArray(c.blobs) ? c.blobs.filter((b) => numbers(b, 2)) : [];
    return { id: c.id, blobs };
  });
  const markers = [];
  for (const mk of optArray(m, 'markers')) {
    if (!numbers(mk, 3)) { dropped++; continue; }
    const label = Number.isInteger(mk[3]) && mk[3] >= 0 ? mk[3] : -1;
    const body = Number.isInteger(mk[4]) && mk[4] >= 0 ? mk[4] : -1;
    markers.push([mk[0], mk[1], mk[2], label, body]);
  }
  const joints = optArray(m, 'joints').map((j) => (numbers(j, 3) ? j : null));
  const bodies = [];
  let bodiesDropped = 0;
  for (const b of optArray(m, 'bodies')) {
    const body = frameBody(b);
    if (body) bodies.push(body);
    else bodiesDropped++;
  }
  return {
    type: 'frame',
    schema: integer(m.schema),
    frame: m.frame,
    time_s: num(m.time_s),
    latency_us: num(m.latency_us),
    // host CLOCK_MONOTONIC, microseconds: exposure, set complete, message sent
    exposure_us: num(m.exposure_us),
    complete_us: num(m.complete_us),
    sent_us: num(m.sent_us),
    cameras,
    markers,
    joints,
    bodies,
    dropped,
    bodies_dropped: bodiesDropped,
  };
}

function histogram(h) {
  if (!isObj(h)) return { edges: [], counts: [] };
  return {
    edges: Array.isArray(h.edges) ? h.edges.map((e) => num(e, 0)) : [],
    counts: Array.isArray(h.counts) ? h.counts.map((c) => Math.max(0, num(c, 0))) : [],
  };
}

function status(m) {
  const cameras = optArray(m, 'cameras').filter((c) => isObj(c) && isStr(c.id));
  const p = isObj(m.pipeline) ? m.pipeline : {};
  const cov = isObj(m.coverage) ? m.coverage : {};
  const job = isObj(m.job) && isStr(m.job.kind) ? m.job : null;
  const take = isObj(m.take) && isStr(m.take.name) ? m.take : null;
  return {
    type: 'status',
    mode: str(m.mode, 'preview'),
    scene: str(m.scene),
    cameras,
    pipeline: {
      sets: num(p.sets, 0),
      latency_median_us: num(p.latency_median_us),
      latency_p99_us: num(p.latency_p99_us),
      latency_histogram_us: histogram(p.latency_histogram_us),
    },
    sync: isObj(m.sync) ? m.sync : {},
    take: take && {
      name: take.name, elapsed_s: num(take.elapsed_s, 0), sets: num(take.sets, 0), drops: num(take.drops, 0), bytes: num(take.bytes),
    },
    disk_free_bytes: num(m.disk_free_bytes),
    coverage: {
      grid: Number.isInteger(cov.grid) && cov.grid > 0 ? cov.grid : 8,
      needed: num(cov.needed, 0),
      cameras: (Array.isArray(cov.cameras) ? cov.cameras : []).filter((c) => isObj(c) && isStr(c.id)).map((c) => ({
        id: c.id,
        samples: num(c.samples, 0),
        cells: Array.isArray(c.cells) ? c.cells.map((x) => Math.max(0, num(x, 0))) : [],
      })),
    },
    rig: isObj(m.rig) ? m.rig : {},
    job: job && {
      kind: job.kind,
      take: isStr(job.take) ? job.take : null,
      state: str(job.state, 'running'),
      progress: str(job.progress),
      fraction: num(job.fraction),
      message: str(job.message),
    },
    clients: optArray(m, 'clients').filter(isObj),
    // the OSC / ZeroMQ outputs (--osc, --zmq)
    streams: optArray(m, 'streams').filter((x) => isObj(x) && isStr(x.name) && x.name !== '').map((x) => ({
      name: x.name,
      published: num(x.published, 0),
      sent: num(x.sent, 0),
      dropped: num(x.dropped, 0),
      errors: num(x.errors, 0),
    })),
    console: isObj(m.console) ? m.console : null, // the server's view of the console feed
    warnings: strings(m.warnings),
  };
}

// A file name becomes part of a download URL, so anything that could leave the
// take's folder is dropped here.
const safeFile = (f) => isStr(f) && f !== '' && !f.includes('/') && !f.includes('\\') && !f.startsWith('.');

function takes(m) {
  need(Array.isArray(m.takes), 'takes has no takes array');
  return {
    type: 'takes',
    takes: m.takes.filter((t) => isObj(t) && isStr(t.name) && t.name !== '').map((t) => ({
      name: t.name,
      sets: num(t.sets, 0),
      seconds: num(t.seconds, 0),
      reconstructed: bool(t.reconstructed),
      files: (Array.isArray(t.files) ? t.files : []).filter(safeFile),
    })),
  };
}

// Only links into the server's own /api/ survive (they get the token added).
const safeApiPath = (p) => isStr(p) && p.startsWith('/api/') && !p.includes('..') && !p.includes('//');

// Reports carry more than the doc lists (frames_used, fit_rms_mm, coverage
// images); what is there is kept, so the page shows what the server knows.
function report(m) {
  need(isStr(m.kind) && m.kind !== '', 'report has no kind');
  const vt = isObj(m.vs_truth) ? m.vs_truth : null;
  const base = {
    type: 'report',
    kind: m.kind,
    text: str(m.text),
    frames_used: num(m.frames_used),
    vs_truth: vt && { position_mm: num(vt.position_mm), rotation_deg: num(vt.rotation_deg) },
  };
  if (m.kind === 'floor') return { ...base, ok: bool(m.ok), fit_rms_mm: num(m.fit_rms_mm) };
  return {
    ...base,
    ok: m.ok === undefined ? true : bool(m.ok),
    grade: str(m.grade),
    rms_px: num(m.rms_px),
    cameras: optArray(m, 'cameras').filter((c) => isObj(c) && isStr(c.id)).map((c) => ({
      id: c.id, rms_px: num(c.rms_px), observations: num(c.observations, 0), coverage_fraction: num(c.coverage_fraction),
    })),
    coverage_images: strings(m.coverage_images).filter(safeApiPath),
  };
}

function thumbnail(m) {
  need(isStr(m.camera), 'thumbnail has no camera');
  need(isStr(m.png_base64) && /^[A-Za-z0-9+/]+={0,2}$/.test(m.png_base64), 'thumbnail has no PNG');
  return { type: 'thumbnail', camera: m.camera, width_px: num(m.width_px), height_px: num(m.height_px), png_base64: m.png_base64 };
}

function reply(m) {
  need(m.id === null || Number.isInteger(m.id), 'reply id is neither a number nor null');
  need(typeof m.ok === 'boolean', 'reply has no ok');
  return { type: 'reply', id: m.id, ok: m.ok, message: str(m.message) };
}

// The end of a define_rigid_body capture, to the client that asked.
function rigidBodyDefined(m) {
  need(isStr(m.name), 'rigid_body_defined has no name');
  need(typeof m.ok === 'boolean', 'rigid_body_defined has no ok');
  return { type: 'rigid_body_defined', name: m.name, ok: m.ok, message: str(m.message), problems: strings(m.problems) };
}

const NORMALISERS = {
  hello, frame, status, takes, report, thumbnail, reply, rigid_body_defined: rigidBodyDefined,
};

// Returns {ok:true, msg} or {ok:false, error, unknown}; `unknown` marks a type
// this page does not know (a newer server), which is not the server's fault.
export function parseMessage(data) {
  let m = data;
  if (typeof data === 'string') {
    try {
      m = JSON.parse(data);
    } catch (e) {
      return { ok: false, error: `not JSON: ${e.message}`, unknown: false };
    }
  }
  if (!isObj(m)) return { ok: false, error: 'message is not an object', unknown: false };
  if (!isStr(m.type)) return { ok: false, error: 'message has no type', unknown: false };
  const normalise = NORMALISERS[m.type];
  if (!normalise) return { ok: false, error: `unknown message type "${m.type}"`, unknown: true };
  try {
    return { ok: true, msg: normalise(m) };
  } catch (e) {
    if (e instanceof ProtocolError) return { ok: false, error: `${m.type}: ${e.message}`, unknown: false };
    throw e;
  }
}

// type/id/command are written last so arguments can never overwrite them.
export function buildCommand(id, command, args = {}) {
  if (!isStr(command) || command === '') throw new TypeError('command name must be a non-empty string');
  if (args !== undefined && args !== null && !isObj(args)) throw new TypeError('command arguments must be an object');
  return { ...(args || {}), type: 'command', id, command };
}

export function wsUrl(loc) {
  return `${loc.protocol === 'https:' ? 'wss' : 'ws'}://${loc.host}/ws${loc.search || ''}`;
}

// The token (if any) travels on every request, as the server demands it.
export function apiUrl(path, search) {
  if (!search) return path;
  return path + (path.includes('?') ? '&' + search.replace(/^\?/, '') : search);
}

export function takeFileUrl(take, file, search) {
  return apiUrl(`/api/takes/${encodeURIComponent(take)}/files/${encodeURIComponent(file)}`, search);
}

export function playbackUrl(take, search) {
  return apiUrl(`/api/takes/${encodeURIComponent(take)}/playback.json`, search);
}
