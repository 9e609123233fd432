// Trajectory plots: x, y and z of one marker over a frame window, original (grey, broken at gaps)
// and repaired samples (coloured by reason), intervals shaded. Wheel zooms, click sets the frame.
import { COLORS, reasonColor, stateColor } from './colors.js';
import { STATE } from './data.js';
import { el } from './timeline.js';

export class Plots {
  constructor(root, report, onFrame) {
    this.report = report;
    this.onFrame = onFrame;
    this.marker = 0;
    this.window = [0, report.nf - 1];
    this.frame = 0;
    this.box = el('div', 'kr-plots-box', root);
    this.canvas = el('canvas', 'kr-plots-canvas', this.box);
    this.cursor = el('div', 'kr-cursor', this.box);
    this.canvas.addEventListener('click', (e) => {
      const f = this.frameAt(e);
      if (f !== null) onFrame(f);
    });
    this.canvas.addEventListener('wheel', (e) => {
      e.preventDefault();
      const f = this.frameAt(e) ?? (this.window[0] + this.window[1]) / 2;
      const k = e.deltaY > 0 ? 1.25 : 0.8;
      const [a, b] = this.window;
      this.setWindow(f - (f - a) * k, f + (b - f) * k);
    }, { passive: false });
    new ResizeObserver(() => this.draw()).observe(this.box);
  }

  frameAt(e) {
    const rect = this.canvas.getBoundingClientRect();
    const x = e.clientX - rect.left - this.left;
    const w = rect.width - this.left - 8;
    if (x < 0 || x > w) return null;
    const [a, b] = this.window;
    return Math.round(a + (x / w) * (b - a));
  }

  setMarker(m) { this.marker = m; this.draw(); }

  setWindow(a, b) {
    const nf = this.report.nf;
    const len = Math.max(10, Math.min(nf - 1, b - a));
    a = Math.max(0, Math.min(nf - 1 - len, a));
    this.window = [Math.round(a), Math.round(Math.min(nf - 1, a + len))];
    this.draw();
  }

  // Shows an interval with context on both sides.
  showInterval(iv) {
    const pad = Math.max(2 * (iv.last - iv.first + 1), Math.round(this.report.meta.take.rate || 100));
    this.setWindow(iv.first - pad, iv.last + pad);
  }

  setFrame(f) {
    this.frame = f;
    const [a, b] = this.window;
    const w = this.box.clientWidth - this.left - 8;
    const inside = f >= a && f <= b && b > a;
    this.cursor.style.display = inside ? 'block' : 'none';
    if (inside) this.cursor.style.left = `${this.left + ((f - a) / (b - a)) * w}px`;
  }

  draw() {
    const { report } = this;
    const mk = report.markers[this.marker];
    if (!mk) return;
    this.left = 64;
    const dpr = window.devicePixelRatio || 1;
    const W = Math.max(100, this.box.clientWidth), H = Math.max(150, this.box.clientHeight);
    this.canvas.width = Math.round(W * dpr);
    this.canvas.height = Math.round(H * dpr);
    this.canvas.style.width = `${W}px`;
    this.canvas.style.height = `${H}px`;
    const ctx = this.canvas.getContext('2d');
    ctx.scale(dpr, dpr);
    ctx.font = '11px system-ui, sans-serif';
    const [a, b] = this.window;
    const panelH = (H - 22) / 3, w = W - this.left - 8;
    const xOf = (f) => this.left + ((f - a) / Math.max(1, b - a)) * w;
    for (let axis = 0; axis < 3; axis++) {
      const top = axis * panelH + 4, h = panelH - 10;
      // Range over the window of both tracks.
      let lo = Infinity, hi = -Infinity;
      for (const src of [mk.original, mk.repaired]) {
        if (!src) continue;
        for (let f = a; f <= b; f++) {
          const v = src[3 * f + axis];
          if (v < lo) lo = v;
          if (v > hi) hi = v;
        }
      }
      if (!isFinite(lo)) { lo = -1; hi = 1; }
      const padv = Math.max((hi - lo) * 0.08, 0.002);
      lo -= padv; hi += padv;
      const yOf = (v) => top + h - ((v - lo) / (hi - lo)) * h;
      ctx.fillStyle = '#1b1d22';
      ctx.fillRect(this.left, top, w, h);
      // Shaded intervals.
      for (const iv of mk.intervals) {
        if (iv.last < a || iv.first > b) continue;
        ctx.fillStyle = (iv.fill === 'none' ? '#8a93a0' : reasonColor(report.reasons, iv.reasonIndex)) + '33';
        const x0 = xOf(Math.max(a, iv.first) - 0.5), x1 = xOf(Math.min(b, iv.last) + 0.5);
        ctx.fillRect(x0, top, Math.max(1, x1 - x0), h);
      }
      // Original: grey, broken where missing.
      this.line(ctx, a, b, xOf, yOf, (f) => mk.original[3 * f + axis], () => COLORS.original, 1.2);
      // Repaired samples that differ from the original, coloured by state.
      if (mk.repaired) {
        this.line(ctx, a, b, xOf, yOf, (f) => {
          const near = mk.changed[f] || (f > 0 && mk.changed[f - 1]) || (f + 1 < report.nf && mk.changed[f + 1]);
          return near ? mk.repaired[3 * f + axis] : NaN;
        }, (f) => {
          for (const g of [f, f - 1, f + 1]) if (mk.state[g] >= STATE.FILL) return stateColor(report.reasons, mk.state[g]);
          return COLORS.bad;
        }, 2);
      }
      ctx.fillStyle = '#c9d1dc';
      ctx.fillText('xyz'[axis] + ' (m)', 6, top + 12);
      ctx.fillStyle = '#8a93a0';
      ctx.fillText(hi.toFixed(3), 6, top + 26);
      ctx.fillText(lo.toFixed(3), 6, top + h - 2);
    }
    // Frame axis.
    ctx.fillStyle = '#8a93a0';
    const first = report.meta.take.first_frame || 0;
    const ticks = 8;
    for (let i = 0; i <= ticks; i++) {
      const f = Math.round(a + ((b - a) * i) / ticks);
      const x = xOf(f);
      ctx.fillText(String(f + first), Math.min(W - 40, Math.max(this.left, x - 12)), H - 6);
    }
    this.setFrame(this.frame);
  }

  // A polyline of value(f) over [a, b], broken where NaN, coloured per segment by color(f).
  line(ctx, a, b, xOf, yOf, value, color, width) {
    ctx.lineWidth = width;
    let prev = NaN, style = null;
    ctx.beginPath();
    for (let f = a; f <= b; f++) {
      const v = value(f);
      if (Number.isNaN(v)) { prev = NaN; continue; }
      const c = color(f);
      if (c !== style) {
        if (style) ctx.stroke();
        ctx.beginPath();
        ctx.strokeStyle = style = c;
        if (!Number.isNaN(prev)) ctx.moveTo(xOf(f - 1), yOf(prev));
      }
      if (Number.isNaN(prev)) {
        ctx.moveTo(xOf(f), yOf(v));
        if (f === b || Number.isNaN(value(f + 1))) ctx.lineTo(xOf(f) + 1, yOf(v));  // lone sample
      } else {
        ctx.lineTo(xOf(f), yOf(v));
      }
      prev = v;
    }
    if (style) ctx.stroke();
  }
}
