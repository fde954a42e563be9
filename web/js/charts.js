// @ts-check
// Live uPlot charts over the telemetry ring buffers.
// Redraws are throttled (≤ 20/s, fewer for long windows) and long windows are thinned so each
// series has at most ~1.5 points per horizontal pixel.

import uPlot from "/vendor/uplot/dist/uPlot.esm.js";
import { el } from "./dom.js";
import { fmtHeading, fmtQty, fmtTimeTicks } from "./format.js";

/** @typedef {import("./telemetry.js").TelemetryStore} TelemetryStore */
/** @typedef {import("./telemetry.js").Column} Column */
/**
 * A chart: the store's columns it plots, each series's style and readout, its y axes.
 * @typedef {{
 *   id: string,
 *   cols: Column[],
 *   wrap?: boolean[],
 *   compact?: boolean,
 *   series: {label: string, stroke: string, width: number, dash?: number[], unit: string, digits: number, scale?: string}[],
 *   axes: {unit: string, invert?: boolean, stroke?: string, symmetric?: boolean, scale?: string}[],
 * }} ChartDef
 */
/** @typedef {{def: ChartDef, u: uPlot, body: HTMLElement, chips: HTMLElement[], data: (number | null)[][]}} Chart */

const C = {
  meas: "#e8edf3",
  ref: "#22d3ee",
  depthErr: "#f59e0b",
  yawErr: "#a78bfa",
  tauZ: "#34d399",
  tauPsi: "#f472b6",
  grid: "rgba(148,163,184,0.12)",
  axis: "#8b9bb0",
  thrust: ["#60a5fa", "#f87171", "#fbbf24", "#34d399", "#c084fc", "#f472b6"],
};

/**
 * Chart definitions: columns from TelemetryStore, series styling, axis units.
 * @type {ChartDef[]}
 */
const DEFS = [
  {
    id: "chart-depth",
    cols: ["depth_m", "depth_ref_m"],
    series: [
      { label: "depth", stroke: C.meas, width: 1.6, unit: "m", digits: 3 },
      { label: "ref", stroke: C.ref, width: 1.4, dash: [6, 4], unit: "m", digits: 3 },
    ],
    axes: [{ unit: "m", invert: true }],
  },
  {
    id: "chart-yaw",
    cols: ["yaw_deg", "yaw_ref_deg"],
    wrap: [true, true],
    series: [
      { label: "ψ", stroke: C.meas, width: 1.6, unit: "°", digits: 1 },
      { label: "ref", stroke: C.ref, width: 1.4, dash: [6, 4], unit: "°", digits: 1 },
    ],
    axes: [{ unit: "°" }],
  },
  {
    id: "chart-errors",
    cols: ["depth_err_m", "yaw_err_deg"],
    series: [
      { label: "depth err", stroke: C.depthErr, width: 1.4, unit: "m", digits: 3, scale: "y" },
      { label: "yaw err", stroke: C.yawErr, width: 1.4, unit: "°", digits: 1, scale: "y2" },
    ],
    axes: [{ unit: "m", stroke: C.depthErr, symmetric: true }, { unit: "°", scale: "y2", stroke: C.yawErr, symmetric: true }],
  },
  {
    id: "chart-tau",
    cols: ["tau_heave_n", "tau_yaw_nm"],
    series: [
      { label: "τz", stroke: C.tauZ, width: 1.4, unit: "N", digits: 2, scale: "y" },
      { label: "τψ", stroke: C.tauPsi, width: 1.4, unit: "N·m", digits: 3, scale: "y2" },
    ],
    axes: [{ unit: "N", stroke: C.tauZ, symmetric: true }, { unit: "N·m", scale: "y2", stroke: C.tauPsi, symmetric: true }],
  },
  {
    id: "chart-thrust",
    cols: ["thrust0", "thrust1", "thrust2", "thrust3", "thrust4", "thrust5"],
    compact: true,
    series: C.thrust.map((stroke, i) => ({ label: `T${i + 1}`, stroke, width: 1.2, unit: "N", digits: 1 })),
    axes: [{ unit: "N", symmetric: true }],
  },
];

const WINDOWS_S = [10, 30, 60, 120, 300];

/** @param {number} windowS */
function redrawIntervalMs(windowS) {
  if (windowS <= 30) return 50;
  if (windowS <= 60) return 100;
  if (windowS <= 120) return 200;
  return 250;
}

/**
 * y range that always includes a minimum span, optionally symmetric about 0.
 * @param {number} minSpan
 * @param {boolean | undefined} symmetric
 * @returns {uPlot.Range.Function}
 */
