import { test } from 'node:test';
import assert from 'node:assert/strict';
import { parseMessage, buildCommand, wsUrl, apiUrl, takeFileUrl, playbackUrl } from '../protocol.js';

const camera = (id) => ({
  id, width_px: 640, height_px: 480, fx_px: 500, fy_px: 500, cx_px: 319.5, cy_px: 239.5,
  cam_from_world: { rotation_wxyz: [1, 0, 0, 0], translation_m: [0, 0, 3] },
  position_in_world_m: [0, 0, -3],
});
const hello = (over = {}) => JSON.stringify({
  type: 'hello', version: 1, source: 'sim', scene: 'wand', scenes: ['wand', 'lframe'],
  rig: { up_axis: 'Z', cameras: [camera('cam0'), camera('cam1')] },
  marker_names: ['LASI', 'RASI'], bones: [[0, 1], [1, null], [-1, 2]], segment_names: ['Hips', 'Spine'],
  ...over,
});

test('rejects text that is not a JSON object with a type', () => {
  assert.match(parseMessage('{"type":').error, /not JSON/);
  assert.equal(parseMessage('[1,2]').ok, false);
  assert.equal(parseMessage('null').ok, false);
  assert.match(parseMessage('{"frame":1}').error, /no type/);
  assert.equal(parseMessage('{"type":42}').ok, false);
});

test('unknown types are flagged as unknown, not as server errors', () => {
  const r = parseMessage('{"type":"future_thing"}');
  assert.equal(r.ok, false);
  assert.equal(r.unknown, true);
  assert.equal(parseMessage('{"type":"frame"}').unknown, false);
});

test('hello is normalised and bad bones are dropped', () => {
  const r = parseMessage(hello());
  assert.equal(r.ok, true);
  assert.equal(r.msg.rig.cameras.length, 2);
  assert.deepEqual(r.msg.bones, [[0, 1]]);
  assert.deepEqual(r.msg.rig.cameras[0].position_in_world_m, [0, 0, -3]);
});

test('hello without cameras, camera ids or sizes, or with duplicate ids, is rejected', () => {
  assert.match(parseMessage(hello({ rig: {} })).error, /rig.cameras/);
  assert.equal(parseMessage(hello({ rig: { cameras: [{ width_px: 640, height_px: 480 }] } })).ok, false);
  assert.equal(parseMessage(hello({ rig: { cameras: [{ id: 'c', width_px: 0, height_px: 480 }] } })).ok, false);
  assert.match(parseMessage(hello({ rig: { cameras: [camera('a'), camera('a')] } })).error, /duplicate/);
  assert.equal(parseMessage(hello({ bones: 'nope' })).ok, false);
});

test('hello camera without pose keeps null pose and default intrinsics', () => {
  const r = parseMessage(hello({ rig: { cameras: [{ id: 'c', width_px: 100, height_px: 50 }] } }));
  const c = r.msg.rig.cameras[0];
  assert.equal(c.cam_from_world, null);
  assert.equal(c.cx_px, 49.5);
  assert.equal(c.cy_px, 24.5);
});

test('frame needs an integer frame number; bad markers are dropped and counted', () => {
  assert.equal(parseMessage('{"type":"frame"}').ok, false);
  assert.equal(parseMessage('{"type":"frame","frame":"7"}').ok, false);
  assert.equal(parseMessage('{"type":"frame","frame":1.5}').ok, false);
  assert.equal(parseMessage('{"type":"frame","frame":1,"markers":{}}').ok, false);
  const r = parseMessage(JSON.stringify({
    type: 'frame', frame: 9, latency_us: 85,
    cameras: [{ id: 'cam0', blobs: [[1.5, 2.5, 3], ['x', 1], [4, 5]] }, { blobs: [] }],
    markers: [[1, 2, 3, 0], [1, 2], [4, 5, 6], [7, 8, 9, 2.5], 'm'],
    joints: [[0, 0, 1], null, [1, 'a', 2]],
  }));
  assert.equal(r.ok, true);
  assert.equal(r.msg.cameras.length, 1);
  assert.equal(r.msg.cameras[0].blobs.length, 2);
  assert.deepEqual(r.msg.markers, [[1, 2, 3, 0, -1], [4, 5, 6, -1, -1], [7, 8, 9, -1, -1]]);
  assert.equal(r.msg.dropped, 2);
  assert.deepEqual(r.msg.joints, [[0, 0, 1], null, null]);
});

