// Scales status.pipeline.latency_histogram_us into canvas bars. The protocol
// gives bin edges and counts; with one more edge than counts each bin is
// [edge i, edge i+1); with as many edges as counts the last bin is open
// ("at least the last edge"), which is how an overflow bin is usually sent.

export function histogramBins(hist) {
  const edges = hist && Array.isArray(hist.edges) ? hist.edges : [];
  const counts = hist && Array.isArray(hist.counts) ? hist.counts : [];
  const n = Math.min(counts.length, edges.length);
  const bins = [];
  for (let i = 0; i < n; i++) {
    const c = counts[i];
    const hi = i + 1 < edges.length ? edges[i + 1] : Infinity;
    bins.push({ lo: edges[i], hi, count: typeof c === 'number' && c > 0 ? c : 0 });
  }
  return bins;
}

// Heights use sqrt so a rare slow tail (what you look for) is still visible
// next to the bulk; the max bin fills the height.
export function histogramBars(hist, width, height, { scale = 'sqrt' } = {}) {
  const bins = histogramBins(hist);
  if (!bins.length || !(width > 0) || !(height > 0)) return [];
  const f = scale === 'linear' ? (x) => x : Math.sqrt;
  const max = Math.max(...bins.map((b) => b.count));
  const w = width / bins.length;
  return bins.map((b, i) => {
    const h = max > 0 ? (f(b.count) / f(max)) * height : 0;
    return { x: i * w, y: height - h, w, h, ...b };
  });
}

// The bin that holds quantile q (0..1) of all counts, or null when empty.
export function quantileBin(hist, q) {
  const bins = histogramBins(hist);
  const total = bins.reduce((s, b) => s + b.count, 0);
  if (!total) return null;
  let acc = 0;
  for (const b of bins) {
    acc += b.count;
    if (acc >= q * total) return b;
  }
  return bins[bins.length - 1];
}
