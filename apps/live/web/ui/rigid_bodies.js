// Rigid bodies: the station's bodies with their live state (tracked, two
// markers, predicted, lost), markers used, fit residual and position; the
// problems the station found in their geometry; a new body from the marker
// selected in the 3-D view (the station averages the markers around it
// while the object is held still); and removing one.

import { $, el, setText, setClass } from './dom.js';
import { takeNameProblem, nextTakeName } from '../take_name.js';
import { formatNumber } from '../format.js';

const HOLD_S = 1; // the station averages the markers over this long
const RADIUS_MM = { min: 20, max: 1000 }; // the station's limits (radius_m 0.02..1)
const TABLE_EVERY_MS = 200; // live cells refresh at most 5 times a second
const DEFINE_WAIT_MS = (HOLD_S + 20) * 1000; // no answer by then: give the form back

const STATE_TEXT = { tracked: 'tracked', two_markers: '2 markers', predicted: 'predicted', lost: 'lost' };

const fmtPos = (p) => (p ? p.map((v) => formatNumber(v, 3)).join(', ') : '–');

export function createRigidBodies(ctx, view) {
  const tbody = $('#body-table tbody');
  const empty = $('#body-empty');
  const problemsBox = $('#body-problems');
  const nameInput = $('#body-name');
  const radiusInput = $('#body-radius');
  const defineBtn = $('#define-body');
  const nameProblem = $('#body-name-problem');
  const selText = $('#body-selection');
  const result = $('#body-result');
  let rows = []; // by body id (the hello's order): {name, node, cells}
  let names = [];
  let seen = new Uint8Array(0); // per row: in the frame being shown
  let defining = null; // {name, timer} while the station captures
  let lastTable = 0;

  const radiusMm = () => Number(radiusInput.value);
  const radiusOk = () => {
    const r = radiusMm();
    return radiusInput.value !== '' && Number.isFinite(r) && r >= RADIUS_MM.min && r <= RADIUS_MM.max;
  };

  function nameWhy() {
    const name = nameInput.value;
    const why = takeNameProblem(name);
    if (why) return name === '' ? 'enter a name' : why;
    if (names.includes(name)) return 'a rigid body of that name exists';
    return null;
  }

  function validate() {
    const why = nameWhy();
    setText(nameProblem, nameInput.value === '' ? '' : why || (radiusOk() ? '' : `radius ${RADIUS_MM.min}-${RADIUS_MM.max} mm`));
    setClass(nameInput, 'invalid', why !== null && nameInput.value !== '');
    setClass(radiusInput, 'invalid', !radiusOk());
    defineBtn.disabled = Boolean(defining) || why !== null || !radiusOk() || !ctx.state.selection || !ctx.state.connected;
    return why;
  }
  nameInput.addEventListener('input', validate);
  nameInput.addEventListener('keydown', (e) => { if (e.key === 'Enter') define(); });
  radiusInput.addEventListener('input', () => {
    view.setReach(radiusOk() ? radiusMm() / 1000 : 0);
    validate();
  });
  view.setReach(radiusOk() ? radiusMm() / 1000 : 0);

  function showResult(kind, title, message, problems = []) {
    result.replaceChildren(el('div', { class: `report ${kind}`, dataset: { state: kind } },
      el('strong', { text: title }), message && el('span', { class: 'muted', text: ` ${message}` }),
      problems.length > 0 && el('ul', { class: 'body-warnings' }, problems.map((p) => el('li', { text: p })))));
  }

  function endDefining() {
    if (defining) clearTimeout(defining.timer);
    defining = null;
    validate();
  }

  async function define() {
    const why = validate();
    const sel = ctx.state.selection;
    if (why || !sel || !radiusOk() || defining) {
      if (why) ctx.toast(`rigid body name: ${why}`);
      else if (!sel) ctx.toast('select a marker of the object in the 3-D view first');
      return;
    }
    const name = nameInput.value;
    defining = { name, timer: null };
    validate();
    const r = await ctx.command('define_rigid_body', {
      name, centre_m: sel.position_m, radius_m: radiusMm() / 1000, seconds: HOLD_S,
    });
    if (!r || !r.ok) {
      showResult('bad', `${name} not defined:`, r ? r.message : 'no reply');
      endDefining();
      return;
    }
    ctx.toast(`Hold the object still for ${HOLD_S} s…`, 'info');
    showResult('pending', `Defining ${name}…`, `hold it still for ${HOLD_S} s`);
    defining.timer = setTimeout(() => {
      showResult('bad', `${name}: no answer from the station`, '');
      endDefining();
    }, DEFINE_WAIT_MS);
  }
  defineBtn.addEventListener('click', define);

  async function remove(name) {
    if (!window.confirm(`Remove the rigid body "${name}"? It is no longer tracked and is taken out of rigidbodies.yaml.`)) return;
    const r = await ctx.command('remove_rigid_body', { name });
    if (r && r.ok) ctx.toast(r.message || `${name} removed`, 'info');
  }

  function makeRow(name, i) {
    const cells = {
      state: el('td', { class: 'body-state', text: '–' }),
      markers: el('td', { text: '–' }),
      residual: el('td', { text: '–' }),
      position: el('td', { class: 'body-pos', text: '–' }),
    };
    const removeBtn = el('button', { class: 'remove small', text: '✕', title: `remove ${name}` });
    removeBtn.addEventListener('click', () => remove(name));
    const swatch = el('span', { class: 'swatch' });
    const node = el('tr', { class: 'body-row', dataset: { body: name, id: String(i), state: 'lost' } },
      el('td', { class: 'body-name' }, swatch, name), cells.state, cells.markers, cells.residual, cells.position,
      el('td', {}, removeBtn));
    return { name, node, cells, swatch };
  }

  function onHello(h) {
    const rb = h.rigid_bodies;
    names = rb.bodies.map((b) => b.name);
    // Rows are kept while the body list is the same, so a button about to be
    // clicked is not swapped out by a hello.
    if (rows.length !== names.length || rows.some((r, i) => r.name !== names[i])) {
      rows = names.map(makeRow);
      rows.forEach((r, i) => { r.swatch.style.background = view.bodyColorCss(i); });
      tbody.replaceChildren(...rows.map((r) => r.node));
      seen = new Uint8Array(rows.length);
    }
    empty.hidden = rows.length > 0;
    setText($('#body-count'), `${rows.length}`);
    const problems = rb.dropped > 0 ? [...rb.problems, `${rb.dropped} malformed rigid body entries ignored`] : rb.problems;
    problemsBox.replaceChildren(...problems.map((p) => el('div', { class: 'body-problem', text: p })));
    if (nameInput.value === '' || names.includes(nameInput.value)) nameInput.value = nextTakeName(names, 'body');
    validate();
    lastTable = 0;
  }

  function onFrame(f) {
    const now = performance.now();
    if (now - lastTable < TABLE_EVERY_MS) return;
    lastTable = now;
    seen.fill(0);
    for (const b of f.bodies) {
      const r = rows[b.id];
      if (!r) continue;
      seen[b.id] = 1;
      if (r.node.dataset.state !== b.state) r.node.dataset.state = b.state;
      setText(r.cells.state, STATE_TEXT[b.state] || b.state);
      setText(r.cells.markers, String(b.markers));
      const lost = b.state === 'lost';
      setText(r.cells.residual, lost ? '–' : formatNumber(b.residual_mm, 2));
      setText(r.cells.position, lost ? '–' : fmtPos(b.p));
    }
    for (let i = 0; i < rows.length; i++) {
      if (seen[i]) continue;
      const r = rows[i];
      if (r.node.dataset.state !== 'none') r.node.dataset.state = 'none';
      setText(r.cells.state, '–');
    }
  }

  function onSelection(sel) {
    setText(selText, sel
      ? `Selected ${fmtPos(sel.position_m)} m${sel.body >= 0 && names[sel.body] ? ` (a marker of ${names[sel.body]})` : ''}`
      : 'Click a marker of the object in the 3-D view.');
    setClass(selText, 'selected', Boolean(sel));
    validate();
  }

  function onDefined(m) {
    if (m.ok) {
      showResult('ok', 'Defined:', m.message || m.name, m.problems);
    } else {
      showResult('bad', `${m.name} not defined:`, m.message, m.problems);
    }
    endDefining();
  }

  function onConnection() {
    if (!ctx.state.connected && defining) {
      showResult('bad', `${defining.name}: connection lost while defining`, '');
      endDefining();
    }
    validate();
  }

  onSelection(null);
  return { onHello, onFrame, onSelection, onDefined, onConnection };
}
