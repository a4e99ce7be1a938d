// The one WebSocket to `mocap live`: reconnects with backoff, numbers every
// command and matches replies to them by id. The socket factory and timers
// are injected so this runs under node's test runner without a browser.

import { buildCommand, parseMessage } from './protocol.js';

// 0.5 s, 1 s, 2 s ... capped: a restarting server is back within seconds and
// a page left open over a long outage does not hammer it.
export function backoffMs(attempt, baseMs = 500, capMs = 8000) {
  return Math.min(capMs, baseMs * 2 ** Math.max(0, attempt));
}

export class Connection {
  // createSocket(url) -> WebSocket-like {send, close, readyState, on*};
  // onMessage(msg, command) gets each valid message (command: the name a
  // reply answers, if known); onError(text) each rejected one;
  // onState({state, attempt, retryInMs}) each connection change.
  constructor({ url, createSocket, onMessage, onError, onState, timers = globalThis, replyTimeoutMs = 15000 }) {
    this.url = url;
    this.createSocket = createSocket;
    this.onMessage = onMessage || (() => {});
    this.onError = onError || (() => {});
    this.onState = onState || (() => {});
    this.timers = timers;
    this.replyTimeoutMs = replyTimeoutMs;
    this.nextId = 1; // never reset, so ids stay unique across reconnects
    this.pending = new Map();
    this.attempt = 0;
    this.socket = null;
    this.retryTimer = null;
    this.stopped = true;
  }

  get connected() {
    return this.socket !== null && this.socket.readyState === 1;
  }

  start() {
    this.stopped = false;
    this.open();
  }

  stop() {
    this.stopped = true;
    if (this.retryTimer !== null) this.timers.clearTimeout(this.retryTimer);
    this.retryTimer = null;
    if (this.socket) this.socket.close();
  }

  open() {
    this.retryTimer = null;
    this.onState({ state: 'connecting', attempt: this.attempt, retryInMs: 0 });
    let ws;
    try {
      ws = this.createSocket(this.url);
    } catch (e) {
      this.onError(`cannot open ${this.url}: ${e.message}`);
      this.scheduleRetry();
      return;
    }
    this.socket = ws;
    ws.onopen = () => {
      this.attempt = 0;
      this.onState({ state: 'open', attempt: 0, retryInMs: 0 });
    };
    ws.onmessage = (ev) => this.receive(ev.data);
    ws.onclose = () => {
      if (this.socket !== ws) return;
      this.socket = null;
      this.failPending('connection closed');
      this.scheduleRetry();
    };
    ws.onerror = () => {}; // always followed by close, handled there
  }

  scheduleRetry() {
    if (this.stopped) {
      this.onState({ state: 'closed', attempt: this.attempt, retryInMs: 0 });
      return;
    }
    const delay = backoffMs(this.attempt++);
    this.onState({ state: 'closed', attempt: this.attempt, retryInMs: delay });
    this.retryTimer = this.timers.setTimeout(() => this.open(), delay);
  }

  receive(data) {
    const r = parseMessage(data);
    if (!r.ok) {
      this.onError(r.error, r.unknown);
      return;
    }
    let command = null;
    if (r.msg.type === 'reply' && r.msg.id !== null && this.pending.has(r.msg.id)) {
      const p = this.pending.get(r.msg.id);
      this.pending.delete(r.msg.id);
      this.timers.clearTimeout(p.timer);
      command = p.command;
      p.resolve(r.msg);
    }
    this.onMessage(r.msg, command);
  }

  // Resolves with the server's reply (ok or not); rejects when there is no
  // connection, the connection drops, or no reply comes in time.
  send(command, args = {}) {
    let msg;
    try {
      msg = buildCommand(this.nextId, command, args);
    } catch (e) {
      return Promise.reject(e);
    }
    if (!this.connected) return Promise.reject(new Error(`not connected (${command})`));
    const id = this.nextId++;
    return new Promise((resolve, reject) => {
      const timer = this.timers.setTimeout(() => {
        this.pending.delete(id);
        reject(new Error(`no reply to ${command} (id ${id}) within ${this.replyTimeoutMs} ms`));
      }, this.replyTimeoutMs);
      this.pending.set(id, { resolve, reject, timer, command });
      this.socket.send(JSON.stringify(msg));
    });
  }

  failPending(why) {
    for (const [id, p] of this.pending) {
      this.timers.clearTimeout(p.timer);
      p.reject(new Error(`${why} before the reply to ${p.command} (id ${id})`));
    }
    this.pending.clear();
  }
}
