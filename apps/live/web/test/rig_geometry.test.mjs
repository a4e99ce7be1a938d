import { test } from 'node:test';
import assert from 'node:assert/strict';
import { rotationFromWxyz, centreFromCamFromWorld, pixelToWorld, frustumSegments, rigExtent } from '../rig_geometry.js';

const near = (a, b, eps = 1e-9) => a.forEach((v, i) => assert.ok(Math.abs(v - b[i]) < eps, `${a} vs ${b}`));

// A camera at (0,-3,1) looking along +Y (world), image x = world +X, image y
// (down) = world -Z: rotation cam_from_world rows = camera axes in world.
const R = [1, 0, 0, 0, 0, -1, 0, 1, 0];
// wxyz of that rotation (+90° about X): w = cos 45°, x = sin 45°.
const q = [Math.SQRT1_2, Math.SQRT1_2, 0, 0];
const centre = [0, -3, 1];
const t = [-(R[0] * 0 + R[1] * -3 + R[2] * 1), -(R[3] * 0 + R[4] * -3 + R[5] * 1), -(R[6] * 0 + R[7] * -3 + R[8] * 1)];
const cam = {
  id: 'c', width_px: 640, height_px: 480, fx_px: 500, fy_px: 500, cx_px: 319.5, cy_px: 239.5,
  cam_from_world: { rotation_wxyz: q, translation_m: t }, position_in_world_m: null,
};

test('quaternion to rotation', () => {
  near(rotationFromWxyz([1, 0, 0, 0]), [1, 0, 0, 0, 1, 0, 0, 0, 1]);
  near(rotationFromWxyz(q), R, 1e-12);
  near(rotationFromWxyz([2, 0, 0, 0]), [1, 0, 0, 0, 1, 0, 0, 0, 1]); // normalised
});

test('camera centre is -R^T t', () => {
  near(centreFromCamFromWorld(cam.cam_from_world), centre, 1e-12);
});

test('principal point looks along camera z; image down is world -Z', () => {
  near(pixelToWorld(cam, 319.5, 239.5, 2), [0, -1, 1], 1e-12);
  const below = pixelToWorld(cam, 319.5, 479.5, 1);
  assert.ok(below[2] < 1);
  const right = pixelToWorld(cam, 639.5, 239.5, 1);
  assert.ok(right[0] > 0);
});

test('frustum: 10 segments, all at the given depth except the centre', () => {
  const s = frustumSegments(cam, 0.3);
  assert.equal(s.length, 10 * 6);
  near(s.slice(0, 3), centre, 1e-12);
  for (let i = 0; i < s.length; i += 3) {
    const isCentre = Math.abs(s[i] - 0) < 1e-12 && Math.abs(s[i + 1] + 3) < 1e-12 && Math.abs(s[i + 2] - 1) < 1e-12;
    if (!isCentre) assert.ok(Math.abs(s[i + 1] - (-3 + 0.3)) < 1e-9, 'depth along world +Y');
  }
  assert.deepEqual(frustumSegments({ ...cam, cam_from_world: null }), []);
});

test('the given position_in_world_m wins over the computed centre', () => {
  const s = frustumSegments({ ...cam, position_in_world_m: [9, 9, 9] });
  near(s.slice(0, 3), [9, 9, 9]);
});

test('rig extent', () => {
  const e = rigExtent([{ position_in_world_m: [3, 0, 2] }, { position_in_world_m: [-3, 0, 2] }]);
  near(e.centre, [0, 0, 2]);
  assert.equal(e.radius, 3);
  assert.deepEqual(rigExtent([]).centre, [0, 0, 1]);
});
