// The server's rule for take names (docs/live-protocol.md, `record`): a take
// name becomes a folder name, so it must be one plain path component. Checking
// here gives the person the reason before a round trip.

export const TAKE_NAME_RE = /^[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}$/;

// Returns null when the name is acceptable, otherwise a short reason.
export function takeNameProblem(name) {
  if (typeof name !== 'string' || name === '') return 'enter a take name';
  if (name.length > 64) return 'at most 64 characters';
  if (name.startsWith('.') || name.startsWith('-')) return 'must start with a letter, digit or _';
  if (!TAKE_NAME_RE.test(name)) return 'only letters, digits, _ . - allowed';
  return null;
}

export const isValidTakeName = (name) => takeNameProblem(name) === null;

// Suggests the next free name after `base` so Record is one click:
// walk_01 -> walk_02 (digit width kept), walk -> walk_001, and take_001 ...
// when there is no usable base.
export function nextTakeName(existing, base = '') {
  const used = new Set(existing);
  const m = /^(.*?)(\d+)$/.exec(base);
  const stems = [];
  if (m) stems.push([m[1], m[2].length, Number(m[2]) + 1]);
  else if (base) stems.push([`${base}_`, 3, 1]);
  stems.push(['take_', 3, 1]);
  for (const [stem, width, from] of stems) {
    for (let i = from; i < from + 10000; i++) {
      const name = stem + String(i).padStart(width, '0');
      if (!isValidTakeName(name)) break;
      if (!used.has(name)) return name;
    }
  }
  return `take_${Date.now()}`;
}
