// Shared by the console's end-to-end tests: start `mocap live` on the
// simulator with a fresh sessions folder, learn its address, stop it with
// SIGINT and check that it ends cleanly.
import { spawn } from 'node:child_process';
import { mkdtempSync } from 'node:fs';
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
