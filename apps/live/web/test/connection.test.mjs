import { test } from 'node:test';
import assert from 'node:assert/strict';
import { Connection, backoffMs } from '../connection.js';

class FakeSocket {
  constructor(url) { this.url = url; this.readyState = 0; this.sent = []; }
  send(t) { this.sent.push(JSON.parse(t)); }
  close() { this.readyState = 3; this.onclose?.(); }
  open() { this.readyState = 1; this.onopen?.(); }
  deliver(obj) { this.onmessage?.({ data: typeof obj === 'string' ? obj : JSON.stringify(obj) }); }
}

function fakeTimers() {
  const timers = new Map();
  let next = 1;
  return {
    timers,
    setTimeout(fn, ms) { timers.set(next, { fn, ms }); return next++; },
    clearTimeout(id) { timers.delete(id); },
    fire(ms) { for (const [id, t] of [...timers]) if (t.ms === ms) { timers.delete(id); t.fn(); } },
  };
}

function setup() {
  const sockets = [];
  const states = [];
  const messages = [];
  const errors = [];
  const timers = fakeTimers();
  const c = new Connection({
    url: 'ws://h/ws?token=t',
    createSocket: (u) => { const s = new FakeSocket(u); sockets.push(s); return s; },
    onMessage: (m, cmd) => messages.push([m, cmd]),
    onError: (e) => errors.push(e),
    onState: (s) => states.push(s),
    timers,
    replyTimeoutMs: 1000,
  });
  c.start();
  return { c, sockets, states, messages, errors, timers };
}

test('backoff doubles and is capped', () => {
  assert.deepEqual([0, 1, 2, 3, 4, 5, 10].map((a) => backoffMs(a)), [500, 1000, 2000, 4000, 8000, 8000, 8000]);
});

test('replies resolve the command with the same id; ids are unique', async () => {
  const { c, sockets, messages } = setup();
  sockets[0].open();
  const a = c.send('mask');
  const b = c.send('record', { take: 't1' });
  const [m1, m2] = sockets[0].sent;
  assert.equal(m1.type, 'command');
  assert.notEqual(m1.id, m2.id);
  assert.equal(m2.take, 't1');
  sockets[0].deliver({ type: 'reply', id: m2.id, ok: false, message: 'disk full' });
  sockets[0].deliver({ type: 'reply', id: m1.id, ok: true });
  assert.deepEqual(await b, { type: 'reply', id: m2.id, ok: false, message: 'disk full' });
  assert.equal((await a).ok, true);
  assert.equal(messages[0][1], 'record');
});

test('sending while disconnected rejects at once', async () => {
  const { c } = setup();
  await assert.rejects(c.send('mask'), /not connected/);
});

test('a dropped socket rejects pending commands and reconnects with backoff', async () => {
  const { c, sockets, states, timers } = setup();
  sockets[0].open();
  const p = c.send('calibrate');
  sockets[0].close();
  await assert.rejects(p, /closed/);
  assert.equal(states.at(-1).retryInMs, 500);
  timers.fire(500);
  assert.equal(sockets.length, 2);
  sockets[1].close();
  assert.equal(states.at(-1).retryInMs, 1000);
  timers.fire(1000);
  sockets[2].open();
  assert.equal(c.connected, true);
  sockets[2].close();
  assert.equal(states.at(-1).retryInMs, 500); // a good connection resets the backoff
  const before = c.nextId;
  timers.fire(500);
  sockets[3].open();
  c.send('takes');
  assert.ok(sockets[3].sent[0].id >= before); // ids never restart
});

test('no reply in time rejects; malformed messages go to onError', async () => {
  const { c, sockets, timers, errors, messages } = setup();
  sockets[0].open();
  const p = c.send('floor');
  timers.fire(1000);
  await assert.rejects(p, /no reply/);
  sockets[0].deliver('not json');
  sockets[0].deliver({ type: 'frame' });
  assert.equal(errors.length, 2);
  assert.equal(messages.length, 0);
});

test('stop does not reconnect', () => {
  const { c, sockets, timers } = setup();
  sockets[0].open();
  c.stop();
  assert.equal(timers.timers.size, 0);
  assert.equal(sockets.length, 1);
});
