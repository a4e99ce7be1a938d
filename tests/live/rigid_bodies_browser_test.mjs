// Rigid bodies in the live console, in a real browser (Debian's chromium,
// headless, puppeteer-core), against `mocap live` on the simulator:
//   1. the props scene: the three drones tracked in the frames, drawn in the
//      3-D view (triads and their markers) and listed in the Rigid bodies
//      panel as tracked; a screenshot of it;
//   2. a new body from the page: switch to the static L-frame scene, click
//      one of its markers in the 3-D view (picking), define "lframe_body"
//      with the form (radius 600 mm), wait for rigid_body_defined ok, the new
//      body in the hello, in rigidbodies.yaml and tracked in the panel; then
//      remove it with its row's button and check it is gone everywhere.
// Every wait is on a condition (no fixed sleeps), with limits generous
// enough for a machine under stress-ng. Screenshots go to
// $MOCAP_SCREENSHOT_DIR (scripts/live-screenshots.sh: docs/images/), else to
// a temporary folder.
import { existsSync, readFileSync } from 'node:fs';
import path from 'node:path';
import {
  startLive, stopLive, waitFor, check, kSkip, chromium, loadPuppeteer, launchBrowser, pageState,
  clickWhenEnabled, screenshotDir,
} from './harness.mjs';

const DRONES = ['drone1', 'drone2', 'drone3'];
const BODY = 'lframe_body';

const shots = screenshotDir();

const started = Date.now();
const elapsed = () => `${((Date.now() - started) / 1000).toFixed(1)} s`;

const state = pageState;

const click = clickWhenEnabled;

async function setInput(page, selector, value) {
  await page.$eval(selector, (e, v) => {
    e.value = v;
    e.dispatchEvent(new Event('input'));
  }, value);
}

const bodiesIn = (frame, names, wanted) =>
  names.every((n) => (frame.bodies || []).some((b) => b.name === n && b.state === wanted));

// What rigidbodies.yaml in the sessions folder names (the station saves there).
function savedBodies(sessions) {
  const file = path.join(sessions, 'rigidbodies.yaml');
  if (!existsSync(file)) return null;
  return [...readFileSync(file, 'utf8').matchAll(/name:\s*(\S+)/g)].map((m) => m[1]);
}

async function props(page, live) {
  await page.goto(live.url, { waitUntil: 'load' });
  await waitFor('connected with the drones in the hello', () => state(page,
    'c.connected && c.hello && c.hello.schema === 1 && c.hello.rigid_bodies.bodies.length === 3'));
  const names = await state(page, 'c.hello.rigid_bodies.bodies.map((b) => b.name)');
  check(JSON.stringify(names) === JSON.stringify(DRONES), `the hello names the drones: ${names}`);
  // One frame with all three tracked: the drones fly and hide markers from
  // each other, so any one of them may briefly be on two markers or predicted.
  const frame = await waitFor('a frame with the three drones tracked', async () => {
    const f = await state(page, 'c.lastFrame');
    return f && bodiesIn(f, DRONES, 'tracked') && f;
  });
  check(frame.schema === 1 && frame.sent_us >= frame.complete_us && frame.complete_us >= frame.exposure_us,
    `frame timing fields in order: ${frame.exposure_us} ${frame.complete_us} ${frame.sent_us}`);
  check(frame.markers.some((m) => m[4] === 0), 'markers carry their body index');
  await waitFor('the panel shows the three drones tracked', () => page.evaluate((names) =>
    names.every((n) => document.querySelector(`#body-table .body-row[data-body="${n}"][data-state="tracked"]`)), DRONES));
  const view = await waitFor('the drones drawn in the 3-D view', () => state(page,
    'c.view.bodiesShown === 3 && c.view.bodyMarkersShown >= 8 && c.view'));
  console.log(`${elapsed()}: props: ${view.bodiesShown} bodies shown, ${view.bodyMarkersShown} of their markers, ` +
    `${view.markersShown} markers in all`);
  // The screenshot: closer in (the wheel zooms towards the view's centre),
  // the panel in sight, a moment when all three are tracked.
  const box = await page.$eval('#view3d', (e) => { const r = e.getBoundingClientRect(); return { x: r.x + r.width / 2, y: r.y + r.height / 2 }; });
  await page.mouse.move(box.x, box.y);
  for (let i = 0; i < 4; ++i) await page.mouse.wheel({ deltaY: -400 });
  await page.$eval('#rigid-bodies', (e) => e.scrollIntoView());
  await waitFor('all three tracked for the screenshot', () => page.evaluate((names) =>
    names.every((n) => document.querySelector(`#body-table .body-row[data-body="${n}"][data-state="tracked"]`)) &&
    window.mocapConsole.view.bodiesTracked === 3, DRONES));
  await page.screenshot({ path: path.join(shots, 'live-rigid-bodies.png') });
  await page.click('#reset-view');
}

// The L-frame's markers: static, on the floor at the origin.
async function lframeMarkers(page) {
  return waitFor('the four L-frame markers, still', async () => {
    const f = await state(page, 'c.lastFrame');
    const floor = f ? f.markers.filter((m) => Math.abs(m[2]) < 0.1 && Math.hypot(m[0], m[1]) < 1) : [];
    return floor.length === 4 && floor;
  });
}

