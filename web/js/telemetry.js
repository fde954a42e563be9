// @ts-check
// Bounded telemetry history: one fixed-size ring buffer per plotted field. A reference or error
// is kept only while its loop acts (js/acting.js): the charts leave a gap, not a stale line.

import { shownSample } from "./acting.js";

/** @typedef {import("../types/wire").Sample} Sample */

/**
 * The time a sample is charted at: vehicle time live (`t`, since the station started), dive
 * time in replay (`replay.time_s`, since the dive's first sample: the replay's position), so
 * the charts and the replay bar read one clock.
 * @param {Sample} s
 * @returns {number}
 */
export function chartTime(s) {
  const rt = s.replay?.time_s;
  return typeof rt === "number" && Number.isFinite(rt) ? rt : s.t ?? NaN;
}

/** Scalar fields kept for the charts (thrust_n is split into thrust0..thrust5). */
/** @typedef {typeof COLUMNS[number]} Column */
export const COLUMNS = /** @type {const} */ ([
  "t",
  "depth_m", "depth_ref_m", "depth_err_m",
  "yaw_deg", "yaw_ref_deg", "yaw_err_deg",
  "tau_heave_n", "tau_yaw_nm",
  "thrust0", "thrust1", "thrust2", "thrust3", "thrust4", "thrust5",
]);

export class TelemetryStore {
  /**
   * @param {number} capacity samples kept (32768: the 5 min window even at the 100 Hz maximum loop rate;
   *                 27 min at 20 Hz); memory is fixed at capacity × columns × 8 bytes (≈ 4 MB).
   */
  constructor(capacity = 32768) {
    this.capacity = capacity;
    /** @type {Record<Column, Float64Array>} */
    this.cols = /** @type {Record<Column, Float64Array>} */ (Object.fromEntries(COLUMNS.map((c) => [c, new Float64Array(capacity)])));
    this.head = 0; // next write index
    this.size = 0;
    /** @type {Sample | null} */
    this.latest = null;
    this.lastArrival = 0; // performance.now() of the latest sample
    /** @type {((s: Sample) => void)[]} */
    this.listeners = [];
    this._rateCount = 0;
    this._rateT0 = performance.now();
    this.rxHz = 0;
  }

  /** @param {(s: Sample) => void} fn */
  onSample(fn) {
    this.listeners.push(fn);
  }

  clear() {
    this.head = 0;
    this.size = 0;
  }

  /** @param {Sample | null | undefined} s */
  push(s) {
    if (!s || typeof s.t !== "number") return;
    const now = performance.now();
    const t = chartTime(s);
    if (this.size > 0) {
      const lastT = this.cols.t[(this.head - 1 + this.capacity) % this.capacity];
      if (t < lastT - 0.5) {
        // Older than what is held. A live sample that was on its way longer than the ones after it
        // (the REST answer of a page still loading, behind the websocket's) is dropped: it is not
        // news, and it is no reason to throw the history away. Otherwise the station restarted
        // (its time starts again): a new history.
        if (!s.replay && !this.latest?.replay && (s.wall_time ?? Infinity) < (this.latest?.wall_time ?? -Infinity)) return;
        this.clear();
      } else if (t <= lastT) { this._accept(s, now); return; } // duplicate (REST + ws)
    }
    const i = this.head;
    const c = this.cols;
    const shown = shownSample(s);
    c.t[i] = t;
    c.depth_m[i] = num(s.depth_m);
    c.depth_ref_m[i] = num(shown.depth_ref_m);
    c.depth_err_m[i] = num(shown.depth_err_m);
    c.yaw_deg[i] = num(s.yaw_deg);
    c.yaw_ref_deg[i] = num(shown.yaw_ref_deg);
    c.yaw_err_deg[i] = num(shown.yaw_err_deg);
    c.tau_heave_n[i] = num(s.tau_heave_n);
    c.tau_yaw_nm[i] = num(s.tau_yaw_nm);
    const th = Array.isArray(s.thrust_n) ? s.thrust_n : [];
    for (let k = 0; k < 6; k++) c[/** @type {Column} */ (`thrust${k}`)][i] = num(th[k]);
    this.head = (i + 1) % this.capacity;
    this.size = Math.min(this.capacity, this.size + 1);
    this._accept(s, now);
  }

