// The 3-D view: world (Z up, as the rig), floor grid, axes, camera frusta,
// the marker layer fed either by live frames or by a take's playback, the
// rigid bodies' poses, and picking: a click (not a drag) selects the live
// marker nearest to it on the screen.

import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { CSS2DRenderer, CSS2DObject } from 'three/addons/renderers/CSS2DRenderer.js';
import { frustumSegments, rigExtent } from '../rig_geometry.js';
import { fillMarkers } from '../playback.js';
import { MarkerLayer } from './markers.js';
import { BodyLayer, bodyColor } from './bodies.js';

const FRUSTUM_DEPTH_M = 0.3;
const PICK_PX = 12; // a click selects a marker within this many pixels
const CLICK_SLOP_PX = 4; // a press that moves further is a drag (orbit), not a click
const RING_PX = 11; // the selection ring's radius on the screen

const isPoint = (p) => Array.isArray(p) && p.length >= 3 && p.slice(0, 3).every((v) => typeof v === 'number' && Number.isFinite(v));

// hooks.onSelect(selection | null): the selection changed.
export function createView(container, state, hooks = {}) {
  const renderer = new THREE.WebGLRenderer({ antialias: true });
  renderer.setPixelRatio(Math.min(2, window.devicePixelRatio || 1));
  container.append(renderer.domElement);
  const labelRenderer = new CSS2DRenderer();
  labelRenderer.domElement.className = 'label-layer';
  container.append(labelRenderer.domElement);

  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0x14171c);
  const camera = new THREE.PerspectiveCamera(45, 1, 0.02, 500);
  camera.up.set(0, 0, 1); // the rig's world is Z up
  camera.position.set(6, -6, 4);
  const controls = new OrbitControls(camera, labelRenderer.domElement);
  controls.enableDamping = true;
  controls.dampingFactor = 0.12;
  controls.screenSpacePanning = true;

  scene.add(new THREE.HemisphereLight(0xdfe8ff, 0x202428, 1.6));
  const sun = new THREE.DirectionalLight(0xffffff, 1.2);
  sun.position.set(3, -4, 8);
  scene.add(sun);
  scene.add(new THREE.AxesHelper(0.5));

  let grid = null;
  let framedFor = ''; // camera ids the view was last framed for
  let showGrid = true;
  const rig = new THREE.Group();
  scene.add(rig);
  const markers = new MarkerLayer(scene);
  const bodies = new BodyLayer(scene);

  // The selection: a ring that faces the camera at a constant size on the
  // screen, and a faint sphere of the radius a new rigid body would gather.
  const ring = new THREE.Mesh(new THREE.RingGeometry(0.72, 1, 40),
    new THREE.MeshBasicMaterial({ color: 0xffe14d, side: THREE.DoubleSide, depthTest: false, transparent: true }));
  ring.renderOrder = 10;
  ring.visible = false;
  scene.add(ring);
  const reach = new THREE.Mesh(new THREE.SphereGeometry(1, 24, 16),
    new THREE.MeshBasicMaterial({ color: 0xffe14d, wireframe: true, transparent: true, opacity: 0.07, depthWrite: false }));
  reach.visible = false;
  scene.add(reach);
  let reachRadius = 0;
  const tmp = new THREE.Vector3();

  // Live data kept as flat buffers; the frame message is copied into them.
  let liveFlat = new Float32Array(4 * 128);
  let liveBodyOf = new Int16Array(128); // per marker: its rigid body or -1
  let liveCount = 0;
  let liveJoints = null;
  let liveBodies = null; // the frame's bodies (the parsed message's own array)
  let liveMarkers = []; // and its markers, at full precision for a selection
  let pb = null; // playback being shown, or null for live
  let pbFlat = new Float32Array(4);
  let pbFrame = -1;
  let dirty = true;

  function setGrid(radius) {
    if (grid) { scene.remove(grid); grid.geometry.dispose(); }
    const size = Math.max(4, Math.ceil(radius * 2.4));
    grid = new THREE.GridHelper(size, size * 2, 0x3b4350, 0x252a32);
    grid.rotation.x = Math.PI / 2; // GridHelper lies in XZ; the floor is XY
    grid.visible = showGrid;
    scene.add(grid);
  }
  setGrid(3);

  function onHello(h) {
    for (const o of [...rig.children]) {
      rig.remove(o);
      if (o.geometry) o.geometry.dispose();
      if (o.element) o.element.remove();
    }
    const pts = [];
    for (const c of h.rig.cameras) {
      const segs = frustumSegments(c, FRUSTUM_DEPTH_M);
      pts.push(...segs);
      if (segs.length) {
        const div = document.createElement('div');
        div.className = 'camera-label';
        div.textContent = c.id;
        const label = new CSS2DObject(div);
        label.position.set(segs[0], segs[1], segs[2] + 0.12);
        rig.add(label);
      }
    }
    const geom = new THREE.BufferGeometry();
    geom.setAttribute('position', new THREE.Float32BufferAttribute(pts, 3));
    rig.add(new THREE.LineSegments(geom, new THREE.LineBasicMaterial({ color: 0x4fb3ff })));
    const ext = rigExtent(h.rig.cameras);
    setGrid(ext.radius);
    // A new hello after calibration keeps the operator's viewpoint; only a
    // different set of cameras re-frames the view.
    const ids = h.rig.cameras.map((c) => c.id).join(',');
    if (ids !== framedFor) frameView(ext);
    framedFor = ids;
    if (!pb) {
      markers.setNames(h.marker_names);
      markers.setBones(h.bones);
    }
    bodies.setBodies(h.rigid_bodies.bodies.map((b) => b.name));
    dirty = true;
  }

  function frameView(ext) {
    const [cx, cy] = ext.centre;
    controls.target.set(cx, cy, 0.9);
    camera.position.set(cx + ext.radius * 0.95, cy - ext.radius * 1.25, ext.radius * 0.8 + 1);
    controls.update();
  }

  function onFrame(f) {
    const n = f.markers.length;
    if (liveFlat.length < n * 4) {
      liveFlat = new Float32Array(n * 8);
      liveBodyOf = new Int16Array(n * 2);
    }
    for (let i = 0; i < n; i++) {
      const m = f.markers[i];
      liveFlat[i * 4] = m[0];
      liveFlat[i * 4 + 1] = m[1];
      liveFlat[i * 4 + 2] = m[2];
      liveFlat[i * 4 + 3] = m[3];
      liveBodyOf[i] = m[4];
    }
    liveCount = n;
    liveJoints = f.joints;
    liveBodies = f.bodies;
    liveMarkers = f.markers;
    if (pb) return; // live data keeps coming in; the view shows the take
    markers.pushTrail(liveFlat, liveCount);
    dirty = true;
  }

  function enterPlayback(playback) {
    pb = playback;
    pbFlat = new Float32Array(Math.max(1, pb.names.length) * 4);
    pbFrame = -1;
    markers.setNames(pb.names);
    markers.setBones([]); // a playback carries markers only
  }

  // Scrubbing rebuilds the trail from the frames before; playing on appends.
  function showPlaybackFrame(f) {
    if (!pb || f === pbFrame) return;
    if (f !== pbFrame + 1) {
      markers.clearTrails();
      for (let k = Math.max(0, f - 29); k < f; k++) markers.pushTrail(pbFlat, fillMarkers(pb, k, pbFlat));
    }
    const count = fillMarkers(pb, f, pbFlat);
    markers.pushTrail(pbFlat, count);
    pbFrame = f;
    dirty = true;
  }

  function leavePlayback() {
    pb = null;
    const h = state.hello;
    markers.setNames(h ? h.marker_names : []);
    markers.setBones(h ? h.bones : []);
    dirty = true;
  }

  function resize() {
    const w = Math.max(1, container.clientWidth);
    const hgt = Math.max(1, container.clientHeight);
    renderer.setSize(w, hgt, false);
    renderer.domElement.style.width = '100%';
    renderer.domElement.style.height = '100%';
    labelRenderer.setSize(w, hgt);
    camera.aspect = w / hgt;
    camera.updateProjectionMatrix();
  }
  new ResizeObserver(resize).observe(container);
  resize();

  // Picking. The click is told from an orbit drag by how far the pointer
  // moved between press and release.
  let press = null;
  const surface = labelRenderer.domElement; // on top: it gets the pointer
  surface.addEventListener('pointerdown', (e) => {
    press = e.button === 0 ? { x: e.clientX, y: e.clientY } : null;
  });
  surface.addEventListener('pointerup', (e) => {
    if (!press || e.button !== 0) return;
    const moved = Math.hypot(e.clientX - press.x, e.clientY - press.y);
    press = null;
    if (moved <= CLICK_SLOP_PX) pickAt(e.clientX, e.clientY);
  });

  // Where a world point is on the page (client pixels), or null behind the camera.
  function projectPoint(p) {
    if (!isPoint(p)) return null;
    camera.updateMatrixWorld();
    tmp.set(p[0], p[1], p[2]).project(camera);
    if (tmp.z < -1 || tmp.z > 1) return null;
    const r = container.getBoundingClientRect();
    return { x: r.left + ((tmp.x + 1) / 2) * r.width, y: r.top + ((1 - tmp.y) / 2) * r.height };
  }

  // The live marker nearest to a click, within PICK_PX; nothing near clears.
  function pickAt(clientX, clientY) {
    if (pb) return null; // a take's markers cannot become a rigid body
    const r = container.getBoundingClientRect();
    camera.updateMatrixWorld();
    let best = -1;
    let bestD2 = PICK_PX * PICK_PX;
    for (let i = 0; i < liveCount; i++) {
      tmp.set(liveFlat[i * 4], liveFlat[i * 4 + 1], liveFlat[i * 4 + 2]).project(camera);
      if (tmp.z < -1 || tmp.z > 1) continue;
      const dx = r.left + ((tmp.x + 1) / 2) * r.width - clientX;
      const dy = r.top + ((1 - tmp.y) / 2) * r.height - clientY;
      const d2 = dx * dx + dy * dy;
      if (d2 <= bestD2) { bestD2 = d2; best = i; }
    }
    if (best < 0) return select(null);
    const m = liveMarkers[best];
    return select([m[0], m[1], m[2]], m[4]);
  }

  // Sets (or with null clears) the selection; returns it.
  function select(p, body = -1) {
    if (p !== null && !isPoint(p)) throw new TypeError('selectPoint needs [x, y, z] in metres');
    state.selection = p === null ? null : { position_m: [p[0], p[1], p[2]], body: Number.isInteger(body) ? body : -1 };
    ring.visible = reach.visible = state.selection !== null;
    if (state.selection) {
      ring.position.set(p[0], p[1], p[2]);
      reach.position.set(p[0], p[1], p[2]);
      reach.visible = reachRadius > 0;
    }
    if (hooks.onSelect) hooks.onSelect(state.selection);
    return state.selection;
  }

  // The radius a new rigid body would gather around the selection (0: none).
  function setReach(radiusM) {
    reachRadius = Number.isFinite(radiusM) && radiusM > 0 ? radiusM : 0;
    reach.scale.setScalar(Math.max(reachRadius, 1e-3));
    reach.visible = Boolean(state.selection) && reachRadius > 0;
  }

  function render() {
    if (dirty) {
      const st = pb
        ? markers.update(pbFlat, pbFrame < 0 ? 0 : fillMarkers(pb, pbFrame, pbFlat), null)
        : markers.update(liveFlat, liveCount, liveJoints, liveBodyOf);
      Object.assign(state.view, st, pb ? bodies.hide() : bodies.update(liveBodies));
      dirty = false;
    }
    controls.update();
    if (ring.visible) {
      // Face the camera, RING_PX on the screen whatever the distance.
      ring.quaternion.copy(camera.quaternion);
      const d = camera.position.distanceTo(ring.position);
      const hgt = Math.max(1, container.clientHeight);
      ring.scale.setScalar((RING_PX * 2 * d * Math.tan((camera.fov * Math.PI) / 360)) / hgt);
    }
    renderer.render(scene, camera);
    labelRenderer.render(scene, camera);
  }

  function setOption(name, on) {
    if (name === 'frustums') rig.visible = on;
    else if (name === 'grid') grid.visible = showGrid = on;
    else if (name === 'bodies') bodies.show = on;
    else markers.show[name] = on;
    dirty = true;
  }

  return {
    onHello, onFrame, enterPlayback, showPlaybackFrame, leavePlayback, render, setOption,
    select, pickAt, projectPoint, setReach,
    bodyColorCss: (i) => `#${bodyColor(i).getHexString()}`,
    resetView: () => state.hello && frameView(rigExtent(state.hello.rig.cameras)),
    renderer,
  };
}
