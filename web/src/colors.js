// One palette for the player, the timeline and the plots.
import { STATE } from './data.js';

const REASON_COLORS = {
  missing: '#36c275',             // filled gap: green
  'joint-disagreement': '#f0b429', // amber
  'far-from-reference': '#b36bff', // violet
  modified: '#2ec4d6',
};
const EXTRA = ['#2ec4d6', '#ff8fab', '#9be15d', '#ffa94d'];

export const COLORS = {
  valid: '#4f7fae',
  validMarker: '#d6dee8',
  missing: '#3b3e46',
  bad: '#ff4d4d',
  original: '#9aa4b1',
  cursor: '#ffffff',
};

export function reasonColor(reasons, index) {
  const name = reasons[index];
  return REASON_COLORS[name] || EXTRA[index % EXTRA.length];
}

export function stateColor(reasons, state) {
  if (state === STATE.VALID) return COLORS.valid;
  if (state === STATE.MISSING) return COLORS.missing;
  if (state === STATE.BAD) return COLORS.bad;
  return reasonColor(reasons, state - STATE.FILL);
}