async function defineAndRemove(page, live) {
  await page.select('#scene-select', 'lframe');
  await waitFor('the lframe scene', () => state(page, 'c.lastStatus.scene === "lframe"'));
  const floor = await lframeMarkers(page);
  // Pick the corner (the marker nearest the origin) with a real click where
  // the page draws it.
  const corner = floor.reduce((a, b) => (Math.hypot(a[0], a[1]) <= Math.hypot(b[0], b[1]) ? a : b));
  const at = await state(page, `c.projectPoint(${JSON.stringify(corner.slice(0, 3))})`);
  check(at, 'the corner marker is on the screen');
  await page.mouse.click(at.x, at.y);
  const selection = await waitFor('the corner selected', () => state(page, 'c.selection'));
  const off = Math.hypot(...selection.position_m.map((v, k) => v - corner[k]));
  check(off < 0.01, `the click selected the corner marker (${(off * 1000).toFixed(1)} mm off)`);
  check(await page.$eval('#body-selection', (e) => e.classList.contains('selected')), 'the panel shows the selection');
  // A click far from any marker clears it; selectPoint sets it again.
  const empty = await page.$eval('#view3d', (e) => { const r = e.getBoundingClientRect(); return { x: r.x + 30, y: r.bottom - 30 }; });
  await page.mouse.click(empty.x, empty.y);
  await waitFor('the selection cleared', () => state(page, 'c.selection === null'));
  await state(page, `c.selectPoint(${JSON.stringify(selection.position_m)})`);
  console.log(`${elapsed()}: selected the L-frame corner at ${selection.position_m.map((v) => v.toFixed(3)).join(', ')}`);

  // The form checks the name as the station would before a round trip.
  await setInput(page, '#body-name', '.hidden');
  check(await page.$eval('#define-body', (e) => e.disabled), 'a name starting with . is refused');
  check(await page.$eval('#body-name-problem', (e) => e.textContent !== ''), 'and the reason shown');
  await setInput(page, '#body-name', 'drone1');
  check(await page.$eval('#define-body', (e) => e.disabled), 'an existing name is refused');
  await setInput(page, '#body-name', BODY);
  await setInput(page, '#body-radius', '600');
  await click(page, '#define-body');
  const defined = await waitFor('rigid_body_defined', () => state(page,
    `c.lastRigidBodyDefined && c.lastRigidBodyDefined.name === "${BODY}" && c.lastRigidBodyDefined`));
  check(defined.ok, `${BODY} defined: ${JSON.stringify(defined)}`);
  console.log(`${elapsed()}: ${defined.message}`);
  await waitFor(`${BODY} in the hello`, () => state(page,
    `c.hello.rigid_bodies.bodies.some((b) => b.name === "${BODY}" && b.markers_mm.length === 4)`));
  check((savedBodies(live.sessions) || []).includes(BODY), `${BODY} saved in rigidbodies.yaml`);
  await waitFor(`${BODY} tracked in the frames and the panel`, async () =>
    bodiesIn(await state(page, 'c.lastFrame'), [BODY], 'tracked') &&
    page.$eval(`#body-table .body-row[data-body="${BODY}"]`, (e) => e.dataset.state === 'tracked'));
  check(await page.$eval('#body-result .report', (e) => e.dataset.state === 'ok'), 'the form shows the result');
  await page.$eval('#rigid-bodies', (e) => e.scrollIntoView());
  await page.screenshot({ path: path.join(shots, 'live-rigid-body-defined.png') });

  // Remove it with its row's button (the confirm is accepted).
  await click(page, `#body-table .body-row[data-body="${BODY}"] .remove`);
  await waitFor(`${BODY} gone from the hello and the panel`, async () =>
    (await state(page, `!c.hello.rigid_bodies.bodies.some((b) => b.name === "${BODY}")`)) &&
    !(await page.$(`#body-table .body-row[data-body="${BODY}"]`)));
  await waitFor(`${BODY} gone from the frames`, async () => {
    const f = await state(page, 'c.lastFrame');
    return f && !f.bodies.some((b) => b.name === BODY);
  });
  check(!(savedBodies(live.sessions) || []).includes(BODY), `${BODY} removed from rigidbodies.yaml`);
  console.log(`${elapsed()}: ${BODY} removed`);
}

async function main() {
  const puppeteer = await loadPuppeteer();
  if (!puppeteer) {
    console.log(`SKIP: needs ${chromium} and puppeteer-core in apps/live/node_modules (bash scripts/setup.sh)`);
    process.exit(kSkip);
  }
  const live = await startLive(['--scene', 'props']);
  const browser = await launchBrowser(puppeteer);
  const pageErrors = [];
  try {
    const page = await browser.newPage();
    page.on('pageerror', (e) => pageErrors.push(String(e)));
    page.on('dialog', (d) => d.accept()); // the remove button's confirm
    await props(page, live);
    await defineAndRemove(page, live);
    const errors = await state(page, 'c.errors.map((e) => e.text)');
    check(pageErrors.length === 0, 'no page errors: ' + pageErrors.join('; '));
    check(errors.length === 0, 'no errors logged by the page: ' + errors.join('; '));
    console.log(`rigid_bodies_browser: ok (${elapsed()})`);
  } finally {
    await browser.close();
    const code = await stopLive(live);
    if (code !== 0) throw new Error('mocap live ended with ' + code + '\n' + live.stderr());
  }
}

main().catch((error) => { console.error(error); process.exit(1); });
