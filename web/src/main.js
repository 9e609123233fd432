// The kinrepair report page: reads the data the C++ side embedded (#kr-meta, #kr-data) and builds
// the player, the interval list, the timeline, the plots and the summary. No network access.
import css from './style.css';
import { decodeReport } from './data.js';
import { COLORS, reasonColor } from './colors.js';
import { Player } from './player.js';
import { Timeline, el } from './timeline.js';
import { Plots } from './plots.js';
import { renderSummary } from './summary.js';
import { Review } from './review.js';

function start() {
  const style = document.createElement('style');
  style.textContent = css;
  document.head.appendChild(style);
  const app = document.getElementById('kr-app');
  const meta = JSON.parse(document.getElementById('kr-meta').textContent);
  const t0 = performance.now();
  const report = decodeReport(meta, document.getElementById('kr-data').textContent.trim());
  const decodeMs = performance.now() - t0;
  const { nf, nm } = report;
  const rate = meta.take.rate > 0 ? meta.take.rate : 100;
  const firstFrame = meta.take.first_frame || 0;

  app.innerHTML = '';
  const header = el('header', 'kr-header', app);
  el('h1', null, header).textContent = meta.title;
  el('div', 'kr-subtitle', header).textContent = [meta.take.name, meta.repaired_name && `repaired: ${meta.repaired_name}`,
    `${nf} frames at ${meta.take.rate} Hz`, `${nm} markers`, `${report.intervals.length} intervals`].filter(Boolean).join(' · ');

  const top = el('div', 'kr-top', app);
  const playerBox = el('section', 'kr-player', top);
  const view = el('div', 'kr-view', playerBox);
  const tooltip = el('div', 'kr-tooltip', view);
  const tag = el('div', 'kr-tag', view);
  const controls = el('div', 'kr-controls', playerBox);
  const button = (text, title, id) => {
    const b = el('button', null, controls);
    b.textContent = text;
    b.title = title;
    if (id) b.id = id;
    return b;
  };
  const prevBtn = button('‹ interval', 'Previous interval', 'kr-prev');
  const playBtn = button('Play', 'Play / pause (space)', 'kr-play');
  playBtn.classList.add('kr-play');
  const nextBtn = button('interval ›', 'Next interval', 'kr-next');
  const slider = el('input', 'kr-slider', controls);
  slider.id = 'kr-slider';
  slider.type = 'range';
  slider.min = '0';
  slider.max = String(nf - 1);
  slider.value = '0';
  const frameLabel = el('span', 'kr-frame-label', controls);
  frameLabel.id = 'kr-frame-label';
  const speed = el('select', null, controls);
  speed.id = 'kr-speed';
  speed.title = 'Playback speed';
  for (const s of [0.1, 0.25, 0.5, 1, 2, 4]) {
    const o = el('option', null, speed);
    o.value = String(s);
    o.textContent = `${s}×`;
    if (s === 1) o.selected = true;
  }
  const options = el('div', 'kr-options', playerBox);
  const mode = el('select', null, options);
  mode.id = 'kr-mode';
  mode.title = 'Which samples the player shows';
  for (const [v, t] of [['both', 'repaired + original (red ghosts)'], ['repaired', 'repaired'], ['original', 'original']]) {
    if (v !== 'original' && !meta.repaired) continue;
    const o = el('option', null, mode);
    o.value = v;
    o.textContent = t;
  }
  const check = (text, on) => {
    const label = el('label', null, options);
    const c = el('input', null, label);
    c.type = 'checkbox';
    c.checked = on;
    label.append(` ${text}`);
    return c;
  };
  const skelBox = meta.skeleton ? check('skeleton', true) : null;
  const followBox = check('follow', false);
  followBox.title = 'Keep the camera on the markers as they move';
  const legend = el('div', 'kr-legend', options);
  const legendItem = (color, text) => {
    const s = el('span', 'kr-legend-item', legend);
    el('span', 'kr-swatch', s).style.background = color;
    s.append(text);
  };
  legendItem(COLORS.valid, 'valid');
  legendItem(COLORS.missing, 'missing');
  legendItem(COLORS.bad, 'detected bad');
  report.reasons.forEach((r, i) => {
    if (report.markers.some((mk) => mk.state.includes(3 + i)))
      legendItem(reasonColor(report.reasons, i), `filled: ${r}`);
  });

  // Side: interval list and the selected marker.
  const side = el('section', 'kr-side', top);
  el('h2', null, side).textContent = `Intervals (${report.intervals.length})`;
  const filters = el('div', 'kr-filter', side);
  const ivFilter = el('label', null, filters);
  const onlySel = el('input', null, ivFilter);
  onlySel.type = 'checkbox';
  ivFilter.append(' only the selected marker');
  // Review: only intervals below a confidence; accept / reject each; save the decisions.
  const confFilter = el('label', null, filters);
  const lowOnly = el('input', null, confFilter);
  lowOnly.type = 'checkbox';
  lowOnly.id = 'kr-low-only';
  confFilter.append(' confidence below ');
  const confMax = el('input', 'kr-conf-input', confFilter);
  confMax.id = 'kr-conf-max';
  confMax.type = 'number';
  confMax.min = '0';
  confMax.max = '1';
  confMax.step = '0.05';
  confMax.value = '0.5';
  const review = new Review(report);
  const reviewBar = el('div', 'kr-review-bar', side);
  const saveBtn = el('button', 'kr-small', reviewBar);
  saveBtn.id = 'kr-save-decisions';
  saveBtn.textContent = 'Save decisions';
  saveBtn.title = 'Download the accept / reject decisions as JSON, for kinrepair repair --decisions FILE';
  const clearBtn = el('button', 'kr-small', reviewBar);
  clearBtn.textContent = 'Clear';
  clearBtn.title = 'Forget every decision made on this page';
  const reviewCount = el('span', 'kr-muted', reviewBar);
  reviewCount.id = 'kr-decision-count';
  const ivList = el('div', 'kr-intervals', side);
  const info = el('div', 'kr-marker-info', side);

  const tlSection = el('section', 'kr-section', app);
  el('h2', null, tlSection).textContent = 'Timeline';
  const tlRoot = el('div', 'kr-timeline', tlSection);
  const plotSection = el('section', 'kr-section', app);
  const plotHead = el('h2', null, plotSection);
  plotHead.append('Trajectory of ');
  const markerSelect = el('select', null, plotHead);
  markerSelect.id = 'kr-marker-select';
  report.markers.forEach((mk) => {
    const o = el('option', null, markerSelect);
    o.value = String(mk.index);
    o.textContent = mk.label;
  });
  const wholeBtn = el('button', 'kr-small', plotHead);
  wholeBtn.textContent = 'whole take';
  el('span', 'kr-muted kr-hint', plotHead).textContent = 'wheel: zoom · click: go to frame';
  const plotRoot = el('div', 'kr-plots', plotSection);
  const sumSection = el('section', 'kr-section', app);
  el('h2', null, sumSection).textContent = 'Summary';
  const sumRoot = el('div', null, sumSection);

  // State shared by the views.
  let frame = 0, playing = false, selected = -1, currentInterval = -1, framesPlayed = 0;
  let player = null;
  try {
    player = new Player(view, report, (h) => {
      if (!h) { tooltip.style.display = 'none'; return; }
      const mk = report.markers[h.marker];
      tooltip.style.display = 'block';
      tooltip.style.left = `${h.x + 12}px`;
      tooltip.style.top = `${h.y + 12}px`;
      tooltip.textContent = `${mk.label} · ${stateName(mk.state[frame])}`;
    });
  } catch (e) {
    el('div', 'kr-noview', view).textContent = `3D view unavailable (${e.message}); timeline and plots still work.`;
  }
  const timeline = new Timeline(tlRoot, report, (m, f) => { select(m); if (f !== null) { setFrame(f); pickIntervalAt(m, f); } });
  const plots = new Plots(plotRoot, report, (f) => setFrame(f));

  function stateName(s) {
    if (s === 0) return 'valid';
    if (s === 1) return 'missing';
    if (s === 2) return 'detected bad';
    return `filled (${report.reasons[s - 3]})`;
  }

  function updateTag() {
    if (!player || selected < 0) { tag.style.display = 'none'; return; }
    const p = player.shownPosition(report.markers[selected], frame);
    const s = p && player.project(p);
    if (!s) { tag.style.display = 'none'; return; }
    tag.style.display = 'block';
    tag.style.left = `${s.x + 10}px`;
    tag.style.top = `${s.y - 22}px`;
    tag.textContent = report.markers[selected].label;
  }
  if (player) { player.afterRender = updateTag; followBox.checked = player.follow; }

  function setFrame(f) {
    frame = Math.max(0, Math.min(nf - 1, Math.round(f)));
    slider.value = String(frame);
    frameLabel.textContent = `frame ${frame + firstFrame} · ${(frame / rate).toFixed(2)} s`;
    if (player) player.setFrame(frame);
    timeline.setFrame(frame);
    plots.setFrame(frame);
    updateInfo();
  }

  function updateInfo() {
    if (selected < 0) { info.textContent = 'Click a marker in the timeline or an interval.'; return; }
    const mk = report.markers[selected];
    const p = mk.repaired && !Number.isNaN(mk.repaired[3 * frame]) ? mk.repaired : mk.original;
    const pos = Number.isNaN(p[3 * frame]) ? 'no sample' : `${[0, 1, 2].map((a) => (p[3 * frame + a] * 1000).toFixed(1)).join(', ')} mm`;
    info.innerHTML = '';
    el('b', null, info).textContent = mk.label;
    info.append(` · ${stateName(mk.state[frame])} · ${pos} · ${mk.missing} missing frames · ${mk.intervals.length} intervals`);
  }

  function select(m) {
    selected = m;
    timeline.select(m);
    markerSelect.value = String(m);
    plots.setMarker(m);
    if (player) { player.selected = m; player.setFrame(frame); }
    if (onlySel.checked) renderIntervals();
    updateInfo();
  }

  function jump(i) {
    const iv = report.intervals[i];
    if (!iv) return;
    currentInterval = i;
    select(iv.marker);
    plots.showInterval(iv);
    setFrame(iv.first);
    if (player) player.focus(iv.marker);
    ivList.querySelectorAll('.kr-interval').forEach((r) => r.classList.toggle('kr-selected', Number(r.dataset.index) === i));
  }

  function pickIntervalAt(m, f) {
    const iv = report.markers[m].intervals.find((x) => f >= x.first && f <= x.last);
    if (iv) { currentInterval = iv.index; plots.showInterval(iv); }
  }

  function updateReviewCount() {
    const c = review.counts();
    reviewCount.textContent = c.accept + c.reject ? `${c.accept} accepted, ${c.reject} rejected` : 'no decisions';
    saveBtn.disabled = !review.canSave;
  }

  // A relabelled interval the repair leaves as it was because a relabelled interval of one of its
  // partners (the other labels of the swap) over the same frames is rejected: that sample goes back to
  // the other label only with this one.
  function rejectedPartner(iv) {
    if (!Array.isArray(iv.partners) || !iv.partners.length || review.get(iv) === 'reject') return null;
    for (const p of iv.partners) {
      const m = report.markers.findIndex((mk) => mk.label === p);
      if (m < 0) continue;
      const other = report.markers[m].intervals.find((x) => x.first <= iv.last && x.last >= iv.first &&
        Array.isArray(x.partners) && x.partners.includes(iv.label) && review.get(x) === 'reject');
      if (other) return other;
    }
    return null;
  }

  // One row's look from its decision (rows are updated in place: no re-render per click).
  function styleRow(tr, iv) {
    const d = review.get(iv);
    const partner = rejectedPartner(iv);
    tr.classList.toggle('kr-partner-rejected', !!partner);
    tr.title = partner ? `Left as it was in the input with ${partner.label} ${partner.first + firstFrame}–${partner.last + firstFrame}, the other half of the swap, which is rejected` : '';
    tr.classList.toggle('kr-rejected', d === 'reject');
    tr.classList.toggle('kr-accepted', d === 'accept');
    tr.dataset.decision = d || '';
    for (const b of tr.querySelectorAll('button[data-action]')) b.classList.toggle('kr-on', b.dataset.action === d);
  }

  function renderIntervals() {
    ivList.innerHTML = '';
    let list = onlySel.checked && selected >= 0 ? report.markers[selected].intervals : report.intervals;
    const below = Number(confMax.value);
    if (lowOnly.checked && Number.isFinite(below)) list = list.filter((iv) => review.confidence(iv) < below);
    const limit = 3000;
    const t = el('table', 'kr-table kr-interval-table', ivList);
    const head = el('tr', null, el('thead', null, t));
    for (const h of ['marker', 'frames', 'length', 'conf.', 'decision', 'reason', 'fill', 'evidence']) el('th', null, head).textContent = h;
    const body = el('tbody', null, t);
    for (const iv of list.slice(0, limit)) {
      const tr = el('tr', 'kr-interval', body);
      tr.dataset.index = String(iv.index);
      tr.dataset.first = String(iv.first);
      tr.dataset.marker = iv.label;
      tr.classList.toggle('kr-selected', iv.index === currentInterval);
      if (iv.left) tr.classList.add('kr-left');
      el('td', null, tr).textContent = iv.label;
      el('td', null, tr).textContent = `${iv.first + firstFrame}–${iv.last + firstFrame}`;
      el('td', null, tr).textContent = String(iv.last - iv.first + 1);
      const conf = el('td', 'kr-conf', tr);
      conf.textContent = typeof iv.confidence === 'number' ? iv.confidence.toFixed(2) : '–';
      const dec = el('td', 'kr-decision', tr);
      if (review.enabled) {
        for (const [action, text, title] of [['accept', 'Accept', 'Keep this interval (even below --min-confidence)'],
          ['reject', 'Reject', 'Leave this interval as it was in the input']]) {
          const b = el('button', `kr-small kr-${action}`, dec);
          b.textContent = text;
          b.title = title;
          b.dataset.action = action;
        }
      }
      const reason = el('td', null, tr);
      el('span', 'kr-swatch', reason).style.background = reasonColor(report.reasons, iv.reasonIndex);
      reason.append(iv.reason);
      const fill = el('td', null, tr);
      fill.textContent = iv.left ? `left (${iv.left})` : iv.fill;
      if (iv.left) fill.title = `Left as it was in the input (${iv.left}); the repair's fill would be ${iv.fill}`;
      const ev = el('td', 'kr-evidence', tr);
      ev.textContent = Array.isArray(iv.evidence) && iv.evidence.length ? iv.evidence.join(', ') : '–';
      ev.title = ev.textContent;
      styleRow(tr, iv);
    }
    if (list.length > limit) el('p', 'kr-muted', ivList).textContent = `… and ${list.length - limit} more (see the timeline)`;
    if (!list.length) el('p', 'kr-muted', ivList).textContent = 'No intervals.';
  }
  // One listener for every row: a decision button decides (a second click undoes it), the rest jumps.
  ivList.addEventListener('click', (e) => {
    const tr = e.target.closest('tr.kr-interval');
    if (!tr) return;
    const iv = report.intervals[Number(tr.dataset.index)];
    const b = e.target.closest('button[data-action]');
    if (b) {
      review.set(iv, review.get(iv) === b.dataset.action ? null : b.dataset.action);
      styleRow(tr, iv);
      // The other halves of a swap change with it.
      if (Array.isArray(iv.partners) && iv.partners.length)
        for (const row of ivList.querySelectorAll('tr.kr-interval')) {
          const other = report.intervals[Number(row.dataset.index)];
          if (other !== iv && iv.partners.includes(other.label)) styleRow(row, other);
        }
      updateReviewCount();
      return;
    }
    jump(iv.index);
  });
  saveBtn.addEventListener('click', () => review.download());
  clearBtn.addEventListener('click', () => { review.clear(); renderIntervals(); updateReviewCount(); });
  lowOnly.addEventListener('change', renderIntervals);
  confMax.addEventListener('input', () => { if (lowOnly.checked) renderIntervals(); });

  // Playback: real time × speed, frames skipped when the display is slower than the take.
  let last = null, carry = 0;
  function tick(now) {
    if (!playing) { last = null; return; }
    if (last !== null) {
      carry += ((now - last) / 1000) * rate * Number(speed.value);
      const step = Math.floor(carry);
      if (step > 0) {
        carry -= step;
        framesPlayed += step;
        setFrame(frame + step >= nf ? 0 : frame + step);
      }
    }
    last = now;
    requestAnimationFrame(tick);
  }
  function setPlaying(on) {
    if (on === playing) return;
    playing = on;
    playBtn.textContent = on ? 'Pause' : 'Play';
    if (on) { carry = 0; requestAnimationFrame(tick); }
  }

  playBtn.addEventListener('click', () => setPlaying(!playing));
  slider.addEventListener('input', () => setFrame(Number(slider.value)));
  prevBtn.addEventListener('click', () => {
    let i = report.intervals.length - 1;
    while (i >= 0 && report.intervals[i].first >= frame) i--;
    if (i >= 0) jump(i);
  });
  nextBtn.addEventListener('click', () => {
    const i = report.intervals.findIndex((iv) => iv.first > frame);
    if (i >= 0) jump(i);
  });
  mode.addEventListener('change', () => { if (player) { player.mode = mode.value; player.setFrame(frame); } });
  if (skelBox) skelBox.addEventListener('change', () => { player.showSkeleton = skelBox.checked; player.setFrame(frame); });
  followBox.addEventListener('change', () => { if (player) { player.follow = followBox.checked; player.setFrame(frame); } });
  onlySel.addEventListener('change', renderIntervals);
  markerSelect.addEventListener('change', () => select(Number(markerSelect.value)));
  wholeBtn.addEventListener('click', () => plots.setWindow(0, nf - 1));
  document.addEventListener('keydown', (e) => {
    if (e.target instanceof HTMLInputElement || e.target instanceof HTMLSelectElement) return;
    if (e.key === ' ') { e.preventDefault(); setPlaying(!playing); }
    if (e.key === 'ArrowRight') setFrame(frame + 1);
    if (e.key === 'ArrowLeft') setFrame(frame - 1);
  });

  renderIntervals();
  updateReviewCount();
  renderSummary(sumRoot, report, (m) => { select(m); tlSection.scrollIntoView({ behavior: 'smooth' }); });
  const firstWithIntervals = report.markers.find((mk) => mk.intervals.length) || report.markers[0];
  if (firstWithIntervals) select(firstWithIntervals.index);
  setFrame(0);

  // For tests and the curious: the page's state.
  window.kinrepairReport = {
    get frame() { return frame; },
    get playing() { return playing; },
    get framesPlayed() { return framesPlayed; },
    get selected() { return selected; },
    frames: nf, markers: nm, intervals: report.intervals.length, decodeMs, webgl: !!player,
    setFrame, play: () => setPlaying(true), pause: () => setPlaying(false), select, jump,
    decisions: () => review.file(),
  };
  document.body.dataset.krReady = '1';
}

try {
  start();
} catch (e) {
  const app = document.getElementById('kr-app');
  if (app) app.textContent = `The report could not be shown: ${e.message}`;
  console.error(e);
}
