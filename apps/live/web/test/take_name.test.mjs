import { test } from 'node:test';
import assert from 'node:assert/strict';
import { takeNameProblem, isValidTakeName, nextTakeName } from '../take_name.js';

test('accepts the names the server accepts', () => {
  for (const n of ['t1', 'walk_01', '_x', '0', 'a.b-c', 'a..b', 'x'.repeat(64)]) assert.equal(isValidTakeName(n), true, n);
});

test('refuses path tricks, hidden names and odd characters', () => {
  for (const n of ['', '.', '..', '../x', 'a/b', 'a\\b', '.hidden', '-x', 'a b', 'é', 'a\n', 'x'.repeat(65), null, 5]) {
    assert.equal(isValidTakeName(n), false, String(n));
    assert.equal(typeof takeNameProblem(n), 'string');
  }
});

test('reasons name what is wrong', () => {
  assert.match(takeNameProblem(''), /enter/);
  assert.match(takeNameProblem('.x'), /start/);
  assert.match(takeNameProblem('a/b'), /only/);
  assert.match(takeNameProblem('y'.repeat(65)), /64/);
});

test('next free name skips used ones', () => {
  assert.equal(nextTakeName([]), 'take_001');
  assert.equal(nextTakeName(['take_001', 'take_002', 'take_004']), 'take_003');
  assert.equal(isValidTakeName(nextTakeName(['take_001'])), true);
});

test('next name follows the one just recorded', () => {
  assert.equal(nextTakeName(['walk_01'], 'walk_01'), 'walk_02');
  assert.equal(nextTakeName(['walk_09', 'walk_10'], 'walk_09'), 'walk_11');
  assert.equal(nextTakeName(['jump'], 'jump'), 'jump_001');
  assert.equal(nextTakeName([], '../evil'), 'take_001'); // an invalid base is not continued
  assert.equal(nextTakeName([], 'x'.repeat(64)), 'take_001'); // no room for a number
});
