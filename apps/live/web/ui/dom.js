// Small DOM helpers: panels are rebuilt from messages, so building nodes must
// be short to write, and text updates skip unchanged values (no layout churn
// twice a second for every readout).

export function el(tag, props = {}, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(props)) {
    if (v === undefined || v === null || v === false) continue;
    if (k === 'class') node.className = v;
    else if (k === 'text') node.textContent = v;
    else if (k === 'dataset') Object.assign(node.dataset, v);
    else if (k === 'on') for (const [ev, fn] of Object.entries(v)) node.addEventListener(ev, fn);
    else if (k in node && typeof v !== 'string') node[k] = v;
    else node.setAttribute(k, v === true ? '' : v);
  }
  for (const c of children.flat()) {
    if (c === null || c === undefined || c === false) continue;
    node.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return node;
}

export const $ = (sel, root = document) => root.querySelector(sel);

export function setText(node, text) {
  const t = String(text);
  if (node && node.textContent !== t) node.textContent = t;
}

export function setClass(node, cls, on) {
  if (node) node.classList.toggle(cls, Boolean(on));
}

// Progress bar built as .progress > .bar + .text; fraction null = unknown.
export function setProgress(node, fraction, text) {
  if (!node) return;
  const bar = node.querySelector('.bar');
  const known = typeof fraction === 'number' && Number.isFinite(fraction);
  bar.style.width = known ? `${Math.round(Math.min(1, Math.max(0, fraction)) * 100)}%` : '100%';
  setClass(bar, 'indeterminate', !known);
  setText(node.querySelector('.text'), text);
}

export function progressBar(extraClass = '') {
  return el('div', { class: `progress ${extraClass}`.trim() }, el('div', { class: 'bar' }), el('span', { class: 'text' }));
}
