// Top bar: connection, scene selector, mode, and the latency / frame-rate
// readouts the operator glances at; plus the warning banner under it.

import { $, el, setText, setClass } from './dom.js';
import { formatUs, formatNumber } from '../format.js';

export function createTopbar(ctx) {
  const conn = $('#conn');
  const select = $('#scene-select');
  const source = $('#source');
  const mode = $('#mode');
  const viewFps = $('#view-fps');
  const frameLatency = $('#frame-latency');
  const pipeLatency = $('#pipeline-latency');
  const banner = $('#warnings');
  let sceneShown = '';
  let changing = false;

  select.addEventListener('change', async () => {
    const scene = select.value;
    changing = true;
    const r = await ctx.command('scene', { scene });
    changing = false;
    if (r && r.ok) sceneShown = scene;
    else select.value = sceneShown; // the server did not switch: show what is running
  });

  function onHello(h) {
    select.replaceChildren(...h.scenes.map((s) => el('option', { value: s, text: s })));
    select.disabled = h.scenes.length === 0;
    sceneShown = h.scene;
    select.value = h.scene;
    setText(source, h.source ? `source: ${h.source}` : '');
  }

  function onConnection(c) {
    const text = c.state === 'open' ? 'Connected'
      : c.state === 'connecting' ? 'Connecting…'
        : `Disconnected · retry in ${(c.retryInMs / 1000).toFixed(1)} s`;
    setText(conn, text);
    conn.dataset.state = c.state;
    renderBanner();
  }

  function onStatus(s) {
    if (!changing && s.scene && s.scene !== select.value && [...select.options].some((o) => o.value === s.scene)) {
      select.value = s.scene;
      sceneShown = s.scene;
    }
    setText(mode, s.mode === 'recording' ? `● REC ${s.take ? s.take.name : ''}` : 'PREVIEW');
    setClass(mode, 'recording', s.mode === 'recording');
    const p = s.pipeline;
    setText(pipeLatency, `pipeline ${formatUs(p.latency_median_us)} / p99 ${formatUs(p.latency_p99_us)}`);
    renderBanner();
  }

  // The banner is where the operator is looking: station warnings in red, or
  // the lost connection (when the warnings shown would be stale anyway).
  function renderBanner() {
    const s = ctx.state;
    let lines = [];
    let kind = 'warning';
    if (!s.connected && s.hello) {
      lines = ['Not connected to the station, reconnecting…'];
      kind = 'offline';
    } else if (s.lastStatus) {
      lines = s.lastStatus.warnings;
    }
    banner.hidden = lines.length === 0;
    banner.dataset.kind = kind;
    const key = lines.join('\n');
    if (banner.dataset.key !== key) {
      banner.dataset.key = key;
      banner.replaceChildren(...lines.map((w) => el('div', { class: 'warning-line', text: w })));
    }
  }

  // Called from the render loop (fps) and on frames (latency).
  function onView(fps, latencyUs) {
    setText(viewFps, `view ${formatNumber(fps, 0)} fps`);
    setText(frameLatency, `frame ${formatUs(latencyUs)}`);
  }

  return { onHello, onConnection, onStatus, onView };
}
