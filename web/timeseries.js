// The dashboard's ring buffer (docs/dashboard.md): samples in columns, one time column and
// any number of value columns, each added when it first appears (earlier rows null), kept
// for the last `windowS` seconds of the stream's own time.
"use strict";

class Columns {
  constructor(windowS) {
    this.windowS = windowS;
    this.t = [];
    this.cols = new Map();  // key -> values, as long as t
    this.received = 0;      // samples pushed in all (the tests count them)
  }

  get length() { return this.t.length; }
  get last() { return this.t.length ? this.t[this.t.length - 1] : null; }
  has(key) { return this.cols.has(key); }
  column(key) { return this.cols.get(key); }
  keys() { return [...this.cols.keys()]; }

  // One sample at time t: `values` maps keys to numbers (anything else is stored as null).
  // A time before the last means a new run (or a server started again): start over.
  push(t, values) {
    if (typeof t !== "number" || !Number.isFinite(t)) return false;
    const last = this.last;
    if (last !== null && t < last) this.clear();
    else if (last !== null && t === last) return false;
    const n = this.t.length;
    this.t.push(t);
    for (const [key, v] of Object.entries(values)) {
      let col = this.cols.get(key);
      if (!col) {
        col = new Array(n).fill(null);
        this.cols.set(key, col);
      }
      col.push(typeof v === "number" && Number.isFinite(v) ? v : null);
    }
    for (const col of this.cols.values()) if (col.length === n) col.push(null);
    this.received++;
    this.trim();
    return true;
  }

  // Drops what fell out of the window, a tenth of it at a time (one splice, not a shift
  // per sample).
  trim() {
    const from = this.last - this.windowS;
    if (this.t[0] >= from - 0.1 * this.windowS) return;
    let k = 0;
    while (k < this.t.length && this.t[k] < from) k++;
    this.t.splice(0, k);
    for (const col of this.cols.values()) col.splice(0, k);
  }

  clear() {
    this.t = [];
    this.cols.clear();
  }

  // The index of the first sample at or after t.
  lowerBound(t) {
    let lo = 0, hi = this.t.length;
    while (lo < hi) {
      const mid = (lo + hi) >> 1;
      if (this.t[mid] < t) lo = mid + 1; else hi = mid;
    }
    return lo;
  }

  // The value of `key` at time t: the latest sample at or before t (sample and hold).
  valueAt(key, t) {
    const col = this.cols.get(key);
    const k = this.lowerBound(t);
    const i = k < this.t.length && this.t[k] === t ? k : k - 1;
    return col && i >= 0 ? col[i] : null;
  }
}

// The samples of `primary` from t0 to t1 as CSV, with the columns of `others` held at each
// primary sample's time. Keys carry their unit (f_coi_hz, vpp_pem_p_mw, ...).
function columnsToCsv(primary, others, t0, t1) {
  const heads = ["t_s", ...primary.keys()];
  const extra = [];
  for (const o of others)
    for (const key of o.keys())
      if (!primary.has(key) && !heads.includes(key)) {
        heads.push(key);
        extra.push([o, key]);
      }
  const lines = [heads.join(",")];
  const format = (v) => (v === null || v === undefined ? "" : String(v));
  for (let i = primary.lowerBound(t0); i < primary.length && primary.t[i] <= t1; i++) {
    const t = primary.t[i];
    const row = [String(t)];
    for (const key of primary.keys()) row.push(format(primary.column(key)[i]));
    for (const [o, key] of extra) row.push(format(o.valueAt(key, t)));
    lines.push(row.join(","));
  }
  return lines.join("\n") + "\n";
}
