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
  assert.deepEqual(r.msg.markers, [[1, 2, 3, 0], [4, 5, 6, -1], [7, 8, 9, -1]]);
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
