// Timeline: one row per marker, every frame coloured by its state (valid, missing, detected bad,
// filled by reason). Labels are DOM elements beside a canvas; a click selects marker and frame.
import { stateColor } from './colors.js';

export class Timeline {
  constructor(root, report, onPick) {
    this.report = report;
    this.onPick = onPick;
    this.rowHeight = 12;
    root.innerHTML = '';
    this.scroller = el('div', 'kr-timeline-scroll', root);
    const labels = el('div', 'kr-timeline-labels', this.scroller);
    this.labelEls = report.markers.map((mk) => {
      const l = el('div', 'kr-timeline-label', labels);
      l.textContent = mk.label;
      l.dataset.marker = String(mk.index);
      l.title = `${mk.label}: ${mk.missing} missing frames, ${mk.intervals.length} intervals`;
      l.style.height = `${this.rowHeight}px`;
      l.addEventListener('click', () => onPick(mk.index, null));
      return l;
    });
    this.tracks = el('div', 'kr-timeline-tracks', this.scroller);
    this.tracks.style.height = `${report.nm * this.rowHeight}px`;
    this.canvas = el('canvas', 'kr-timeline-canvas', this.tracks);
    this.cursor = el('div', 'kr-cursor', this.tracks);
    this.highlight = el('div', 'kr-row-highlight', this.tracks);
    this.highlight.style.height = `${this.rowHeight}px`;
    this.canvas.addEventListener('click', (e) => {
      const rect = this.canvas.getBoundingClientRect();
      const f = Math.floor(((e.clientX - rect.left) / rect.width) * report.nf);
      const m = Math.floor((e.clientY - rect.top) / this.rowHeight);
      if (m >= 0 && m < report.nm) onPick(m, Math.max(0, Math.min(report.nf - 1, f)));
    });
    // Per marker runs of equal state, computed once; drawing is then a few rectangles per run.
    this.runs = report.markers.map((mk) => {
      const runs = [];
      const s = mk.state;
      for (let f = 0; f < report.nf;) {
        let e = f + 1;
        while (e < report.nf && s[e] === s[f]) e++;
        runs.push(f, e, s[f]);
        f = e;
      }
      return runs;
    });
    new ResizeObserver(() => this.draw()).observe(this.tracks);
    this.draw();
  }

  draw() {
    const { report } = this;
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(10, this.tracks.clientWidth), h = report.nm * this.rowHeight;
    if (this.canvas.width === Math.round(w * dpr) && this.canvas.height === Math.round(h * dpr) && this.drawn) return;
    this.drawn = true;
    this.canvas.width = Math.round(w * dpr);
    this.canvas.height = Math.round(h * dpr);
    this.canvas.style.width = `${w}px`;
    this.canvas.style.height = `${h}px`;
    const ctx = this.canvas.getContext('2d');
    ctx.scale(dpr, dpr);
    const sx = w / report.nf, rh = this.rowHeight;
    // Background runs first, then the states that must stay visible even when shorter than a pixel.
    for (const pass of [0, 1]) {
      this.runs.forEach((runs, m) => {
        for (let i = 0; i < runs.length; i += 3) {
          const state = runs[i + 2];
          if ((state >= 2) !== (pass === 1)) continue;
          ctx.fillStyle = stateColor(report.reasons, state);
          const x0 = runs[i] * sx, x1 = runs[i + 1] * sx;
          ctx.fillRect(x0, m * rh + 1, Math.max(pass ? 1.5 : 0.5, x1 - x0), rh - 2);
        }
      });
    }
  }

  setFrame(f) {
    this.cursor.style.left = `${((f + 0.5) / this.report.nf) * 100}%`;
  }

  select(m) {
    this.labelEls.forEach((l, i) => l.classList.toggle('kr-selected', i === m));
    this.highlight.style.display = m >= 0 ? 'block' : 'none';
    this.highlight.style.top = `${m * this.rowHeight}px`;
    if (m >= 0) {
      const top = m * this.rowHeight, view = this.scroller;
      if (top < view.scrollTop || top + this.rowHeight > view.scrollTop + view.clientHeight)
        view.scrollTop = top - view.clientHeight / 2;
    }
  }
}

export function el(tag, cls, parent) {
  const e = document.createElement(tag);
  if (cls) e.className = cls;
  if (parent) parent.appendChild(e);
  return e;
}