  /**
   * Put older samples (oldest first, `t` in chart time: the station's history) before the ones
   * held. Those not older than the oldest held are left out, so nothing is doubled, and the
   * newest stay when the ring is full. No listener hears of them: they are history, not news.
   * @param {Sample[]} older
   * @returns {number} how many were added
   */
  prepend(older) {
    const first = this.size ? this.firstT() : Infinity;
    let n = 0;
    while (n < older.length && (older[n].t ?? NaN) < first) n++;
    const room = Math.min(n, this.capacity - this.size);
    if (room <= 0) return 0;
    const merged = new TelemetryStore(this.capacity);
    for (const s of older.slice(n - room, n)) merged.push(s);
    const added = merged.size;
    merged._append(this);
    this.cols = merged.cols;
    this.head = merged.head;
    this.size = merged.size;
    return added;
  }

  /**
   * Copy another store's rows after these, as they are (already in chart time).
   * @param {TelemetryStore} other
   */
  _append(other) {
    const cap = other.capacity;
    const start = (other.head - other.size + cap) % cap;
    for (let j = 0; j < other.size; j++) {
      for (const c of COLUMNS) this.cols[c][this.head] = other.cols[c][(start + j) % cap];
      this.head = (this.head + 1) % this.capacity;
    }
    this.size = Math.min(this.capacity, this.size + other.size);
  }

  /**
   * @param {Sample} s
   * @param {number} now
   */
  _accept(s, now) {
    this.latest = s;
    this.lastArrival = now;
    this._rateCount += 1;
    if (now - this._rateT0 >= 1000) {
      this.rxHz = (this._rateCount * 1000) / (now - this._rateT0);
      this._rateCount = 0;
      this._rateT0 = now;
    }
    for (const fn of this.listeners) fn(s);
  }

  /** Milliseconds since the latest sample arrived (Infinity if none yet). */
  age() {
    return this.latest ? performance.now() - this.lastArrival : Infinity;
  }

  /** Oldest vehicle time kept, or NaN. */
  firstT() {
    return this.size ? this.cols.t[(this.head - this.size + this.capacity) % this.capacity] : NaN;
  }

  /** Latest vehicle time, or NaN. */
  lastT() {
    return this.size ? this.cols.t[(this.head - 1 + this.capacity) % this.capacity] : NaN;
  }

  /**
   * Copy the samples with t ≥ tMin, oldest first, for the named columns.
   * `stride` keeps every n-th sample (the newest always included) to bound points per series.
   * Returns an array of plain arrays [t, col1, col2, ...] (NaN becomes null = gap).
   * @param {number} tMin
   * @param {readonly Column[]} names
   * @param {number} [stride]
   * @returns {(number | null)[][]}
   */
  window(tMin, names, stride = 1) {
    const n = this.size;
    const cap = this.capacity;
    const start = (this.head - n + cap) % cap;
    const t = this.cols.t;
    // Binary search for the first index with t >= tMin (ring order is time order).
    let lo = 0, hi = n;
    while (lo < hi) {
      const mid = (lo + hi) >> 1;
      if (t[(start + mid) % cap] < tMin) lo = mid + 1; else hi = mid;
    }
    const count = n - lo;
    /** @type {(number | null)[][]} */
    const out = [[], ...names.map(() => [])];
    if (count <= 0) return out;
    const first = lo + ((count - 1) % stride); // align so the newest sample is kept
    const cols = names.map((nm) => this.cols[nm]);
    for (let j = first; j < n; j += stride) {
      const idx = (start + j) % cap;
      out[0].push(t[idx]);
      for (let k = 0; k < cols.length; k++) {
        const v = cols[k][idx];
        out[k + 1].push(Number.isFinite(v) ? v : null);
      }
    }
    return out;
  }
}

/** @param {unknown} v */
function num(v) {
  return typeof v === "number" ? v : NaN;
}
