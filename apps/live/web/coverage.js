// Colours the wand-wave coverage grid of one camera (status.coverage): each
// cell counts wand observations in that part of the image, row 0 at the top.
// A calibration is only as good as its worst-covered region, so colour shows
// each cell's count against its even share of the samples the server needs.

// Even share per cell of `needed` samples; at least 1 so any count shows.
export function cellTarget(needed, cellCount) {
  if (!(needed > 0) || !(cellCount > 0)) return 10;
  return Math.max(1, Math.ceil(needed / cellCount));
}

// 0 = empty; then red -> amber -> green as the count approaches the target.
export function cellLevel(count, target) {
  if (!(count > 0)) return 0;
  return Math.min(1, count / Math.max(1, target));
}

export function cellColor(count, target) {
  const level = cellLevel(count, target);
  if (level === 0) return 'rgba(255,255,255,0.04)';
  // Hue 0 (red) to 130 (green); a floor of 0.35 keeps a single sample visible.
  const hue = Math.round(130 * level);
  const alpha = (0.35 + 0.55 * level).toFixed(2);
  return `hsla(${hue}, 70%, 48%, ${alpha})`;
}

// Returns the grid as exactly grid*grid counts: short arrays pad with 0, so a
// partial message never shifts rows.
export function normaliseCells(cells, grid) {
  const n = grid * grid;
  const out = new Array(n).fill(0);
  if (Array.isArray(cells)) {
    for (let i = 0; i < Math.min(n, cells.length); i++) {
      const v = cells[i];
      out[i] = typeof v === 'number' && v > 0 ? v : 0;
    }
  }
  return out;
}

export function coveredFraction(cells) {
  if (!cells.length) return 0;
  return cells.filter((c) => c > 0).length / cells.length;
}

export const samplesEnough = (samples, needed) => needed > 0 && samples >= needed;

// Cell rectangles for a canvas of size w x h; row 0 at the top, as the image.
export function cellRects(grid, w, h) {
  const rects = [];
  const cw = w / grid;
  const ch = h / grid;
  for (let r = 0; r < grid; r++) {
    for (let c = 0; c < grid; c++) rects.push({ x: c * cw, y: r * ch, w: cw, h: ch, index: r * grid + c });
  }
  return rects;
}
