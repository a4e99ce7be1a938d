// Shared by the console's end-to-end tests: start `mocap live` on the
// simulator with a fresh sessions folder, learn its address, stop it with
// SIGINT and check that it ends cleanly.
import { spawn } from 'node:child_process';
import { existsSync, mkdirSync, mkdtempSync } from 'node:fs';
import { createRequire } from 'node:module';
import { tmpdir } from 'node:os';
import path from 'node:path';

export const kSkip = 77;  // ctest SKIP_RETURN_CODE

export function mocapBinary() {
  const binary = process.env.MOCAP_BINARY || process.argv[2];
  if (!binary) throw new Error('give the mocap binary as MOCAP_BINARY or the first argument');
  return binary;
}

// Resolves {url, port, sessions, child, stderr()} once the address is printed.
export function startLive(extraArgs = [], { sessions } = {}) {
  const dir = sessions || mkdtempSync(path.join(tmpdir(), 'mocap-live-'));
  const child = spawn(mocapBinary(), ['live', '--default-rig', '--source', 'sim', '--port', '0',
    '--sessions', dir, ...extraArgs], { stdio: ['ignore', 'pipe', 'pipe'] });
  let stderr = '';
  child.stderr.on('data', (d) => { stderr += d; });
  // However the test ends (a failed check, an exception), the station goes too.
  process.on('exit', () => { if (child.exitCode === null) child.kill('SIGKILL'); });
  return new Promise((resolve, reject) => {
    let stdout = '';
    const timer = setTimeout(() => reject(new Error('mocap live printed no address:\n' + stderr)),
      120000);
    child.on('exit', (code) => { clearTimeout(timer); reject(new Error(`mocap live exited ${code}:\n${stderr}`)); });
    child.stdout.on('data', (d) => {
      stdout += d;
      const match = stdout.match(/open (http:\/\/\S+)/);
      if (match) {
        clearTimeout(timer);
        child.removeAllListeners('exit');
        const url = new URL(match[1]);
        resolve({ url: match[1], port: Number(url.port), host: url.host, sessions: dir, child,
          stderr: () => stderr });
      }
    });
  });
}

// SIGINT, then the exit status (null on a signal: a crash).
export function stopLive(live) {
  return new Promise((resolve) => {
    if (live.child.exitCode !== null) { resolve(live.child.exitCode); return; }
    live.child.on('exit', (code) => resolve(code));
    live.child.kill('SIGINT');
  });
}

// Polls `check` (which returns a value or throws/returns falsy) every 50 ms;
// the limit counts polls, generous so a busy machine only makes it slower.
export async function waitFor(what, check, polls = 2400) {
  let last;
  for (let i = 0; i < polls; ++i) {
    try {
      last = await check();
      if (last) return last;
    } catch (e) { last = e; }
    await new Promise((r) => setTimeout(r, 50));
  }
  throw new Error(`timed out waiting for ${what} (last: ${last})`);
}

export function check(condition, message) {
  if (!condition) throw new Error('check failed: ' + message);
}

// The browser tests' shared parts: Debian's chromium driven by puppeteer-core
// (from apps/live/node_modules), the page's state, its buttons.
const liveDir = path.join(path.dirname(new URL(import.meta.url).pathname), '..', '..', 'apps', 'live');
export const chromium = process.env.MOCAP_CHROMIUM || '/usr/bin/chromium';

// puppeteer-core, or null (the test then skips) without chromium or it.
export async function loadPuppeteer() {
  if (!existsSync(chromium)) return null;
  try {
    const require = createRequire(path.join(liveDir, 'package.json'));
    return (await import(require.resolve('puppeteer-core'))).default;
  } catch {
    return null;
  }
}

// Headless chromium at 1600x1000 with software WebGL (no GPU on CI).
export function launchBrowser(puppeteer) {
  return puppeteer.launch({
    executablePath: chromium,
    headless: true,
    userDataDir: mkdtempSync(path.join(tmpdir(), 'mocap-chromium-')),
    args: ['--no-sandbox', '--disable-gpu', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
      '--disable-background-networking', '--disable-component-update', '--disable-sync',
      '--no-first-run', '--window-size=1600,1000'],
    defaultViewport: { width: 1600, height: 1000 },
  });
}

// An expression over the page's state (`c` is window.mocapConsole).
export function pageState(page, expression) {
  return page.evaluate(`(() => { const c = window.mocapConsole; return ${expression}; })()`);
}

// Clicks a button once it is enabled: the element's own click, so a toast
// over the button does not swallow it.
export async function clickWhenEnabled(page, selector) {
  await waitFor(`${selector} enabled`, () =>
    page.evaluate((s) => { const e = document.querySelector(s); return e && !e.disabled; }, selector));
  await page.$eval(selector, (e) => { e.scrollIntoView(); e.click(); });
}

// Where screenshots go: $MOCAP_SCREENSHOT_DIR (scripts/live-screenshots.sh),
// else a temporary folder.
export function screenshotDir() {
  const dir = process.env.MOCAP_SCREENSHOT_DIR || mkdtempSync(path.join(tmpdir(), 'mocap-shots-'));
  mkdirSync(dir, { recursive: true });
  return dir;
}
