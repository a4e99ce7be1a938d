// Short trails behind labelled markers: a fixed ring of the last `length`
// frames per label, written straight into preallocated line-segment buffers so
// nothing is allocated per frame (the 3-D view must hold 60 fps).

export class TrailBuffer {
  constructor(trackCount, length = 30) {
    this.tracks = Math.max(0, trackCount | 0);
    this.length = Math.max(2, length | 0);
    this.points = new Float32Array(this.tracks * this.length * 3);
    // 1 where the label was seen in that frame: a segment is drawn only
    // between two consecutive frames that both saw it, so gaps stay gaps.
    this.valid = new Uint8Array(this.tracks * this.length);
    this.head = 0; // slot the next frame is written to
    this.filled = 0; // frames held, up to length
    this.segments = 0;
    this.trails = 0;
  }

  // Most segments writeSegments can produce: buffers of this size never overflow.
  get maxSegments() {
    return this.tracks * (this.length - 1);
  }

  clear() {
    this.valid.fill(0);
    this.head = 0;
    this.filled = 0;
  }

  // flat: [x, y, z, label] * count (the view's marker buffer). Labels outside
  // 0..tracks-1 (unlabelled -1, or names this buffer was not sized for) are ignored.
  pushFrame(flat, count) {
    const slot = this.head;
    const L = this.length;
    for (let t = 0; t < this.tracks; t++) this.valid[t * L + slot] = 0;
    for (let i = 0; i < count; i++) {
      const label = flat[i * 4 + 3];
      if (!(label >= 0 && label < this.tracks) || label !== Math.floor(label)) continue;
      const k = label * L + slot;
      this.points[k * 3] = flat[i * 4];
      this.points[k * 3 + 1] = flat[i * 4 + 1];
      this.points[k * 3 + 2] = flat[i * 4 + 2];
      this.valid[k] = 1;
    }
    this.head = (slot + 1) % L;
    if (this.filled < L) this.filled++;
  }

  // Slot of the age-th oldest frame held (0 = oldest).
  slotOf(age) {
    return (this.head - this.filled + age + this.length) % this.length;
  }

  // Writes segments oldest to newest into positions (6 floats per segment) and,
  // if given, colors: trackColors[3*t..] faded towards the old end. Returns
  // the segments written; `trails` then holds the labels with at least one
  // (fields, not a returned object, so a render allocates nothing).
  writeSegments(positions, colors = null, trackColors = null) {
    const L = this.length;
    let seg = 0;
    let trails = 0;
    const span = Math.max(1, this.filled - 1);
    for (let t = 0; t < this.tracks; t++) {
      const before = seg;
      for (let age = 0; age + 1 < this.filled; age++) {
        const a = t * L + this.slotOf(age);
        const b = t * L + this.slotOf(age + 1);
        if (!this.valid[a] || !this.valid[b]) continue;
        const o = seg * 6;
        positions[o] = this.points[a * 3];
        positions[o + 1] = this.points[a * 3 + 1];
        positions[o + 2] = this.points[a * 3 + 2];
        positions[o + 3] = this.points[b * 3];
        positions[o + 4] = this.points[b * 3 + 1];
        positions[o + 5] = this.points[b * 3 + 2];
        if (colors && trackColors) {
          const fa = 0.1 + 0.9 * (age / span);
          const fb = 0.1 + 0.9 * ((age + 1) / span);
          for (let c = 0; c < 3; c++) {
            colors[o + c] = trackColors[t * 3 + c] * fa;
            colors[o + 3 + c] = trackColors[t * 3 + c] * fb;
          }
        }
        seg++;
      }
      if (seg > before) trails++;
    }
    this.segments = seg;
    this.trails = trails;
    return seg;
  }
}
