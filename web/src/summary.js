// Summary: take facts, intervals per marker and kind, solve residuals before/after, settings.
import { reasonColor } from './colors.js';
import { el } from './timeline.js';

function table(parent, rows, head) {
  const t = el('table', 'kr-table', parent);
  if (head) {
    const tr = el('tr', null, el('thead', null, t));
    for (const h of head) {
      const th = el('th', null, tr);
      if (h instanceof Node) th.appendChild(h);
      else th.textContent = h;
    }
  }
  const body = el('tbody', null, t);
  for (const row of rows) {
    const tr = el('tr', null, body);
    row.forEach((cell, i) => {
      const td = el(i === 0 && !head ? 'th' : 'td', null, tr);
      if (cell instanceof Node) td.appendChild(cell);
      else td.textContent = cell;
    });
  }
  return t;
}

function show(v) {
  if (v === null || v === undefined) return '';
  if (typeof v === 'number') return Number.isInteger(v) ? String(v) : String(Math.round(v * 1e4) / 1e4);
  if (typeof v === 'object') return JSON.stringify(v);
  return String(v);
}

function swatch(color, text) {
  const s = document.createElement('span');
  s.className = 'kr-swatch';
  s.style.background = color;
  const wrap = document.createElement('span');
  wrap.append(s, document.createTextNode(text));
  return wrap;
}

