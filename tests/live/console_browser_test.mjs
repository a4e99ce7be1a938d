// The live console in a real browser: Debian's chromium, headless, driven
// by puppeteer-core over the DevTools protocol, against `mocap live` on the
// simulator. It checks the page's own state (window.mocapConsole), not only
// that it loaded:
//   1. live view of the performer: 6 camera tiles with blobs, the markers
//      in the 3-D view within 1 of the true count, the skeleton drawn;
//   2. the guided flow with the page's buttons: wand coverage fills,
//      Calibrate gives "excellent" within 1 mm of the true rig, the floor
//      from the L-frame, save the rig, record 5 s of the performer, the take
//      listed, Reconstruct, playback shows the markers.
// Screenshots go to $MOCAP_SCREENSHOT_DIR (scripts/live-screenshots.sh puts
// them in docs/images/), else to a temporary folder.
import { writeFileSync } from 'node:fs';
import path from 'node:path';
import {
  startLive, stopLive, waitFor, check, kSkip, chromium, loadPuppeteer, launchBrowser, pageState,
  clickWhenEnabled, screenshotDir,
} from './harness.mjs';


const shots = screenshotDir();

const state = pageState;

const click = clickWhenEnabled;

async function liveView(page, live) {
  await page.goto(live.url, { waitUntil: 'load' });
  await waitFor('connected with the rig', () => state(page, 'c.connected && c.hello && c.lastStatus'));
  const markers = await state(page, 'c.hello.marker_names.length');
  const cameras = await state(page, 'c.hello.rig.cameras.length');
  check(cameras === 6, `6 cameras in the rig, got ${cameras}`);
  await waitFor('6 tiles with blobs', () =>
    state(page, 'c.cameraTiles.length === 6 && c.cameraTiles.every((t) => t.blobsDrawn > 0)'));
  // The routine starts standing: every marker in view of enough cameras.
  const view = await waitFor('the performer in the 3-D view', async () => {
    const v = await state(page, 'c.view');
    const bones = await state(page, 'c.hello.bones.length');
    return Math.abs(v.markersShown - markers) <= 1 && v.bonesShown >= 0.8 * bones && v;
  });
  console.log(`live view: ${view.markersShown} markers shown (true ${markers}), ` +
    `${view.labelledShown} labelled, ${view.bonesShown} bones, ${view.trailsShown} trails`);
  // Frame rate of the 3-D view, measured by the page with requestAnimationFrame.
  await new Promise((r) => setTimeout(r, 3000));
  const fps = await state(page, 'c.view.fps');
  console.log(`view: ${fps.toFixed(1)} fps (headless chromium, software rendering)`);
  await page.screenshot({ path: path.join(shots, 'live-console.png') });
  return { markers, view, fps };
}

const started = Date.now();
const elapsed = () => `${((Date.now() - started) / 1000).toFixed(1)} s`;

