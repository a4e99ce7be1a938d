import { test } from 'node:test';
import assert from 'node:assert/strict';
import { cellTarget, cellLevel, cellColor, normaliseCells, coveredFraction, samplesEnough, cellRects } from '../coverage.js';

test('target is the even share of the needed samples, at least 1', () => {
  assert.equal(cellTarget(640, 64), 10);
  assert.equal(cellTarget(10, 64), 1);
  assert.equal(cellTarget(0, 64), 10);
});

test('level goes from 0 (empty) to 1 (enough) and colours differ', () => {
  assert.equal(cellLevel(0, 10), 0);
  assert.equal(cellLevel(5, 10), 0.5);
  assert.equal(cellLevel(50, 10), 1);
  assert.notEqual(cellColor(0, 10), cellColor(1, 10));
  assert.match(cellColor(10, 10), /hsla\(130/);
  assert.match(cellColor(1, 100), /hsla\(1,/);
});

test('cells are padded or cut to grid*grid; bad values count as 0', () => {
  assert.deepEqual(normaliseCells([1, -2, 'x'], 2), [1, 0, 0, 0]);
  assert.equal(normaliseCells(new Array(100).fill(1), 8).length, 64);
  assert.equal(normaliseCells(null, 8).length, 64);
  assert.equal(coveredFraction([1, 0, 0, 3]), 0.5);
});

test('samples are enough only when a need is known and met', () => {
  assert.equal(samplesEnough(200, 200), true);
  assert.equal(samplesEnough(199, 200), false);
  assert.equal(samplesEnough(5, 0), false);
});

test('row 0 is the top of the image', () => {
  const r = cellRects(8, 80, 40);
  assert.equal(r.length, 64);
  assert.deepEqual(r[0], { x: 0, y: 0, w: 10, h: 5, index: 0 });
  assert.equal(r[9].y, 5);
  assert.equal(r[9].x, 10);
});
