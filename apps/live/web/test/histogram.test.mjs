import { test } from 'node:test';
import assert from 'node:assert/strict';
import { histogramBins, histogramBars, quantileBin } from '../histogram.js';

test('edges one longer than counts: closed bins', () => {
  const b = histogramBins({ edges: [0, 50, 100], counts: [3, 1] });
  assert.deepEqual(b, [{ lo: 0, hi: 50, count: 3 }, { lo: 50, hi: 100, count: 1 }]);
});

test('edges as long as counts: last bin is open', () => {
  const b = histogramBins({ edges: [0, 50], counts: [3, 1] });
  assert.equal(b[1].hi, Infinity);
});

test('bars: tallest fills the height, sqrt keeps small bins visible', () => {
  const bars = histogramBars({ edges: [0, 1, 2, 3], counts: [100, 1, 0] }, 300, 100);
  assert.equal(bars.length, 3);
  assert.equal(bars[0].h, 100);
  assert.equal(bars[1].h, 10);
  assert.equal(bars[2].h, 0);
  assert.equal(bars[2].x, 200);
  assert.equal(bars[1].y, 90);
  assert.equal(histogramBars({ edges: [0, 1, 2], counts: [100, 1] }, 100, 100, { scale: 'linear' })[1].h, 1);
});

test('empty, zero or malformed histograms give no NaN', () => {
  assert.deepEqual(histogramBars(null, 100, 100), []);
  assert.deepEqual(histogramBars({ edges: [0, 1], counts: [] }, 100, 100), []);
  const z = histogramBars({ edges: [0, 1, 2], counts: [0, -5] }, 100, 100);
  assert.ok(z.every((b) => b.h === 0 && Number.isFinite(b.y)));
  assert.equal(quantileBin({ edges: [0, 1], counts: [0] }, 0.5), null);
});

test('quantile bin', () => {
  const h = { edges: [0, 10, 20, 30], counts: [90, 9, 1] };
  assert.equal(quantileBin(h, 0.5).lo, 0);
  assert.equal(quantileBin(h, 0.95).lo, 10);
  assert.equal(quantileBin(h, 1).lo, 20);
});
