// A reconstructed take played back in the 3-D view (GET .../playback.json).
// Frames are decoded once on load into one Float32Array (NaN = missing) so
// scrubbing and playing only copy numbers.

// The protocol says "3 numbers per marker, null for a marker missing". Two
// readings exist: a missing marker as [null,null,null] (the frame keeps 3*n
// entries) or as one null in place of its three numbers. Both are accepted;
// a frame that fits neither is treated as all-missing and counted.
function decodeFrame(frame, n, out, offset) {
  out.fill(NaN, offset, offset + 3 * n);
  if (!Array.isArray(frame)) return frame === null;
  if (frame.length === 3 * n) {
    for (let m = 0; m < n; m++) {
      const x = frame[3 * m];
      const y = frame[3 * m + 1];
      const z = frame[3 * m + 2];
      if (Number.isFinite(x) && Number.isFinite(y) && Number.isFinite(z)) {
        out[offset + 3 * m] = x;
        out[offset + 3 * m + 1] = y;
        out[offset + 3 * m + 2] = z;
      }
    }
    return true;
  }
  let i = 0;
  let m = 0;
  for (; m < n && i < frame.length; m++) {
    if (frame[i] === null) { i++; continue; }
    const x = frame[i];
    const y = frame[i + 1];
    const z = frame[i + 2];
    if (!(Number.isFinite(x) && Number.isFinite(y) && Number.isFinite(z))) break;
    out[offset + 3 * m] = x;
    out[offset + 3 * m + 1] = y;
    out[offset + 3 * m + 2] = z;
    i += 3;
  }
  if (m === n && i === frame.length) return true;
  out.fill(NaN, offset, offset + 3 * n);
  return false;
}

// Returns {take, rateHz, names, frameCount, positions, badFrames}; throws on a
// document that is not a playback at all.
export function loadPlayback(json) {
  if (json === null || typeof json !== 'object' || !Array.isArray(json.frames)) {
    throw new Error('playback has no frames');
  }
  const names = Array.isArray(json.marker_names) ? json.marker_names.map(String) : [];
  const rateHz = Number.isFinite(json.frame_rate_hz) && json.frame_rate_hz > 0 ? json.frame_rate_hz : 120;
  const n = names.length;
  const frameCount = json.frames.length;
  const positions = new Float32Array(frameCount * n * 3);
  let badFrames = 0;
  for (let f = 0; f < frameCount; f++) {
    if (!decodeFrame(json.frames[f], n, positions, f * n * 3)) badFrames++;
  }
  return { take: typeof json.take === 'string' ? json.take : '', rateHz, names, frameCount, positions, badFrames };
}

export const clampFrame = (pb, f) =>
  pb.frameCount === 0 ? 0 : Math.min(pb.frameCount - 1, Math.max(0, Math.floor(f)));

// Writes [x, y, z, label] per present marker of frame f into out (4*names
// floats); label is the index into pb.names. Returns the markers written.
export function fillMarkers(pb, f, out) {
  if (pb.frameCount === 0) return 0;
  const n = pb.names.length;
  const base = clampFrame(pb, f) * n * 3;
  let count = 0;
  for (let m = 0; m < n; m++) {
    const x = pb.positions[base + 3 * m];
    if (Number.isNaN(x)) continue;
    out[count * 4] = x;
    out[count * 4 + 1] = pb.positions[base + 3 * m + 1];
    out[count * 4 + 2] = pb.positions[base + 3 * m + 2];
    out[count * 4 + 3] = m;
    count++;
  }
  return count;
}

// Wall-clock playback at the take's rate; stops on the last frame.
export class PlaybackClock {
  constructor(frameCount, rateHz) {
    this.frameCount = frameCount;
    this.rateHz = rateHz;
    this.frame = 0;
    this.playing = false;
    this.startMs = 0;
    this.startFrame = 0;
  }

  play(nowMs) {
    if (this.frameCount === 0) return;
    if (this.frame >= this.frameCount - 1) this.frame = 0;
    this.playing = true;
    this.startMs = nowMs;
    this.startFrame = this.frame;
  }

  pause(nowMs) {
    if (this.playing) this.tick(nowMs);
    this.playing = false;
  }

  seek(frame, nowMs = 0) {
    const last = Math.max(0, this.frameCount - 1);
    this.frame = Math.min(last, Math.max(0, Math.floor(frame) || 0));
    this.startFrame = this.frame;
    this.startMs = nowMs;
  }

  // Advances to the frame due at nowMs and returns it.
  tick(nowMs) {
    if (!this.playing) return this.frame;
    const f = this.startFrame + Math.floor(((nowMs - this.startMs) * this.rateHz) / 1000);
    if (f >= this.frameCount - 1) {
      this.frame = Math.max(0, this.frameCount - 1);
      this.playing = false;
    } else {
      this.frame = Math.max(0, f);
    }
    return this.frame;
  }
}
