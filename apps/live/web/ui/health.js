// Health: pipeline latency histogram, per-camera drops and sync, the frame
// synchroniser's counts, what each connected client lost, and the OSC /
// ZeroMQ streams' counts.

import { $, el, setText } from './dom.js';
import { histogramBars } from '../histogram.js';
import { formatUs, formatNumber } from '../format.js';

function drawHistogram(canvas, pipeline) {
  // Match the canvas to its displayed size so bars and text stay sharp.
  const dpr = window.devicePixelRatio || 1;
  const want = Math.round((canvas.clientWidth || 340) * dpr);
  if (canvas.width !== want) {
    canvas.width = want;
    canvas.height = Math.round((canvas.clientHeight || 90) * dpr);
  }
  const g = canvas.getContext('2d');
  g.setTransform(dpr, 0, 0, dpr, 0, 0); // draw in CSS pixels
  const W = canvas.width / dpr;
  const H = canvas.height / dpr;
  const axis = 14; // px below the bars for edge labels
  g.clearRect(0, 0, W, H);
  const hist = pipeline.latency_histogram_us;
  const bars = histogramBars(hist, W, H - axis);
  if (!bars.length) {
    g.fillStyle = '#6b7380';
    g.font = '11px system-ui, sans-serif';
    g.fillText('no latency data yet', 8, H / 2);
    return 0;
  }
  const p99 = pipeline.latency_p99_us;
  for (const b of bars) {
    // Bins at or past the p99 are the tail worth looking at: amber.
    g.fillStyle = typeof p99 === 'number' && b.lo >= p99 ? '#e0a030' : '#3d8fd6';
    g.fillRect(b.x + 0.5, b.y, Math.max(1, b.w - 1), b.h);
  }
  g.fillStyle = '#8a93a0';
  g.font = '10px system-ui, sans-serif';
  const first = bars[0];
  const last = bars[bars.length - 1];
  g.textAlign = 'left';
  g.fillText(formatUs(first.lo), 0, H - 2);
  g.textAlign = 'right';
  g.fillText(Number.isFinite(last.hi) ? formatUs(last.hi) : `≥${formatUs(last.lo)}`, W, H - 2);
  g.textAlign = 'left';
  return bars.length;
}

const cell = (text, cls) => el('td', { class: cls, text });

export function createHealth(ctx) {
  const canvas = $('#latency-histogram');

  function onStatus(s) {
    const p = s.pipeline;
    canvas.dataset.bars = String(drawHistogram(canvas, p));
    setText($('#latency-summary'),
      `median ${formatUs(p.latency_median_us)} · p99 ${formatUs(p.latency_p99_us)} · ${formatNumber(p.sets)} sets`);

    $('#camera-health tbody').replaceChildren(...s.cameras.map((c) => el('tr', { dataset: { camera: c.id } },
      cell(c.id), cell(formatNumber(c.fps, 1)), cell(formatNumber(c.frames)),
      cell(formatNumber(c.drops), c.drops > 0 ? 'bad' : ''),
      cell(c.sync || '?', `sync-${c.sync || 'unknown'}`), cell(formatUs(c.latency_us)))));

    const y = s.sync;
    const counts = [['complete', 'complete sets'], ['partial', 'partial sets'], ['discarded', 'discarded sets'],
      ['late_frames', 'late frames'], ['clock_jumps', 'clock jumps']].filter(([k]) => k !== 'discarded' || k in y);
    $('#sync-counts').replaceChildren(...counts.map(([k, label]) => el('div', { class: 'count', dataset: { key: k } },
      el('span', { class: 'value', text: formatNumber(y[k]) }), el('span', { class: 'label', text: label }))));

    const clients = $('#client-health tbody');
    clients.replaceChildren(...s.clients.map((c) => el('tr', {},
      cell(String(c.id ?? '?')), cell(formatNumber(c.sent)), cell(formatNumber(c.dropped), c.dropped > 0 ? 'bad' : ''))));
    const streams = $('#stream-health');
    streams.hidden = s.streams.length === 0;
    streams.querySelector('tbody').replaceChildren(...s.streams.map((x) => el('tr', { dataset: { stream: x.name } },
      cell(x.name), cell(formatNumber(x.sent)), cell(formatNumber(x.dropped), x.dropped > 0 ? 'bad' : ''),
      cell(formatNumber(x.errors), x.errors > 0 ? 'bad' : ''))));
    const feed = s.console;
    setText($('#console-feed'), feed ? `console feed: ${formatNumber(feed.frames_sent)} frames sent, ` +
      `${formatNumber(feed.sets_dropped)} of ${formatNumber(feed.sets_seen)} sets dropped` : '');
    setText($('#page-drops'), `this page rejected ${ctx.state.framesDropped} marker entries, ` +
      `${ctx.state.bodiesDropped} rigid body entries, ${ctx.state.errors.length} errors`);
  }

  return { onStatus };
}
