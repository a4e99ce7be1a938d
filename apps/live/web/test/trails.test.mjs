import { test } from 'node:test';
import assert from 'node:assert/strict';
import { TrailBuffer } from '../trails.js';

const frame = (...markers) => Float32Array.from(markers.flat());

test('segments join consecutive frames oldest to newest', () => {
  const t = new TrailBuffer(2, 4);
  for (let i = 0; i < 3; i++) t.pushFrame(frame([i, 0, 0, 0]), 1);
  const pos = new Float32Array(t.maxSegments * 6);
  assert.equal(t.writeSegments(pos), 2);
  assert.equal(t.trails, 1);
  assert.deepEqual(Array.from(pos.slice(0, 12)), [0, 0, 0, 1, 0, 0, 1, 0, 0, 2, 0, 0]);
});

test('ring wraps around and keeps only the last `length` frames', () => {
  const t = new TrailBuffer(1, 3);
  for (let i = 0; i < 10; i++) t.pushFrame(frame([i, 0, 0, 0]), 1);
  assert.equal(t.filled, 3);
  const pos = new Float32Array(t.maxSegments * 6);
  assert.equal(t.writeSegments(pos), 2);
  assert.deepEqual([pos[0], pos[3], pos[6], pos[9]], [7, 8, 8, 9]);
});

test('a frame without the label leaves a gap, not a jump', () => {
  const t = new TrailBuffer(1, 5);
  t.pushFrame(frame([0, 0, 0, 0]), 1);
  t.pushFrame(frame([1, 0, 0, 0]), 1);
  t.pushFrame(frame(), 0);
  t.pushFrame(frame([5, 0, 0, 0]), 1);
  t.pushFrame(frame([6, 0, 0, 0]), 1);
  const pos = new Float32Array(t.maxSegments * 6);
  assert.equal(t.writeSegments(pos), 2);
  assert.deepEqual([pos[0], pos[3], pos[6], pos[9]], [0, 1, 5, 6]);
});

test('unlabelled and out-of-range labels are ignored; never exceeds maxSegments', () => {
  const t = new TrailBuffer(2, 30);
  const pos = new Float32Array(t.maxSegments * 6);
  for (let i = 0; i < 100; i++) t.pushFrame(frame([i, 0, 0, -1], [i, 1, 0, 5], [i, 2, 0, 1], [i, 3, 0, 0.5]), 4);
  assert.equal(t.writeSegments(pos), 29);
  assert.equal(t.trails, 1);
  assert.equal(pos[1], 2);
});

test('colours fade towards the oldest end; clear empties', () => {
  const t = new TrailBuffer(1, 3);
  for (let i = 0; i < 3; i++) t.pushFrame(frame([i, 0, 0, 0]), 1);
  const pos = new Float32Array(t.maxSegments * 6);
  const col = new Float32Array(t.maxSegments * 6);
  t.writeSegments(pos, col, Float32Array.of(1, 0.5, 0));
  assert.ok(col[0] < col[9]);
  assert.ok(Math.abs(col[9] - 1) < 1e-6 && Math.abs(col[10] - 0.5) < 1e-6);
  t.clear();
  assert.equal(t.writeSegments(pos), 0);
});
