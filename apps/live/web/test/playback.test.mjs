import { test } from 'node:test';
import assert from 'node:assert/strict';
import { loadPlayback, fillMarkers, clampFrame, PlaybackClock } from '../playback.js';

const doc = (frames, names = ['A', 'B']) => ({ take: 't1', frame_rate_hz: 100, marker_names: names, frames });

test('both spellings of a missing marker decode the same', () => {
  const triple = loadPlayback(doc([[1, 2, 3, null, null, null]]));
  const single = loadPlayback(doc([[1, 2, 3, null]]));
  const out = new Float32Array(8);
  for (const pb of [triple, single]) {
    assert.equal(pb.badFrames, 0);
    assert.equal(fillMarkers(pb, 0, out), 1);
    assert.deepEqual(Array.from(out.slice(0, 4)), [1, 2, 3, 0]);
  }
  const first = loadPlayback(doc([[null, 4, 5, 6]]));
  assert.equal(fillMarkers(first, 0, out), 1);
  assert.deepEqual(Array.from(out.slice(0, 4)), [4, 5, 6, 1]);
});

test('frames that fit neither spelling count as bad and show nothing', () => {
  const pb = loadPlayback(doc([[1, 2], [1, 2, 3, 4, 5, 6, 7], 'x', null, [1, 2, 3, 4, 5, 6]]));
  assert.equal(pb.badFrames, 3);
  const out = new Float32Array(8);
  assert.equal(fillMarkers(pb, 0, out), 0);
  assert.equal(fillMarkers(pb, 3, out), 0); // a null frame: every marker missing
  assert.equal(fillMarkers(pb, 4, out), 2);
});

test('not a playback at all is an error; rate defaults to 120 Hz', () => {
  assert.throws(() => loadPlayback({}), /frames/);
  assert.throws(() => loadPlayback(null), /frames/);
  assert.equal(loadPlayback({ frames: [] }).rateHz, 120);
});

test('frame lookup is clamped to the take', () => {
  const pb = loadPlayback(doc([[1, 1, 1, 2, 2, 2], [3, 3, 3, 4, 4, 4]]));
  assert.equal(clampFrame(pb, -3), 0);
  assert.equal(clampFrame(pb, 99), 1);
  const out = new Float32Array(8);
  fillMarkers(pb, 99, out);
  assert.equal(out[0], 3);
  assert.equal(fillMarkers(loadPlayback(doc([])), 0, out), 0);
});

test('clock plays at the take rate and stops on the last frame', () => {
  const c = new PlaybackClock(50, 100);
  c.play(1000);
  assert.equal(c.tick(1100), 10);
  c.pause(1200);
  assert.equal(c.frame, 20);
  assert.equal(c.tick(5000), 20);
  c.play(5000);
  assert.equal(c.tick(10000), 49);
  assert.equal(c.playing, false);
  c.play(10000); // at the end: play restarts from the first frame
  assert.equal(c.tick(10000), 0);
  c.seek(1e9);
  assert.equal(c.frame, 49);
  c.seek(-4);
  assert.equal(c.frame, 0);
});
