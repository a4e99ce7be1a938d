// Markers, labels, trails and bones of the 3-D view. Every buffer is sized
// when the marker names or bones change (hello, playback) and only refilled
// per frame, so a frame costs copies and no allocation.

import * as THREE from 'three';
import { CSS2DObject } from 'three/addons/renderers/CSS2DRenderer.js';
import { TrailBuffer } from '../trails.js';
import { bodyColor } from './bodies.js';

const MARKER_RADIUS_M = 0.012;
const TRAIL_FRAMES = 30;
const UNLABELLED = new THREE.Color(0x8b9099);
const BODY_MARKER_SCALE = 1.3; // a rigid body's markers: its colour, a little larger

// Distinct, stable colour per label index (golden-angle hues).
export function labelColor(i, out = new THREE.Color()) {
  return out.setHSL(((i * 137.508) % 360) / 360, 0.7, 0.6);
}

export class MarkerLayer {
  constructor(scene) {
    this.scene = scene;
    this.geometry = new THREE.SphereGeometry(MARKER_RADIUS_M, 12, 8);
    this.material = new THREE.MeshLambertMaterial({ color: 0xffffff });
    this.matrix = new THREE.Matrix4();
    this.color = new THREE.Color();
    this.mesh = null;
    this.capacity = 0;
    this.ensureCapacity(128);

    this.trailGeom = new THREE.BufferGeometry();
    this.trails = new THREE.LineSegments(this.trailGeom, new THREE.LineBasicMaterial({ vertexColors: true }));
    this.trails.frustumCulled = false; // bounds change every frame
    scene.add(this.trails);

    this.boneGeom = new THREE.BufferGeometry();
    this.bones = new THREE.LineSegments(this.boneGeom, new THREE.LineBasicMaterial({ color: 0x9fe870 }));
    this.bones.frustumCulled = false;
    scene.add(this.bones);

    this.labelGroup = new THREE.Group();
    scene.add(this.labelGroup);
    this.labels = [];
    this.setNames([]);
    this.setBones([]);
    this.show = { labels: true, trails: true, bones: true };
    this.stats = { markersShown: 0, labelledShown: 0, bodyMarkersShown: 0, bonesShown: 0, trailsShown: 0, trailSegments: 0 };
  }

  // Grows (rarely: doubling) when a frame carries more markers than ever.
  ensureCapacity(n) {
    if (n <= this.capacity) return;
    let cap = Math.max(128, this.capacity);
    while (cap < n) cap *= 2;
    if (this.mesh) {
      this.scene.remove(this.mesh);
      this.mesh.dispose();
    }
    this.capacity = cap;
    this.mesh = new THREE.InstancedMesh(this.geometry, this.material, cap);
    this.mesh.instanceMatrix.setUsage(THREE.DynamicDrawUsage);
    this.mesh.setColorAt(0, UNLABELLED); // creates instanceColor
    this.mesh.instanceColor.setUsage(THREE.DynamicDrawUsage);
    this.mesh.count = 0;
    this.mesh.frustumCulled = false;
    this.scene.add(this.mesh);
  }

  setNames(names) {
    this.names = names;
    this.trailBuf = new TrailBuffer(names.length, TRAIL_FRAMES);
    const segs = Math.max(1, this.trailBuf.maxSegments);
    this.trailPos = new Float32Array(segs * 6);
    this.trailCol = new Float32Array(segs * 6);
    this.trailGeom.setAttribute('position', new THREE.BufferAttribute(this.trailPos, 3).setUsage(THREE.DynamicDrawUsage));
    this.trailGeom.setAttribute('color', new THREE.BufferAttribute(this.trailCol, 3).setUsage(THREE.DynamicDrawUsage));
    this.trailGeom.setDrawRange(0, 0);
    this.trackColors = new Float32Array(names.length * 3);
    for (let i = 0; i < names.length; i++) labelColor(i, this.color).toArray(this.trackColors, i * 3);

    for (const l of this.labels) {
      this.labelGroup.remove(l);
      l.element.remove();
    }
    this.labels = names.map((name, i) => {
      const div = document.createElement('div');
      div.className = 'marker-label';
      div.textContent = name;
      div.style.color = `#${labelColor(i, this.color).getHexString()}`;
      const obj = new CSS2DObject(div);
      obj.visible = false;
      this.labelGroup.add(obj);
      return obj;
    });
  }

