// The review of a repair: a person's accept / reject per interval, kept across re-renders (and, where
// the browser allows it, across reloads of the page), saved as the decisions file that
// `kinrepair repair --decisions FILE` applies (docs/repair.md "The decisions file").

const key = (iv) => `${iv.label}\u0000${iv.first}\u0000${iv.last}`;

export class Review {
  constructor(report) {
    const meta = report.meta;
    this.report = report;
    this.rep = meta.report || {};
    // Decisions name the repair's own intervals: only when the page has them from its report JSON.
    this.enabled = meta.intervals_source === 'report';
    this.decisions = new Map();  // key -> 'accept' | 'reject'
    this.keys = new Set(report.intervals.map(key));
    // The decisions the repair was run with (the report JSON's "decision"), so that saving again keeps them.
    if (this.enabled) for (const iv of report.intervals) if (iv.decision === 'accept' || iv.decision === 'reject') this.decisions.set(key(iv), iv.decision);
    this.storageKey = `kinrepair-decisions:${this.rep.input || meta.take.name}:${meta.take.frames}:${meta.take.markers}:${this.rep.output || ''}`;
    try {
      const saved = JSON.parse(window.localStorage.getItem(this.storageKey) || '[]');
      for (const [k, d] of saved) if (this.keys.has(k) && (d === 'accept' || d === 'reject')) this.decisions.set(k, d);
    } catch { /* no storage (or not ours): decisions live as long as the page */ }
  }

  get canSave() { return this.enabled && this.decisions.size > 0; }
  confidence(iv) { return typeof iv.confidence === 'number' ? iv.confidence : 1; }
  get(iv) { return this.decisions.get(key(iv)) || null; }

  set(iv, decision) {
    if (!this.enabled) return;
    if (decision) this.decisions.set(key(iv), decision);
    else this.decisions.delete(key(iv));
    this.store();
  }

  clear() {
    this.decisions.clear();
    this.store();
  }

  store() {
    try {
      if (this.decisions.size) window.localStorage.setItem(this.storageKey, JSON.stringify([...this.decisions]));
      else window.localStorage.removeItem(this.storageKey);
    } catch { /* storage full or refused: nothing lost on the page */ }
  }

  counts() {
    let accept = 0, reject = 0;
    for (const d of this.decisions.values()) d === 'accept' ? accept++ : reject++;
    return { accept, reject };
  }

  // The decisions file: the take as the repair's report names it, the decisions in the page's order.
  file() {
    const { meta, intervals } = this.report;
    const decisions = [];
    for (const iv of intervals) {
      const d = this.decisions.get(key(iv));
      if (d) decisions.push({ marker: iv.label, first: iv.first, last: iv.last, decision: d });
    }
    return {
      format: 'kinrepair-decisions',
      version: 1,
      input: this.rep.input || meta.take.name || '',
      frames: Number.isInteger(this.rep.frames) ? this.rep.frames : meta.take.frames,
      markers: Number.isInteger(this.rep.markers) ? this.rep.markers : meta.take.markers,
      decisions,
    };
  }

  // A download of file() (a data: URL: the page makes no request of any other kind).
  download() {
    const text = `${JSON.stringify(this.file(), null, 2)}\n`;
    const a = document.createElement('a');
    const name = (this.rep.input || this.report.meta.take.name || 'take').split(/[\\/]/).pop().replace(/\.[^.]*$/, '');
    a.href = `data:application/json;charset=utf-8,${encodeURIComponent(text)}`;
    a.download = `${name || 'take'}.decisions.json`;
    document.body.appendChild(a);
    a.click();
    a.remove();
  }
}
