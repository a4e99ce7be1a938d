// Playback of a reconstructed take in the 3-D view: fetch, timeline, play /
// pause, and back to live. The clock lives in playback.js; this wires it up.

import { $, setText } from './dom.js';
import { loadPlayback, PlaybackClock } from '../playback.js';
import { playbackUrl } from '../protocol.js';
import { formatSeconds } from '../format.js';

export function createPlayer(ctx, view) {
  const bar = $('#player');
  const timeline = $('#timeline');
  const playBtn = $('#play-pause');
  const readout = $('#playback-frame');
  let pb = null;
  let clock = null;
  let loading = null;
  let dragging = false; // while the slider is held, it leads and the clock follows

  const st = () => ctx.state.playback;

  async function start(take) {
    loading = take;
    setText($('#playback-title'), `loading ${take}…`);
    bar.hidden = false;
    let loaded;
    try {
      const res = await fetch(playbackUrl(take, ctx.search));
      if (!res.ok) {
        const body = await res.json().catch(() => null); // the server explains as {"error": ...}
        throw new Error(body && body.error ? body.error : `HTTP ${res.status}`);
      }
      loaded = loadPlayback(await res.json());
    } catch (e) {
      if (loading === take) {
        loading = null;
        bar.hidden = pb === null;
        setText($('#playback-title'), pb ? pb.take : '');
      }
      ctx.error(`playback of ${take}: ${e.message}`);
      ctx.toast(`Cannot play ${take}: ${e.message}`);
      return;
    }
    if (loading !== take) return; // another take was asked for meanwhile
    loading = null;
    pb = loaded;
    pb.take = pb.take || take;
    if (pb.badFrames) ctx.error(`playback of ${take}: ${pb.badFrames} malformed frames shown empty`);
    clock = new PlaybackClock(pb.frameCount, pb.rateHz);
    timeline.max = String(Math.max(0, pb.frameCount - 1));
    timeline.value = '0';
    view.enterPlayback(pb);
    view.showPlaybackFrame(0);
    setText($('#playback-title'), `${take} · ${pb.names.length} markers · ${pb.rateHz} Hz`);
    Object.assign(st(), { take, frame: 0, frames: pb.frameCount, playing: false });
    document.body.classList.add('playback');
    clock.play(performance.now());
    sync();
  }

  function stop() {
    pb = null;
    clock = null;
    loading = null;
    bar.hidden = true;
    view.leavePlayback();
    Object.assign(st(), { take: null, frame: 0, frames: 0, playing: false });
    document.body.classList.remove('playback');
  }

  function sync() {
    if (!clock) return;
    const f = clock.frame;
    view.showPlaybackFrame(f);
    if (!dragging) timeline.value = String(f);
    setText(playBtn, clock.playing ? '❚❚' : '▶');
    setText(readout, `${f + 1} / ${pb.frameCount} · ${formatSeconds(f / pb.rateHz)}`);
    st().frame = f;
    st().playing = clock.playing;
  }

  playBtn.addEventListener('click', () => {
    if (!clock) return;
    if (clock.playing) clock.pause(performance.now());
    else clock.play(performance.now());
    sync();
  });
  timeline.addEventListener('input', () => {
    if (!clock) return;
    clock.seek(Number(timeline.value), performance.now());
    sync();
  });
  timeline.addEventListener('pointerdown', () => { dragging = true; });
  window.addEventListener('pointerup', () => { dragging = false; });
  $('#live').addEventListener('click', stop);

  // From the render loop.
  function tick(now) {
    if (!clock) return;
    if (clock.playing) clock.tick(now);
    sync();
  }

  return { start, stop, tick };
}