test('status fills defaults so the UI can read every field', () => {
  const r = parseMessage('{"type":"status"}');
  assert.equal(r.ok, true);
  assert.equal(r.msg.mode, 'preview');
  assert.deepEqual(r.msg.warnings, []);
  assert.equal(r.msg.take, null);
  assert.equal(r.msg.job, null);
  assert.equal(r.msg.console, null);
  assert.equal(r.msg.coverage.grid, 8);
  assert.deepEqual(r.msg.pipeline.latency_histogram_us, { edges: [], counts: [] });
  assert.equal(parseMessage('{"type":"status","cameras":5}').ok, false);
});

test('takes: unsafe file names never reach a download link', () => {
  const r = parseMessage(JSON.stringify({ type: 'takes', takes: [
    { name: 't1', reconstructed: true, files: ['take.c3d', '../rig.yaml', 'a/b', '.hidden', 7] },
    { name: '' }, 'junk',
  ] }));
  assert.equal(r.msg.takes.length, 1);
  assert.deepEqual(r.msg.takes[0].files, ['take.c3d']);
  assert.equal(parseMessage('{"type":"takes"}').ok, false);
});

test('reply needs a boolean ok and an integer or null id', () => {
  assert.equal(parseMessage('{"type":"reply","id":3}').ok, false);
  assert.equal(parseMessage('{"type":"reply","id":"3","ok":true}').ok, false);
  assert.deepEqual(parseMessage('{"type":"reply","id":null,"ok":false}').msg,
    { type: 'reply', id: null, ok: false, message: '' });
});

test('report and thumbnail', () => {
  const cal = parseMessage('{"type":"report","kind":"calibrate","grade":"good","rms_px":0.2,"cameras":[{"id":"cam0","rms_px":0.1}],"vs_truth":null}');
  assert.equal(cal.msg.vs_truth, null);
  assert.equal(cal.msg.cameras[0].observations, 0);
  assert.equal(parseMessage('{"type":"report"}').ok, false);
  const extra = parseMessage(JSON.stringify({ type: 'report', kind: 'calibrate', ok: false, text: 'no wand seen',
    coverage_images: ['/api/calibration/cam0.png', '/api/../../etc', 'http://evil/x.png', '//evil/x.png'] })).msg;
  assert.equal(extra.ok, false);
  assert.deepEqual(extra.coverage_images, ['/api/calibration/cam0.png']);
  const floor = parseMessage('{"type":"report","kind":"floor","ok":true,"fit_rms_mm":0.4,"vs_truth":{"position_mm":1}}').msg;
  assert.equal(floor.fit_rms_mm, 0.4);
  assert.equal(floor.vs_truth.position_mm, 1);
  assert.equal(parseMessage('{"type":"report","kind":"floor","ok":1}').msg.ok, false);
  assert.equal(parseMessage('{"type":"thumbnail","camera":"cam0","png_base64":"<script>"}').ok, false);
  assert.equal(parseMessage('{"type":"thumbnail","camera":"cam0","png_base64":"iVBORw0KGgo="}').ok, true);
});

test('buildCommand: arguments cannot overwrite type, id or command', () => {
  assert.deepEqual(buildCommand(7, 'record', { take: 't1', id: 99, type: 'x', command: 'stop' }),
    { take: 't1', type: 'command', id: 7, command: 'record' });
  assert.throws(() => buildCommand(1, ''), TypeError);
  assert.throws(() => buildCommand(1, 'mask', [1]), TypeError);
});

test('URLs carry the token query string', () => {
  assert.equal(wsUrl({ protocol: 'http:', host: 'h:8080', search: '?token=abc' }), 'ws://h:8080/ws?token=abc');
  assert.equal(wsUrl({ protocol: 'https:', host: 'h', search: '' }), 'wss://h/ws');
  assert.equal(apiUrl('/api/x', '?token=t'), '/api/x?token=t');
  assert.equal(apiUrl('/api/x?a=1', '?token=t'), '/api/x?a=1&token=t');
  assert.equal(takeFileUrl('t 1', 'take.c3d', ''), '/api/takes/t%201/files/take.c3d');
  assert.equal(playbackUrl('t1', '?token=t'), '/api/takes/t1/playback.json?token=t');
});

