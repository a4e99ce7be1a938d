import { test } from 'node:test';
import assert from 'node:assert/strict';
import { formatUs, formatBytes, formatSeconds, formatNumber } from '../format.js';

test('formats with units and a dash for missing values', () => {
  assert.equal(formatUs(85), '85 µs');
  assert.equal(formatUs(1500), '1.50 ms');
  assert.equal(formatUs(25000), '25.0 ms');
  assert.equal(formatUs(null), '–');
  assert.equal(formatBytes(800e6), '800.0 MB');
  assert.equal(formatBytes(12), '12 B');
  assert.equal(formatBytes(-1), '–');
  assert.equal(formatSeconds(65.25), '1:05.3');
  assert.equal(formatNumber(NaN), '–');
});
