// Decodes the report's data (see include/kinrepair/report/encoding.h and docs/report.md):
// meta JSON + one base64 blob of zigzag varint second differences; masks as run lengths.

export function base64ToBytes(text) {
  if (typeof Uint8Array.fromBase64 === 'function') return Uint8Array.fromBase64(text);
  const bin = atob(text);
  const bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  return bytes;
}

// Run lengths (starting with a run of 0s) -> Uint8Array of 0/1 of length n.
export function expandRuns(runs, n) {
  const mask = new Uint8Array(n);
  let f = 0;
  for (let i = 0; i < runs.length; i++) {
    const end = Math.min(n, f + runs[i]);
    if (i & 1) mask.fill(1, f, end);
    f = end;
  }
  return mask;
}

// Reads `count` values from the byte reader r ({bytes, pos}), in quanta (integers as Numbers).
export function readTrack(r, count, out) {
  const bytes = r.bytes;
  let p = r.pos, q1 = 0, q2 = 0;
  for (let i = 0; i < count; i++) {
    let b = bytes[p++];
    let z = b & 127;
    if (b & 128) {
      let scale = 128;
      do {
        b = bytes[p++];
        z += (b & 127) * scale;
        scale *= 128;
      } while (b & 128);
    }
    const d = z % 2 ? -(z + 1) / 2 : z / 2;
    const q = d + 2 * q1 - q2;
    out[i] = q;
    q2 = q1;
    q1 = q;
  }
  if (p > bytes.length) throw new Error('report data is truncated');
  r.pos = p;
  return out;
}

// Fills positions (Float32Array frames*3, NaN where not set) of one marker at the frames of mask.
function readMarker(r, mask, nf, quantum, positions, scratch) {
  let count = 0;
  for (let f = 0; f < nf; f++) count += mask[f];
  const buf = scratch.length >= count ? scratch : new Float64Array(count);
  for (let axis = 0; axis < 3; axis++) {
    readTrack(r, count, buf);
    let k = 0;
    for (let f = 0; f < nf; f++) if (mask[f]) positions[f * 3 + axis] = buf[k++] * quantum;
  }
  return buf;
}

export const STATE = { VALID: 0, MISSING: 1, BAD: 2, FILL: 3 };  // FILL + reason index

export function decodeReport(meta, base64) {
  const bytes = base64ToBytes(base64);
  const nf = meta.take.frames, nm = meta.take.markers, q = meta.quantum;
  let scratch = new Float64Array(nf);
  const markers = [];
  const r = { bytes, pos: meta.streams.original[0] };
  for (let m = 0; m < nm; m++) {
    const valid = expandRuns(meta.valid[m], nf);
    const original = new Float32Array(nf * 3).fill(NaN);
    scratch = readMarker(r, valid, nf, q, original, scratch);
    markers.push({ index: m, label: meta.labels[m], valid, original, repaired: null, changed: null, rvalid: null });
  }
  if (meta.repaired) {
    r.pos = meta.streams.repaired[0];
    for (let m = 0; m < nm; m++) {
      const mk = markers[m];
      mk.rvalid = expandRuns(meta.repaired.valid[m], nf);
      mk.changed = expandRuns(meta.repaired.changed[m], nf);
      const repaired = new Float32Array(nf * 3).fill(NaN);
      scratch = readMarker(r, mk.changed, nf, q, repaired, scratch);
      for (let f = 0; f < nf; f++) {
        if (mk.rvalid[f] && !mk.changed[f]) {
          repaired[3 * f] = mk.original[3 * f];
          repaired[3 * f + 1] = mk.original[3 * f + 1];
          repaired[3 * f + 2] = mk.original[3 * f + 2];
        }
      }
      mk.repaired = repaired;
    }
  }
  let skeleton = null;
  if (meta.skeleton) {
    const s = meta.skeleton, nj = s.names.length;
    r.pos = meta.streams.skeleton[0];
    const positions = new Float32Array(s.frames * nj * 3);
    const buf = new Float64Array(s.frames);
    for (let j = 0; j < nj; j++) {
      for (let axis = 0; axis < 3; axis++) {
        readTrack(r, s.frames, buf);
        for (let f = 0; f < s.frames; f++) positions[(f * nj + j) * 3 + axis] = buf[f] * q;
      }
    }
    skeleton = { names: s.names, parents: s.parents, frames: s.frames, positions };
  }

  // Reasons in a fixed order first (stable colours), then any others the repair reported.
  const reasons = ['missing', 'joint-disagreement', 'far-from-reference'];
  for (const iv of meta.intervals) if (!reasons.includes(iv.reason)) reasons.push(iv.reason);
  const intervals = meta.intervals.map((iv, i) => ({ ...iv, index: i, reasonIndex: reasons.indexOf(iv.reason) }));
  for (const mk of markers) mk.intervals = [];
  for (const iv of intervals) markers[iv.marker].intervals.push(iv);

  // Per sample state for the timeline and the colours of the player and plots.
  for (const mk of markers) {
    const state = new Uint8Array(nf);
    for (let f = 0; f < nf; f++) state[f] = mk.valid[f] ? STATE.VALID : STATE.MISSING;
    for (const iv of mk.intervals) {
      for (let f = iv.first; f <= iv.last; f++) {
        if (mk.changed && mk.changed[f]) state[f] = STATE.FILL + iv.reasonIndex;
        else if (mk.valid[f] && iv.reason !== 'missing') state[f] = STATE.BAD;
      }
    }
    if (mk.changed) {
      // Changed samples outside every reported interval still show as filled.
      let other = -1;
      for (let f = 0; f < nf; f++) {
        if (mk.changed[f] && state[f] < STATE.FILL) {
          if (other < 0) {
            if (!reasons.includes('modified')) reasons.push('modified');
            other = reasons.indexOf('modified');
          }
          state[f] = STATE.FILL + other;
        }
        if (mk.valid[f] && mk.rvalid && !mk.rvalid[f]) state[f] = STATE.BAD;
      }
    }
    mk.state = state;
    let missing = 0;
    for (let f = 0; f < nf; f++) missing += 1 - mk.valid[f];
    mk.missing = missing;
  }
  return { meta, nf, nm, markers, skeleton, intervals, reasons, bytes: bytes.length };
}