const rigid = (bodies, problems) => ({ bodies, problems });
const drone = (name) => ({ name, markers_mm: [[0, 0, 0], [100, 0, 0], [0, 80, 10]] });

test('hello: schema and rigid bodies; bad bodies are dropped and counted', () => {
  const old = parseMessage(hello()).msg; // a server from before rigid bodies
  assert.equal(old.schema, null);
  assert.deepEqual(old.rigid_bodies, { bodies: [], problems: [], dropped: 0 });
  const r = parseMessage(hello({
    schema: 1,
    rigid_bodies: rigid([
      drone('drone1'),
      { name: 'drone2', markers_mm: [[1, 2, 3, 99], [4, 5, 6]] },
      { name: '', markers_mm: [] }, // no name
      { markers_mm: [[0, 0, 0]] },
      { name: 'bad', markers_mm: [[0, 0, 'x']] },
      { name: 'bad2', markers_mm: 'nope' },
      drone('drone1'), // duplicate
      null, 7, 'x',
    ], ['drone1 and drone2 are alike', 3, 'mirrored']),
  }));
  assert.equal(r.ok, true);
  assert.equal(r.msg.schema, 1);
  const rb = r.msg.rigid_bodies;
  assert.deepEqual(rb.bodies.map((b) => b.name), ['drone1', 'drone2']);
  assert.deepEqual(rb.bodies[1].markers_mm, [[1, 2, 3], [4, 5, 6]]);
  assert.equal(rb.dropped, 8);
  assert.deepEqual(rb.problems, ['drone1 and drone2 are alike', 'mirrored']);
});

test('hello: a malformed rigid_bodies never rejects the hello', () => {
  for (const bad of ['x', 7, [drone('a')], { bodies: 'x' }, { bodies: {} }]) {
    const r = parseMessage(hello({ rigid_bodies: bad }));
    assert.equal(r.ok, true, JSON.stringify(bad));
    assert.deepEqual(r.msg.rigid_bodies.bodies, []);
    assert.equal(r.msg.rigid_bodies.dropped, 1);
  }
  const onlyProblems = parseMessage(hello({ rigid_bodies: { problems: ['p'] } })).msg.rigid_bodies;
  assert.deepEqual(onlyProblems, { bodies: [], problems: ['p'], dropped: 0 });
  assert.equal(parseMessage(hello({ schema: '1' })).msg.schema, null);
});

const frameWith = (over) => JSON.stringify({ type: 'frame', frame: 3, ...over });
const pose = (over = {}) => ({
  id: 0, name: 'drone1', state: 'tracked', markers: 4, p: [1, 2, 1.5], q: [1, 0, 0, 0], residual_mm: 0.12, ...over,
});

test('frame: schema, timing and the marker body index', () => {
  const r = parseMessage(frameWith({
    schema: 1, exposure_us: 1000, complete_us: 1500, sent_us: 1600.5,
    markers: [[1, 2, 3, -1, 0], [1, 2, 3, 4, 1], [1, 2, 3, -1, -1], [1, 2, 3, -1, 1.5], [1, 2, 3, -1, '0'], [1, 2, 3]],
  }));
  assert.equal(r.ok, true);
  const f = r.msg;
  assert.equal(f.schema, 1);
  assert.equal(f.exposure_us, 1000);
  assert.equal(f.complete_us, 1500);
  assert.equal(f.sent_us, 1600.5);
  assert.deepEqual(f.markers.map((m) => m[4]), [0, 1, -1, -1, -1, -1]);
  assert.deepEqual(f.markers[1], [1, 2, 3, 4, 1]);
  const bare = parseMessage(frameWith({ exposure_us: 'soon', sent_us: null })).msg;
  assert.equal(bare.schema, null);
  assert.equal(bare.exposure_us, null);
  assert.equal(bare.sent_us, null);
  assert.equal(bare.complete_us, null);
  assert.deepEqual(bare.bodies, []);
  assert.equal(bare.bodies_dropped, 0);
});

