// Rigid bodies in the 3-D view: per body a small axes triad at its pose
// (x red, y green, z blue: world_from_body) and its name as a label, dimmed
// while the pose is from two markers or predicted, hidden when lost. The
// objects are made when the hello names the bodies; a frame only moves them
// and flips visibility, so a frame costs no allocation.

import * as THREE from 'three';
import { CSS2DObject } from 'three/addons/renderers/CSS2DRenderer.js';

export const TRIAD_M = 0.15;
const LABEL_LIFT_M = 0.06; // the label above the body's origin

// Warm, saturated colours for bodies and their markers, apart from the
// performer's label hues (which are lighter and less saturated).
const BODY_COLOURS = [0xff8c1a, 0xff4fb8, 0x19e0c8, 0xc77dff, 0xffe01a, 0x4dff6a, 0xff5a4d, 0x4da6ff];

export function bodyColor(i, out = new THREE.Color()) {
  return out.setHex(BODY_COLOURS[((i % BODY_COLOURS.length) + BODY_COLOURS.length) % BODY_COLOURS.length]);
}

function triadGeometry(length) {
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.Float32BufferAttribute([
    0, 0, 0, length, 0, 0,
    0, 0, 0, 0, length, 0,
    0, 0, 0, 0, 0, length,
  ], 3));
  g.setAttribute('color', new THREE.Float32BufferAttribute([
    1, 0.25, 0.25, 1, 0.25, 0.25,
    0.3, 1, 0.3, 0.3, 1, 0.3,
    0.35, 0.55, 1, 0.35, 0.55, 1,
  ], 3));
  return g;
}

export class BodyLayer {
  constructor(scene) {
    this.group = new THREE.Group();
    scene.add(this.group);
    this.geometry = triadGeometry(TRIAD_M);
    this.solid = new THREE.LineBasicMaterial({ vertexColors: true });
    this.dim = new THREE.LineBasicMaterial({ vertexColors: true, transparent: true, opacity: 0.35 });
    this.color = new THREE.Color();
    this.items = [];
    this.show = true;
    this.stats = { bodiesShown: 0, bodiesTracked: 0 };
  }

  // names: the hello's bodies, in id order.
  setBodies(names) {
    for (const it of this.items) {
      this.group.remove(it.triad);
      this.group.remove(it.label);
      it.label.element.remove();
    }
    this.items = names.map((name, i) => {
      const triad = new THREE.LineSegments(this.geometry, this.solid);
      triad.visible = false;
      const div = document.createElement('div');
      div.className = 'body-label';
      div.textContent = name;
      div.dataset.state = 'lost';
      div.dataset.body = name;
      div.style.color = `#${bodyColor(i, this.color).getHexString()}`;
      const label = new CSS2DObject(div);
      label.visible = false;
      this.group.add(triad, label);
      return { name, triad, label, div, state: 'lost' };
    });
  }

  hide() {
    for (const it of this.items) {
      it.triad.visible = false;
      it.label.visible = false;
    }
    this.stats.bodiesShown = 0;
    this.stats.bodiesTracked = 0;
    return this.stats;
  }

  // bodies: the frame's parsed bodies ({id, state, p, q}); ids the hello did
  // not name (a frame racing a new hello) are skipped.
  update(bodies) {
    this.hide();
    if (!this.show || !bodies) return this.stats;
    let shown = 0;
    let tracked = 0;
    for (let k = 0; k < bodies.length; k++) {
      const b = bodies[k];
      const it = this.items[b.id];
      if (!it) continue;
      if (it.state !== b.state) {
        it.state = b.state;
        it.div.dataset.state = b.state;
        it.triad.material = b.state === 'tracked' ? this.solid : this.dim;
      }
      if (b.state === 'lost' || !b.p || !b.q) continue;
      const p = b.p;
      const q = b.q;
      it.triad.position.set(p[0], p[1], p[2]);
      it.triad.quaternion.set(q[1], q[2], q[3], q[0]); // three.js is x, y, z, w
      it.triad.visible = true;
      it.label.position.set(p[0], p[1], p[2] + LABEL_LIFT_M);
      it.label.visible = true;
      shown++;
      if (b.state === 'tracked') tracked++;
    }
    this.stats.bodiesShown = shown;
    this.stats.bodiesTracked = tracked;
    return this.stats;
  }
}
