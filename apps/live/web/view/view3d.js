// The 3-D view: world (Z up, as the rig), floor grid, axes, camera frusta,
// and the marker layer fed either by live frames or by a take's playback.

import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { CSS2DRenderer, CSS2DObject } from 'three/addons/renderers/CSS2DRenderer.js';
import { frustumSegments, rigExtent } from '../rig_geometry.js';
import { fillMarkers } from '../playback.js';
import { MarkerLayer } from './markers.js';

const FRUSTUM_DEPTH_M = 0.3;

export function createView(container, state) {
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

  // Live data kept as flat buffers; the frame message is copied into them.
  let liveFlat = new Float32Array(4 * 128);
  let liveCount = 0;
  let liveJoints = null;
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
    if (liveFlat.length < n * 4) liveFlat = new Float32Array(n * 8);
    for (let i = 0; i < n; i++) {
      const m = f.markers[i];
      liveFlat[i * 4] = m[0];
      liveFlat[i * 4 + 1] = m[1];
      liveFlat[i * 4 + 2] = m[2];
      liveFlat[i * 4 + 3] = m[3];
    }
    liveCount = n;
    liveJoints = f.joints;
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

  function render() {
    if (dirty) {
      const st = pb
        ? markers.update(pbFlat, pbFrame < 0 ? 0 : fillMarkers(pb, pbFrame, pbFlat), null)
        : markers.update(liveFlat, liveCount, liveJoints);
      Object.assign(state.view, st);
      dirty = false;
    }
    controls.update();
    renderer.render(scene, camera);
    labelRenderer.render(scene, camera);
  }

  function setOption(name, on) {
    if (name === 'frustums') rig.visible = on;
    else if (name === 'grid') grid.visible = showGrid = on;
    else markers.show[name] = on;
    dirty = true;
  }

  return {
    onHello, onFrame, enterPlayback, showPlaybackFrame, leavePlayback, render, setOption,
    resetView: () => state.hello && frameView(rigExtent(state.hello.rig.cameras)),
    renderer,
  };
}
