// Failing replies and page errors as toasts: visible without hunting in the
// console, gone by themselves, never more than a handful at once.

const MAX_TOASTS = 5;
const TOAST_MS = 6000;
const REPEAT_MS = 5000; // the same text again within this is not shown twice

export function createToaster(container) {
  const lastShown = new Map();
  return function toast(text, kind = 'error') {
    const now = Date.now();
    if (now - (lastShown.get(text) ?? -Infinity) < REPEAT_MS) return;
    lastShown.set(text, now);
    if (lastShown.size > 100) lastShown.clear();
    const node = document.createElement('div');
    node.className = `toast ${kind}`;
    node.setAttribute('role', kind === 'error' ? 'alert' : 'status');
    node.textContent = text;
    node.addEventListener('click', () => node.remove());
    container.append(node);
    while (container.children.length > MAX_TOASTS) container.firstElementChild.remove();
    setTimeout(() => node.remove(), TOAST_MS);
  };
}