export function renderSummary(root, report, onPickMarker) {
  const { meta, nf, nm } = report;
  const take = meta.take, rep = meta.report || {};
  root.innerHTML = '';
  const grid = el('div', 'kr-summary-grid', root);

  const facts = el('div', 'kr-card', grid);
  el('h3', null, facts).textContent = 'Take';
  const missing = report.markers.reduce((n, mk) => n + mk.missing, 0);
  const withGaps = report.markers.filter((mk) => mk.missing > 0).length;
  const rows = [
    ['file', take.name || rep.input || ''],
    ['repaired file', meta.repaired_name || rep.output || (meta.repaired ? '(given)' : 'none')],
    ['frames', `${nf} (first ${take.first_frame})`],
    ['rate', `${show(take.rate)} Hz`],
    ['duration', take.rate > 0 ? `${(nf / take.rate).toFixed(2)} s` : ''],
    ['markers', `${nm} (${withGaps} with gaps)`],
    ['missing samples', `${missing} of ${nf * nm} (${((100 * missing) / Math.max(1, nf * nm)).toFixed(2)} %)`],
    ['file units', take.units],
    ['intervals', `${report.intervals.filter((iv) => !iv.left).length} (${meta.intervals_source})${report.intervals.some((iv) => iv.left) ? `, ${report.intervals.filter((iv) => iv.left).length} left as they were` : ''}`],
    ['skeleton', meta.skeleton ? `${meta.skeleton.names.length} joints, ${meta.skeleton.frames} frames` : 'none'],
    ['page data', `${(report.bytes / 1048576).toFixed(2)} MiB`],
  ];
  table(facts, rows.filter((r) => r[1] !== ''));

  // Residuals before and after.
  const s = rep.summary || {};
  const res = el('div', 'kr-card', grid);
  el('h3', null, res).textContent = 'Solve residuals';
  if (typeof s.input_solve_rms_mm === 'number' || typeof s.output_solve_rms_mm === 'number') {
    const max = Math.max(s.input_solve_rms_mm || 0, s.output_solve_rms_mm || 0, 1e-9);
    for (const [name, v, color] of [['before repair', s.input_solve_rms_mm, '#ff7a59'], ['after repair', s.output_solve_rms_mm, '#36c275']]) {
      if (typeof v !== 'number') continue;
      const row = el('div', 'kr-bar-row', res);
      el('span', 'kr-bar-name', row).textContent = name;
      const bar = el('span', 'kr-bar', row);
      bar.style.width = `${(70 * v) / max}%`;
      bar.style.background = color;
      el('span', 'kr-bar-value', row).textContent = `${v.toFixed(2)} mm RMS`;
    }
  } else {
    el('p', 'kr-muted', res).textContent = 'No solve residuals in this report.';
  }
  const shownApart = ['input_solve_rms_mm', 'output_solve_rms_mm', 'invented_markers', 'subject_fit'];
  const others = Object.entries(s).filter(([k]) => !shownApart.includes(k));
  if (others.length) {
    el('h3', null, res).textContent = 'Repair summary';
    table(res, others.map(([k, v]) => [k, show(v)]));
  }

  // Invented data: filled samples with no observation of the marker within 1 s, or in frames with
  // under 3 markers seen (docs/repair.md). Said apart, worst first, so that nobody takes them for data.
  if (Array.isArray(s.invented_markers)) {
    const inv = el('div', 'kr-card', grid);
    el('h3', null, inv).textContent = 'Invented data';
    if (s.invented_markers.length) {
      el('p', null, inv).textContent =
        `${s.invented_samples} repaired samples of ${s.invented_markers.length} markers were made with no observation near them ` +
        '(the marker unseen within 1 s, or under 3 markers in view): guesses, not measurements.';
      const worst = [...s.invented_markers].sort((a, b) => b.frames - a.frames);
      table(inv, worst.map((im) => [im.marker, `${im.frames} frames`, `${(100 * im.fraction).toFixed(1)} % of the take`]),
        ['marker', 'invented', 'share']);
    } else {
      el('p', 'kr-muted', inv).textContent = 'None: every repaired sample had an observation of its marker near it.';
    }
  }
  if (s.subject_fit && s.subject_fit.fits === false) {
    const fit = el('div', 'kr-card', grid);
    el('h3', null, fit).textContent = 'Subject does not fit';
    el('p', null, fit).textContent =
      `The solve leaves a quarter of the markers ${show(s.subject_fit.marker_distance_q25_mm)} mm or more from it (median frame), beyond the ${show(s.subject_fit.bound_mm)} mm ` +
      'allowed: the repair was forced with a subject that does not fit this take.';
  }

  // Intervals per marker and kind.
  const kinds = el('div', 'kr-card kr-wide', grid);
  el('h3', null, kinds).textContent = 'Intervals per marker and kind';
  // The repaired ones (not those left as they were).
  const repaired = report.intervals.filter((iv) => !iv.left);
  const reasons = report.reasons.filter((r) => repaired.some((iv) => iv.reason === r));
  const per = report.markers.filter((mk) => mk.intervals.some((iv) => !iv.left));
  if (per.length) {
    const rowsK = per.map((mk) => {
      const label = document.createElement('a');
      label.href = '#';
      label.textContent = mk.label;
      label.addEventListener('click', (e) => { e.preventDefault(); onPickMarker(mk.index); });
      return [label, ...reasons.map((r) => {
        const ivs = mk.intervals.filter((iv) => iv.reason === r && !iv.left);
        return ivs.length ? `${ivs.length} (${ivs.reduce((n, iv) => n + iv.last - iv.first + 1, 0)} fr)` : '';
      })];
    });
    const totals = ['all', ...reasons.map((r) => {
      const ivs = repaired.filter((iv) => iv.reason === r);
      return `${ivs.length} (${ivs.reduce((n, iv) => n + iv.last - iv.first + 1, 0)} fr)`;
    })];
    table(kinds, [...rowsK, totals], ['marker', ...reasons.map((r) => swatch(reasonColor(report.reasons, report.reasons.indexOf(r)), r))]);
  } else {
    el('p', 'kr-muted', kinds).textContent = 'No intervals.';
  }

  // Settings: the repair's and the report's own.
  const settings = { ...(rep.settings || {}), ...(meta.settings || {}) };
  const set = el('div', 'kr-card', grid);
  el('h3', null, set).textContent = 'Settings';
  const entries = Object.entries(settings);
  if (entries.length) table(set, entries.map(([k, v]) => [k, show(v)]));
  else el('p', 'kr-muted', set).textContent = 'No settings recorded.';
  const extra = Object.entries(rep).filter(([k]) => !['format', 'version', 'summary', 'settings', 'input', 'output', 'frames', 'markers', 'rate', 'first_frame'].includes(k));
  if (extra.length) {
    el('h3', null, set).textContent = 'Repair report';
    table(set, extra.map(([k, v]) => [k, show(v)]));
  }
  if (meta.warnings && meta.warnings.length) {
    const warn = el('div', 'kr-card kr-wide', grid);
    el('h3', null, warn).textContent = 'Warnings';
    const ul = el('ul', null, warn);
    for (const w of meta.warnings) el('li', null, ul).textContent = w;
  }
}
