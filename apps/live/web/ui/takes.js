// Recording and the take list: record/stop, what is being written, and per
// take reconstruct, play back and download.

import { $, el, setText, setClass, setProgress, progressBar } from './dom.js';
import { takeNameProblem, nextTakeName } from '../take_name.js';
import { formatBytes, formatSeconds, formatNumber } from '../format.js';
import { takeFileUrl } from '../protocol.js';

export function createTakes(ctx) {
  const nameInput = $('#take-name');
  const problem = $('#take-name-problem');
  const recordBtn = $('#record');
  const stopBtn = $('#stop');
  const info = $('#recording-info');
  const list = $('#take-list');
  let recording = false;
  const rows = new Map(); // take name -> {key, node}: rows are kept while unchanged
  let lastJob = null;

  const validate = () => {
    const why = takeNameProblem(nameInput.value);
    setText(problem, nameInput.value === '' ? '' : why || '');
    setClass(nameInput, 'invalid', why !== null && nameInput.value !== '');
    recordBtn.disabled = recording || why !== null;
    return why;
  };
  nameInput.addEventListener('input', validate);
  nameInput.addEventListener('keydown', (e) => { if (e.key === 'Enter') record(); });

  async function record() {
    const why = validate();
    if (why) {
      ctx.toast(`take name: ${why}`);
      return;
    }
    recordBtn.disabled = true;
    const r = await ctx.command('record', { take: nameInput.value });
    if (!r || !r.ok) validate();
  }
  recordBtn.addEventListener('click', record);

  stopBtn.addEventListener('click', async () => {
    const r = await ctx.command('stop');
    if (r && r.ok) ctx.command('takes');
  });

  function onStatus(s) {
    recording = s.mode === 'recording';
    stopBtn.disabled = !recording;
    validate();
    info.hidden = !recording;
    setClass($('#takes-panel'), 'recording', recording);
    if (s.take) {
      setText($('#rec-elapsed'), formatSeconds(s.take.elapsed_s));
      setText($('#rec-sets'), formatNumber(s.take.sets));
      setText($('#rec-drops'), formatNumber(s.take.drops));
      setClass($('#rec-drops'), 'bad', s.take.drops > 0);
      setText($('#rec-bytes'), formatBytes(s.take.bytes));
    }
    setText($('#disk-free'), `disk free ${formatBytes(s.disk_free_bytes)}`);

    // A reconstruction that just ended changes the take's files: ask again.
    const job = s.job && s.job.kind === 'reconstruct' ? s.job : null;
    if (lastJob && lastJob.state === 'running' && (!job || job.state !== 'running')) ctx.command('takes');
    lastJob = job;
    for (const row of list.querySelectorAll('.take-row')) updateRow(row, job);
  }

  function updateRow(row, job) {
    const mine = job && job.take === row.dataset.take;
    const prog = row.querySelector('.progress');
    prog.hidden = !mine;
    if (mine) {
      prog.dataset.state = job.state;
      const text = job.state === 'failed' ? `failed: ${job.message}` : job.progress || job.state;
      setProgress(prog, job.state === 'running' ? job.fraction : 1, text);
    }
    row.querySelector('.reconstruct').disabled = Boolean(job && job.state === 'running') || recording;
  }

  function onTakes(takes) {
    // An empty or already used name (the take just recorded) moves on to the
    // next free one.
    const names = takes.map((t) => t.name);
    if (nameInput.value === '' || names.includes(nameInput.value)) nameInput.value = nextTakeName(names, nameInput.value);
    validate();
    // Rows are rebuilt only when their take changed, so a button the operator
    // (or a test) is about to click is not swapped out by the next message.
    const wanted = takes.map((t) => {
      const key = JSON.stringify(t);
      let row = rows.get(t.name);
      if (!row || row.key !== key) {
        row = { key, node: makeRow(t) };
        rows.set(t.name, row);
      }
      return row.node;
    });
    for (const name of [...rows.keys()]) if (!names.includes(name)) rows.delete(name);
    const current = [...list.children];
    if (current.length !== wanted.length || current.some((n, i) => n !== wanted[i])) list.replaceChildren(...wanted);
    if (!takes.length) list.replaceChildren(el('div', { class: 'empty', text: 'No takes yet.' }));
    for (const row of wanted) updateRow(row, lastJob);
  }

  function makeRow(t) {
    const reconstruct = el('button', { class: 'reconstruct small', text: t.reconstructed ? 'Reconstruct again' : 'Reconstruct' });
    reconstruct.addEventListener('click', () => ctx.command('reconstruct', { take: t.name }));
    const play = t.reconstructed && el('button', { class: 'play small primary', text: '▶ Play' });
    if (play) play.addEventListener('click', () => ctx.startPlayback(t.name));
    const files = t.files.map((f) => el('a', { class: 'file', href: takeFileUrl(t.name, f, ctx.search), download: f, text: f }));
    return el('div', { class: 'take-row', dataset: { take: t.name } },
      el('div', { class: 'take-head' },
        el('span', { class: 'take-name', text: t.name }),
        el('span', { class: 'take-meta', text: `${formatNumber(t.sets)} sets · ${formatNumber(t.seconds, 1)} s` }),
        t.reconstructed && el('span', { class: 'badge ok', text: 'reconstructed' })),
      el('div', { class: 'take-actions' }, reconstruct, play, files),
      progressBar());
  }

  return { onStatus, onTakes };
}