function yRange(minSpan, symmetric) {
  return (u, lo, hi) => {
    if (lo === null || hi === null || !Number.isFinite(lo) || !Number.isFinite(hi)) return [-minSpan, minSpan];
    if (symmetric) {
      const m = Math.max(Math.abs(lo), Math.abs(hi), minSpan) * 1.1;
      return [-m, m];
    }
    const span = Math.max(hi - lo, minSpan);
    const mid = (hi + lo) / 2;
    return [mid - span * 0.55, mid + span * 0.55];
  };
}

/** @type {{[unit: string]: number}} */
const MIN_SPAN = { m: 0.05, "°": 5, N: 1, "N·m": 0.1 };

export class Charts {
  /** @param {TelemetryStore} store */
  constructor(store) {
    this.store = store;
    this.windowS = 30;
    this.paused = false;
    /** @type {Chart[]} */
    this.charts = [];
    this._lastDraw = 0;
    this._raf = 0;
    this._tEnd = 0;
    this._tMin = 0;
    for (const def of DEFS) this._build(def);
    this._loop = this._loop.bind(this);
    this._raf = requestAnimationFrame(this._loop);
  }

  /** @param {string | number} seconds */
  setWindow(seconds) {
    const s = Number(seconds);
    if (!WINDOWS_S.includes(s)) return;
    this.windowS = s;
    this._lastDraw = 0;
  }

  /** @param {boolean} p */
  setPaused(p) {
    this.paused = p;
    this._lastDraw = 0;
  }

  /** @param {ChartDef} def */
  _build(def) {
    const root = /** @type {HTMLElement} */ (document.getElementById(def.id)); // in index.html
    const head = el("div", { class: "chart-head" }, el("span", { class: "chart-title", text: root.dataset.title || "" }));
    const chips = def.series.map((s) => {
      const val = el("span", { class: def.compact ? "chip-val chip-val-compact mono" : "chip-val mono", text: "—" });
      const chip = el("span", { class: "chip", title: s.label },
        el("span", { class: "chip-swatch", style: `background:${s.stroke}` }), el("span", { class: "chip-label", text: s.label }), val);
      head.append(chip);
      return val;
    });
    const body = el("div", { class: "chart-body" });
    root.append(head, body);

    const self = this;
    /** @type {{[key: string]: uPlot.Scale}} */
    const scales = {
      x: { time: false, range: () => [self._tMin, self._tMin + self.windowS] },
    };
    /** @type {uPlot.Axis[]} */
    const axes = [
      {
        stroke: C.axis,
        grid: { stroke: C.grid, width: 1 },
        ticks: { stroke: C.grid, width: 1, size: 4 },
        size: 22,
        font: "10px system-ui, sans-serif",
        values: (u, splits) => fmtTimeTicks(splits),
      },
    ];
    for (const [k, a] of def.axes.entries()) {
      const key = a.scale || "y";
      scales[key] = { auto: true, range: yRange(MIN_SPAN[a.unit] ?? 1, a.symmetric), dir: 1, ori: 1 };
      if (a.invert) scales[key].dir = -1;
      axes.push({
        scale: key,
        side: k === 0 ? 3 : 1,
        stroke: a.stroke || C.axis,
        grid: { show: k === 0, stroke: C.grid, width: 1 },
        ticks: { stroke: C.grid, width: 1, size: 3 },
        size: 46,
        font: "10px system-ui, sans-serif",
        // headings in the one heading format (000-359°); other axes as plain numbers
        values: (u, splits) => splits.map((v) => (def.wrap ? fmtHeading(v) : trimNum(v))),
        label: a.unit,
        labelSize: 12,
        labelFont: "10px system-ui, sans-serif",
        labelGap: 0,
      });
    }
    if (def.axes.length === 1) {
      // An empty right axis keeps every chart's plot area the same width (aligned time axes).
      axes.push({ scale: def.axes[0].scale || "y", side: 1, size: 46, grid: { show: false }, ticks: { show: false }, values: () => [], label: "", labelSize: 12 });
    }
    /** @type {uPlot.Series[]} */
    const series = [{}].concat(def.series.map((s) => ({
      label: s.label,
      stroke: s.stroke,
      width: s.width,
      dash: s.dash,
      scale: s.scale || "y",
      points: { show: false },
      spanGaps: false,
    })));

    /** @type {uPlot.Options} */
    const opts = {
      width: 400,
      height: 120,
      scales,
      axes,
      series,
      legend: { show: false },
      cursor: { sync: { key: "gcs-charts" }, drag: { x: false, y: false }, points: { size: 5 } },
      padding: [6, 4, 0, 2],
      hooks: {
        setCursor: [(u) => self._updateChips(chart, u.cursor.idx)],
      },
    };
    /** @type {(number | null)[][]} */
    const empty = [[], ...def.cols.map(() => [])];
    const u = new uPlot(opts, /** @type {uPlot.AlignedData} */ (empty), body);
    /** @type {Chart} */
    const chart = { def, u, body, chips, data: empty };
    this.charts.push(chart);

    const ro = new ResizeObserver(() => {
      const w = Math.floor(body.clientWidth);
      const h = Math.floor(body.clientHeight);
      if (w > 0 && h > 0) u.setSize({ width: w, height: h });
    });
    ro.observe(body);
  }

