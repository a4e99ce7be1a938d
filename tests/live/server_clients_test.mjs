// The console's server under bad clients, against a running `mocap live`
// on the simulator, with independent clients: Node's own WebSocket (undici)
// and raw TCP sockets. Malformed messages, a client that stops reading, 20
// clients at once, a cross-origin connection and paths in take names: no
// crash, no stall of capture, and the bad ones refused.
import net from 'node:net';
import { existsSync, readdirSync } from 'node:fs';
import path from 'node:path';
import { startLive, stopLive, waitFor, check, kSkip } from './harness.mjs';

// A client that keeps the latest of each message type and counts frames.
function connect(url) {
  const ws = new WebSocket(url);
  const client = { ws, frames: 0, replies: [], last: {} };
  ws.onmessage = (event) => {
    const message = JSON.parse(event.data);
    client.last[message.type] = message;
    if (message.type === 'frame') client.frames++;
    if (message.type === 'reply') client.replies.push(message);
  };
  client.open = new Promise((resolve, reject) => { ws.onopen = resolve; ws.onerror = reject; });
  return client;
}

// Raw handshake; resolves with the status line and the socket.
function rawUpgrade(port, headers) {
  return new Promise((resolve, reject) => {
    const socket = net.connect(port, '127.0.0.1', () => {
      socket.write(`GET /ws HTTP/1.1\r\nHost: ${headers.host || '127.0.0.1:' + port}\r\n` +
        'Upgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Version: 13\r\n' +
        'Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n' +
        (headers.origin ? `Origin: ${headers.origin}\r\n` : '') + '\r\n');
    });
    let answer = '';
    const onData = (data) => {
      answer += data.toString('latin1');
      const end = answer.indexOf('\r\n');
      if (end >= 0) { socket.off('data', onData); resolve({ status: answer.slice(0, end), socket }); }
    };
    socket.on('data', onData);
    socket.on('error', reject);
  });
}

async function main() {
  if (typeof WebSocket === 'undefined') {
    console.log('SKIP: this Node.js has no WebSocket client (needs 20.10 or later)');
    process.exit(kSkip);
  }
  const live = await startLive();
  const wsUrl = `ws://${live.host}/ws`;
  try {
    const a = connect(wsUrl);
    await a.open;
    await waitFor('hello, status and frames', () => a.last.hello && a.last.status && a.frames > 10);

    // Malformed messages: each answered with a refusal, the connection kept.
    const bad = ['not json', '{}', '[', '{"type":"command"}', '{"type":"command","command":42}',
      'x'.repeat(100 * 1024)];
    for (const text of bad) a.ws.send(text);
    a.ws.send(new Uint8Array([1, 2, 3]));  // binary
    await waitFor('a refusal for each malformed message',
      () => a.replies.filter((r) => r.ok === false).length >= bad.length + 1);

    // Paths in take names: refused, nothing made outside the sessions folder.
    const names = ['../escaped', 'a/b', '/tmp/abs', '..', '.hidden', 'x'.repeat(65), 'a\\b'];
    names.forEach((take, i) =>
      a.ws.send(JSON.stringify({ type: 'command', id: 100 + i, command: 'record', take })));
    await waitFor('refusals of the take names',
      () => names.every((_, i) => a.replies.some((r) => r.id === 100 + i && r.ok === false)));
    check(!existsSync(path.join(live.sessions, '..', 'escaped')), 'no folder beside the sessions');
    check(readdirSync(live.sessions).every((n) => n === '.live'), 'no take was made');

    // Cross-origin and foreign Host: refused before any WebSocket exists.
    const foreign = await rawUpgrade(live.port, { origin: 'http://evil.example' });
    check(foreign.status.includes(' 403 '), 'cross-origin refused: ' + foreign.status);
    foreign.socket.destroy();
    const rebinding = await rawUpgrade(live.port, { host: 'evil.example:' + live.port });
    check(rebinding.status.includes(' 403 '), 'foreign Host refused: ' + rebinding.status);
    rebinding.socket.destroy();
    const same = await rawUpgrade(live.port, { origin: `http://${live.host}` });
    check(same.status.includes(' 101 '), 'same origin accepted: ' + same.status);

    // That socket now stops reading: only its own messages are dropped.
    same.socket.pause();
    await waitFor('the stalled client listed', () => a.last.status.clients.length === 2);
    const setsBefore = a.last.status.pipeline.sets;
    const framesBefore = a.frames;
    // It answers no pings: civetweb closes it after its ping timeout. Until
    // then, and after, the good client and capture go on. (Drops from a
    // full socket are counted per client: tests/live/live_server_test.cc.)
    await waitFor('the stalled client disconnected', () => a.last.status.clients.length === 1);
    check(a.frames > framesBefore + 120, 'the good client kept getting frames');
    check(a.last.status.pipeline.sets > setsBefore + 240, 'capture went on');
    const mine = a.last.status.clients;
    check(mine[0].dropped === 0, 'the good client lost nothing: ' + JSON.stringify(mine));

    // 20 clients at once: each gets the hello and frames.
    const many = Array.from({ length: 20 }, () => connect(wsUrl));
    await Promise.all(many.map((c) => c.open));
    await waitFor('20 clients with frames', () => many.every((c) => c.last.hello && c.frames >= 5));
    many.forEach((c) => c.ws.close());
    await waitFor('the 20 gone', () => a.last.status.clients.length === 1);
    const framesNow = a.frames;
    await waitFor('frames still flowing', () => a.frames > framesNow + 10);
    same.socket.destroy();
    a.ws.close();
    console.log(`server_clients: ok (stalled client disconnected; ` +
      `good client ${a.frames} frames, 20 extra clients served)`);
  } finally {
    const code = await stopLive(live);
    if (code !== 0) {
      console.error(live.stderr());
      throw new Error('mocap live ended with ' + code);
    }
  }
}

main().catch((error) => { console.error(error); process.exit(1); });