  setBones(bones) {
    this.boneList = bones;
    this.bonePos = new Float32Array(Math.max(1, bones.length) * 6);
    this.boneGeom.setAttribute('position', new THREE.BufferAttribute(this.bonePos, 3).setUsage(THREE.DynamicDrawUsage));
    this.boneGeom.setDrawRange(0, 0);
  }

  // A new marker frame for the trails (called once per frame received, which
  // may be more often than the view renders).
  pushTrail(flat, count) {
    this.trailBuf.pushFrame(flat, count);
  }

  clearTrails() {
    this.trailBuf.clear();
  }

  // flat: [x, y, z, label] * count; joints: [[x,y,z] | null] or null;
  // bodyOf: per marker its rigid body's index or -1 (null: none, a playback).
  // A performer's labelled marker keeps its label's colour; an unlabelled one
  // that a rigid body uses takes the body's.
  update(flat, count, joints, bodyOf = null) {
    this.ensureCapacity(count);
    const mesh = this.mesh;
    let labelled = 0;
    let ofBodies = 0;
    for (const l of this.labels) l.visible = false;
    for (let i = 0; i < count; i++) {
      const x = flat[i * 4];
      const y = flat[i * 4 + 1];
      const z = flat[i * 4 + 2];
      const label = flat[i * 4 + 3];
      const named = label >= 0 && label < this.names.length;
      const body = bodyOf && !named ? bodyOf[i] : -1;
      if (body >= 0) {
        this.matrix.makeScale(BODY_MARKER_SCALE, BODY_MARKER_SCALE, BODY_MARKER_SCALE).setPosition(x, y, z);
        mesh.setColorAt(i, bodyColor(body, this.color));
        ofBodies++;
      } else {
        this.matrix.makeTranslation(x, y, z);
        mesh.setColorAt(i, named ? labelColor(label, this.color) : UNLABELLED);
      }
      mesh.setMatrixAt(i, this.matrix);
      if (named) {
        labelled++;
        const l = this.labels[label];
        l.position.set(x, y, z + 0.03);
        l.visible = this.show.labels;
      }
    }
    mesh.count = count;
    mesh.instanceMatrix.needsUpdate = true;
    mesh.instanceColor.needsUpdate = true;

    let segs = 0;
    if (this.show.trails) segs = this.trailBuf.writeSegments(this.trailPos, this.trailCol, this.trackColors);
    this.trailGeom.setDrawRange(0, segs * 2);
    this.trailGeom.attributes.position.needsUpdate = true;
    this.trailGeom.attributes.color.needsUpdate = true;

    let bones = 0;
    if (this.show.bones && joints) {
      for (const [p, c] of this.boneList) {
        const a = joints[p];
        const b = joints[c];
        if (!a || !b) continue;
        const o = bones * 6;
        this.bonePos[o] = a[0]; this.bonePos[o + 1] = a[1]; this.bonePos[o + 2] = a[2];
        this.bonePos[o + 3] = b[0]; this.bonePos[o + 4] = b[1]; this.bonePos[o + 5] = b[2];
        bones++;
      }
    }
    this.boneGeom.setDrawRange(0, bones * 2);
    this.boneGeom.attributes.position.needsUpdate = true;

    const st = this.stats;
    st.markersShown = count;
    st.labelledShown = labelled;
    st.bodyMarkersShown = ofBodies;
    st.bonesShown = bones;
    st.trailsShown = this.show.trails ? this.trailBuf.trails : 0;
    st.trailSegments = segs;
    return st;
  }
}