test('frame: bodies are checked one by one, bad ones dropped and counted', () => {
  const r = parseMessage(frameWith({
    bodies: [
      pose(),
      pose({ id: 1, name: 'drone2', state: 'two_markers', markers: 2, q: [2, 0, 0, 0] }),
      pose({ id: 2, state: 'predicted', residual_mm: null, markers: -3 }),
      pose({ id: 3, state: 'lost', p: null, q: null }), // lost needs no pose
      pose({ id: 4, state: 'lost', p: [0, 0, 0], q: [0, 0, 0, 0] }), // pose unusable, still lost
      pose({ id: 5, state: 'new_state_from_a_newer_server' }),
      pose({ id: -1 }),
      pose({ id: 1.5 }),
      pose({ id: '2' }),
      pose({ state: 7 }),
      pose({ p: [1, 2] }),
      pose({ q: [0, 0, 0, 0] }), // tracked with no usable rotation
      pose({ q: [1, 0, 'x', 0] }),
      null, 'drone', [1, 2, 3],
    ],
  }));
  assert.equal(r.ok, true);
  const f = r.msg;
  assert.deepEqual(f.bodies.map((b) => b.id), [0, 1, 2, 3, 4, 5]);
  assert.equal(f.bodies_dropped, 10);
  assert.deepEqual(f.bodies[0], {
    id: 0, name: 'drone1', state: 'tracked', markers: 4, p: [1, 2, 1.5], q: [1, 0, 0, 0], residual_mm: 0.12,
  });
  assert.deepEqual(f.bodies[1].q, [1, 0, 0, 0]); // normalised
  assert.equal(f.bodies[2].residual_mm, null);
  assert.equal(f.bodies[2].markers, 0);
  assert.equal(f.bodies[3].p, null);
  assert.equal(f.bodies[4].q, null);
  assert.equal(f.bodies[5].state, 'new_state_from_a_newer_server');
  assert.equal(f.dropped, 0); // marker drops are counted apart
  assert.equal(parseMessage(frameWith({ bodies: { id: 0 } })).ok, false); // not an array at all
});

test('status: streams with defaults; unnamed ones dropped', () => {
  const r = parseMessage(JSON.stringify({ type: 'status', streams: [
    { name: 'osc udp://127.0.0.1:9000', published: 10, sent: 9, dropped: 1, errors: 0 },
    { name: 'zmq tcp://127.0.0.1:5555', sent: 'x' },
    { sent: 3 }, { name: '' }, 'osc', null,
  ] }));
  assert.equal(r.ok, true);
  assert.deepEqual(r.msg.streams, [
    { name: 'osc udp://127.0.0.1:9000', published: 10, sent: 9, dropped: 1, errors: 0 },
    { name: 'zmq tcp://127.0.0.1:5555', published: 0, sent: 0, dropped: 0, errors: 0 },
  ]);
  assert.deepEqual(parseMessage('{"type":"status"}').msg.streams, []);
  assert.equal(parseMessage('{"type":"status","streams":"osc"}').ok, false);
});

test('rigid_body_defined needs a name and a boolean ok', () => {
  const r = parseMessage(JSON.stringify({
    type: 'rigid_body_defined', name: 'lframe_body', ok: true, message: 'defined from 4 markers', problems: ['x', 3],
  }));
  assert.equal(r.ok, true);
  assert.deepEqual(r.msg, {
    type: 'rigid_body_defined', name: 'lframe_body', ok: true, message: 'defined from 4 markers', problems: ['x'],
  });
  assert.deepEqual(parseMessage('{"type":"rigid_body_defined","name":"b","ok":false}').msg,
    { type: 'rigid_body_defined', name: 'b', ok: false, message: '', problems: [] });
  assert.equal(parseMessage('{"type":"rigid_body_defined","ok":true}').ok, false);
  assert.equal(parseMessage('{"type":"rigid_body_defined","name":"b","ok":"yes"}').ok, false);
  assert.equal(parseMessage('{"type":"rigid_body_defined","name":7,"ok":true}').unknown, false); // known type, bad shape
});
