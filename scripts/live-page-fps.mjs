// The console's 3-D view frame rate in Chromium, measured by the page's
// clock (performance.now() over requestAnimationFrame for 5 s) while
// `mocap live` streams the performer (39 markers with trails, 25 bones).
// Headless Chromium renders in software (SwiftShader) here; a real GPU is
// what the 60 fps aim is for.
//   node scripts/live-page-fps.mjs build/release/apps/mocap
import { createRequire } from 'node:module';
import { mkdtempSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { startLive, stopLive, waitFor } from '../tests/live/harness.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const require = createRequire(path.join(here, '..', 'apps', 'live', 'package.json'));
const puppeteer = (await import(require.resolve('puppeteer-core'))).default;

const live = await startLive(['--scene', 'performer']);
const browser = await puppeteer.launch({
  executablePath: process.env.MOCAP_CHROMIUM || '/usr/bin/chromium', headless: true,
  userDataDir: mkdtempSync(path.join(tmpdir(), 'mocap-chromium-')),
  args: ['--no-sandbox', '--disable-gpu', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
    '--disable-background-networking', '--disable-component-update', '--disable-sync', '--no-first-run'],
});
try {
  for (const [width, height] of [[1600, 1000], [1280, 800], [800, 600]]) {
    const page = await browser.newPage();
    await page.setViewport({ width, height });
    await page.goto(live.url);
    await waitFor('markers', () => page.evaluate(() => window.mocapConsole?.view?.markersShown > 30));
    const result = await page.evaluate(() => new Promise((resolve) => {
      const times = [];
      const start = performance.now();
      const tick = (now) => {
        times.push(now);
        if (now - start < 5000) requestAnimationFrame(tick); else resolve(times);
      };
      requestAnimationFrame(tick);
    }).then((times) => {
      const gaps = times.slice(1).map((t, i) => t - times[i]).sort((a, b) => a - b);
      return { fps: (times.length - 1) / ((times.at(-1) - times[0]) / 1000),
        worst_ms: gaps.at(-1), p95_ms: gaps[Math.floor(gaps.length * 0.95)],
        markers: window.mocapConsole.view.markersShown, trails: window.mocapConsole.view.trailsShown,
        bones: window.mocapConsole.view.bonesShown };
    }));
    console.log(JSON.stringify({ viewport: `${width}x${height}`, ...result }));
    await page.close();
  }
} finally {
  await browser.close();
  await stopLive(live);
}
process.exit(0);
