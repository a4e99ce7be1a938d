// Camera geometry for drawing the rig: frustum pyramids in the world frame.
// Conventions (README): x_in_cam = cam_from_world * x_in_world; camera x
// right, y down, z forward; pixel (0,0) is the centre of the top-left pixel,
// so the image's outer edges are at -0.5 and width-0.5.

// Row-major 3x3 rotation from a unit quaternion [w, x, y, z] (normalised here
// so a slightly off quaternion from JSON rounding still gives a rotation).
export function rotationFromWxyz(q) {
  let [w, x, y, z] = q;
  const n = Math.hypot(w, x, y, z) || 1;
  w /= n; x /= n; y /= n; z /= n;
  return [
    1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
    2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
    2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
  ];
}

// world_from_cam rotation applied to a camera-frame vector: R^T * v.
function camToWorldDir(R, v) {
  return [
    R[0] * v[0] + R[3] * v[1] + R[6] * v[2],
    R[1] * v[0] + R[4] * v[1] + R[7] * v[2],
    R[2] * v[0] + R[5] * v[1] + R[8] * v[2],
  ];
}

// Camera centre in the world: -R^T t.
export function centreFromCamFromWorld(camFromWorld) {
  const R = rotationFromWxyz(camFromWorld.rotation_wxyz);
  const t = camFromWorld.translation_m;
  const d = camToWorldDir(R, t);
  return [-d[0], -d[1], -d[2]];
}

// Point in the world at pixel (u, v) and depth (z in the camera frame, m).
export function pixelToWorld(cam, u, v, depth) {
  const R = rotationFromWxyz(cam.cam_from_world.rotation_wxyz);
  const c = cam.position_in_world_m || centreFromCamFromWorld(cam.cam_from_world);
  const ray = [((u - cam.cx_px) / cam.fx_px) * depth, ((v - cam.cy_px) / cam.fy_px) * depth, depth];
  const d = camToWorldDir(R, ray);
  return [c[0] + d[0], c[1] + d[1], c[2] + d[2]];
}

// Line segments of one camera's pyramid: centre to the 4 image corners, the
// image rectangle, and a small triangle above the top edge (the image's "up",
// camera -y) so a camera mounted upside down is visible at a glance.
// Returns a flat array of segment endpoints [x,y,z, x,y,z, ...] or [] when the
// camera has no pose.
export function frustumSegments(cam, depth = 0.3) {
  if (!cam.cam_from_world) return [];
  const c = cam.position_in_world_m || centreFromCamFromWorld(cam.cam_from_world);
  const l = -0.5;
  const r = cam.width_px - 0.5;
  const t = -0.5;
  const b = cam.height_px - 0.5;
  const corners = [[l, t], [r, t], [r, b], [l, b]].map(([u, v]) => pixelToWorld(cam, u, v, depth));
  const out = [];
  const seg = (p, q) => out.push(p[0], p[1], p[2], q[0], q[1], q[2]);
  for (const k of corners) seg(c, k);
  for (let i = 0; i < 4; i++) seg(corners[i], corners[(i + 1) % 4]);
  const mid = (l + r) / 2;
  const span = (r - l) * 0.15;
  const up = t - (b - t) * 0.15;
  const tl = pixelToWorld(cam, mid - span, t, depth);
  const tr = pixelToWorld(cam, mid + span, t, depth);
  const tip = pixelToWorld(cam, mid, up, depth);
  seg(tl, tip);
  seg(tip, tr);
  return out;
}

// Centre and radius of the cameras' positions: frames the initial view and
// sizes the floor grid to the room.
export function rigExtent(cameras) {
  const ps = cameras
    .filter((c) => c.cam_from_world || c.position_in_world_m)
    .map((c) => c.position_in_world_m || centreFromCamFromWorld(c.cam_from_world));
  if (!ps.length) return { centre: [0, 0, 1], radius: 3 };
  const centre = [0, 1, 2].map((i) => ps.reduce((s, p) => s + p[i], 0) / ps.length);
  const radius = Math.max(1, ...ps.map((p) => Math.hypot(p[0] - centre[0], p[1] - centre[1])));
  return { centre, radius };
}