async function guidedFlow(page) {
  // 1. Wand wave: coverage fills until every camera has enough.
  await click(page, '#wand-scene');
  await waitFor('the wand scene', () => state(page, 'c.lastStatus.scene === "wand"'));
  const coverage = await waitFor('wand coverage on every camera', () => state(page,
    'c.lastStatus.coverage.cameras.length === 6 && ' +
    'c.lastStatus.coverage.cameras.every((k) => k.samples >= c.lastStatus.coverage.needed) && ' +
    'c.lastStatus.coverage'), 6000);
  console.log(`${elapsed()}: wand coverage complete`);
  await page.screenshot({ path: path.join(shots, 'live-wand-coverage.png') });
  // 2. Calibrate: the report follows.
  await click(page, '#calibrate');
  const calibration = await waitFor('the calibration report',
    () => state(page, 'c.lastReport.calibrate'), 6000);
  check(calibration.ok !== false && calibration.grade === 'excellent',
    'calibration excellent: ' + JSON.stringify(calibration).slice(0, 300));
  check(calibration.vs_truth && calibration.vs_truth.position_mm < 1.0,
    'wand rig within 1 mm of the truth: ' + JSON.stringify(calibration.vs_truth));
  console.log(`${elapsed()}: calibrated`);
  await page.screenshot({ path: path.join(shots, 'live-calibration-report.png') });
  // 3. The floor from the L-frame.
  await click(page, '#floor');
  const floor = await waitFor('the floor report', () => state(page, 'c.lastReport.floor'), 6000);
  check(floor.ok, 'floor set: ' + JSON.stringify(floor));
  check(floor.vs_truth && floor.vs_truth.position_mm < 1.0,
    'rig with the floor within 1 mm of the truth: ' + JSON.stringify(floor.vs_truth));
  console.log(`${elapsed()}: floor set`);
  // 4. Save the rig and go on with it.
  await click(page, '#save-rig');
  await waitFor('the rig saved', () => state(page, 'c.lastStatus.rig.saved'));
  // The performer: record 5 s.
  await page.select('#scene-select', 'performer');
  await waitFor('the performer scene', () => state(page, 'c.lastStatus.scene === "performer"'));
  await page.$eval('#take-name', (e) => {
    e.value = 'routine1';
    e.dispatchEvent(new Event('input'));
  });
  await click(page, '#record');
  await waitFor('recording', () => state(page, 'c.lastStatus.mode === "recording"'), 600)
    .catch(async (e) => { throw new Error(e.message + ' replies: ' + JSON.stringify(await state(page, 'c.replies'))); });
  await waitFor('5 s recorded', () => state(page, 'c.lastStatus.take && c.lastStatus.take.elapsed_s >= 5'));
  await page.screenshot({ path: path.join(shots, 'live-recording.png') });
  await click(page, '#stop');
  await waitFor('the take listed', () => state(page, '(c.takes || []).some((t) => t.name === "routine1")'));
  await click(page, '.take-row[data-take="routine1"] .reconstruct');
  await waitFor('the take reconstructed', () => state(page,
    'c.takes.some((t) => t.name === "routine1" && t.reconstructed)'), 6000);
  await click(page, '.take-row[data-take="routine1"] .play');
  const playback = await waitFor('playback with markers', () => state(page,
    'c.playback && c.playback.take === "routine1" && c.playback.frames > 0 && ' +
    'c.view.markersShown > 0 && { frames: c.playback.frames, markers: c.view.markersShown }'));
  await page.screenshot({ path: path.join(shots, 'live-playback.png') });
  return { coverage, calibration, floor, playback };
}

async function main() {
  const puppeteer = await loadPuppeteer();
  if (!puppeteer) {
    console.log(`SKIP: needs ${chromium} and puppeteer-core in apps/live/node_modules (bash scripts/setup.sh)`);
    process.exit(kSkip);
  }
  const live = await startLive(['--scene', 'performer']);
  const browser = await launchBrowser(puppeteer);
  const pageErrors = [];
  try {
    const page = await browser.newPage();
    page.on('pageerror', (e) => pageErrors.push(String(e)));
    const view = await liveView(page, live);
    const flow = await guidedFlow(page);
    check(pageErrors.length === 0, 'no page errors: ' + pageErrors.join('; '));
    const summary = {
      markers_true: view.markers, markers_shown: view.view.markersShown,
      labelled_shown: view.view.labelledShown, bones_shown: view.view.bonesShown,
      view_fps_headless: Number(view.fps.toFixed(1)),
      calibration_grade: flow.calibration.grade,
      wand_rig_vs_truth_mm: flow.calibration.vs_truth.position_mm,
      floor_rig_vs_truth_mm: flow.floor.vs_truth.position_mm,
      playback_frames: flow.playback.frames,
    };
    writeFileSync(path.join(shots, 'console_browser_test.json'), JSON.stringify(summary, null, 2) + '\n');
    console.log('console_browser: ok ' + JSON.stringify(summary));
  } finally {
    await browser.close();
    const code = await stopLive(live);
    if (code !== 0) throw new Error('mocap live ended with ' + code + '\n' + live.stderr());
  }
}

main().catch((error) => { console.error(error); process.exit(1); });