  /**
   * @param {Chart} chart
   * @param {number | null | undefined} idx the cursor's sample, or the newest one
   */
  _updateChips(chart, idx) {
    const d = chart.data;
    const n = d[0].length;
    const i = idx === null || idx === undefined ? n - 1 : idx;
    chart.def.series.forEach((s, k) => {
      const v = i >= 0 && i < n ? d[k + 1][i] : null;
      const heading = chart.def.wrap?.[k];
      chart.chips[k].textContent = v === null || v === undefined ? "—"
        : heading ? fmtHeading(v) : fmtQty(v, chart.def.compact ? 0 : s.digits, s.unit);
    });
  }

  /** @param {number} now */
  _loop(now) {
    this._raf = requestAnimationFrame(this._loop);
    if (this.paused || document.hidden) return;
    if (now - this._lastDraw < redrawIntervalMs(this.windowS)) return;
    this._lastDraw = now;
    this.draw();
  }

  draw() {
    const store = this.store;
    if (!store.size) return;
    this._tEnd = store.lastT();
    // Scroll once the history is longer than the window; until then fill it from the left.
    const tMin = Math.max(this._tEnd - this.windowS, store.firstT());
    this._tMin = tMin;
    for (const chart of this.charts) {
      const width = Math.max(100, chart.body.clientWidth);
      const estCount = this.windowS * Math.max(20, store.rxHz || 20);
      const stride = Math.max(1, Math.floor(estCount / (1.5 * width)));
      const data = store.window(tMin, chart.def.cols, stride);
      if (chart.def.wrap) unwrapAngles(data, chart.def.wrap);
      chart.data = data;
      chart.u.setData(/** @type {uPlot.AlignedData} */ (data), true);
      if (chart.u.cursor.idx === null || chart.u.cursor.idx === undefined) this._updateChips(chart, null);
    }
  }
}

/** @param {number} d */
const wrap180 = (d) => {
  const w = (((d + 180) % 360) + 360) % 360 - 180;
  return w === -180 ? 180 : w;
};

/**
 * Unwrap angles in place so a heading crossing ±180° draws as one continuous line (axis labels
 * and readouts are wrapped back). The first wrapped column sets the turn count; the others are
 * shifted by whole turns to stay within 180° of it at the start of the window.
 * @param {(number | null)[][]} data
 * @param {boolean[]} wrapFlags
 */
function unwrapAngles(data, wrapFlags) {
  /** @type {number | null} */
  let anchor = null;
  wrapFlags.forEach((wrap, k) => {
    if (!wrap) return;
    const col = data[k + 1];
    /** @type {number | null} */
    let prevRaw = null, prevOut = null; // (prevOut is a number once prevRaw is)
    for (let i = 0; i < col.length; i++) {
      const v = col[i];
      if (v === null) continue;
      if (prevRaw === null) {
        let out = v;
        if (anchor !== null) out = anchor + wrap180(v - anchor);
        else anchor = v;
        col[i] = out;
      } else {
        col[i] = /** @type {number} */ (prevOut) + wrap180(v - prevRaw);
      }
      prevRaw = v;
      prevOut = col[i];
    }
  });
}

/** @param {number} v */
function trimNum(v) {
  if (v === 0) return "0";
  const a = Math.abs(v);
  if (a >= 100) return v.toFixed(0);
  if (a >= 10) return v.toFixed(1).replace(/\.0$/, "");
  if (a >= 1) return v.toFixed(2).replace(/0+$/, "").replace(/\.$/, "");
  return v.toFixed(3).replace(/0+$/, "").replace(/\.$/, "");
}
