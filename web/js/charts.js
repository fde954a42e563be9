// @ts-check
// The dashboard's uPlot charts, with their PNG and CSV exports.
//
// Live, each chart is a window of the telemetry ring buffers (js/telemetry.js) in vehicle time
// (seconds since the station started), filled at once from the station's history
// (GET /api/v1/telemetry/history: a reload or a second observer draws the last minutes at
// once) and kept up by the samples. In replay every chart is in dive time (seconds since the
// dive's first sample, the replay bar's position): depth and heading show the whole dive
// (GET /api/v1/replay/overview) with uPlot's cursor at the replay position, which a seek moves
// without touching their data; the others a window ending at the position, refilled from the
// dive after a seek. Redraws are throttled (≤ 20/s, fewer for long windows) and long windows
// are thinned so each series has at most ~1.5 points per horizontal pixel.
//
// Test hooks: charts-title (the card's heading: "Live telemetry" | "Replay"), charts-timebase,
// #charts[data-mode="live|replay"], CHART-png and CHART-csv (buttons, CHART = chart-depth...).

import uPlot from "/vendor/uplot/dist/uPlot.esm.js";
import { request } from "./api.js";
import { addStylesheet, el, setAttr, setText, wrap180, wrap360 } from "./dom.js";
import { fmtHeading, fmtQty, fmtTimeTicks } from "./format.js";
import { TelemetryStore } from "./telemetry.js";

/** @typedef {import("./telemetry.js").Column} Column */
/** @typedef {import("../types/wire").Sample} Sample */
/**
 * A chart: the store's columns it plots, each series's style and readout, its y axes; `whole`
 * charts show the whole dive in replay.
 * @typedef {{
 *   id: string,
 *   cols: Column[],
 *   wrap?: boolean[],
 *   compact?: boolean,
 *   whole?: boolean,
 *   series: {label: string, name?: string, stroke: string, width: number, dash?: number[], unit: string, digits: number, scale?: string}[],
 *   axes: {unit: string, invert?: boolean, stroke?: string, symmetric?: boolean, scale?: string}[],
 * }} ChartDef
 */
/**
 * @typedef {{def: ChartDef, u: uPlot, root: HTMLElement, body: HTMLElement, chips: HTMLElement[],
 *   data: (number | null)[][], cursorAt: number | null}} Chart
 */
/**
 * GET /telemetry/history and GET /replay/overview (gcs/server/api/history.py): columns of the
 * telemetry fields the charts plot, oldest first, `t` in vehicle time or dive time.
 * @typedef {{time_base: "vehicle" | "dive", duration_s?: number, recording?: string,
 *   columns: {[field: string]: unknown[]}}} HistoryAnswer
 */
/** The dive on show: its id, length, and each whole chart's data. */
/** @typedef {{recording: string, duration: number, data: {[chartId: string]: (number | null)[][]}}} Dive */

const C = {
  meas: "#e8edf3",
  ref: "#22d3ee",
  depthErr: "#f59e0b",
  yawErr: "#a78bfa",
  tauZ: "#34d399",
  tauPsi: "#f472b6",
  grid: "rgba(148,163,184,0.12)",
  axis: "#8b9bb0",
  replay: "#d946ef",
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
    whole: true,
    series: [
      { label: "depth", stroke: C.meas, width: 1.6, unit: "m", digits: 3 },
      { label: "ref", name: "depth ref", stroke: C.ref, width: 1.4, dash: [6, 4], unit: "m", digits: 3 },
    ],
    axes: [{ unit: "m", invert: true }],
  },
  {
    id: "chart-yaw",
    cols: ["yaw_deg", "yaw_ref_deg"],
    wrap: [true, true],
    whole: true,
    series: [
      { label: "ψ", name: "heading", stroke: C.meas, width: 1.6, unit: "°", digits: 1 },
      { label: "ref", name: "heading ref", stroke: C.ref, width: 1.4, dash: [6, 4], unit: "°", digits: 1 },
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
/** Rows a second the station keeps its history at (gcs/server/history.py CHART_RATE_HZ). */
const HISTORY_HZ = 20;
/** Rows of the whole-dive overview: 1.5 a pixel of a wide chart. */
const OVERVIEW_POINTS = 1500;
/** Height of the title and legend band above the plot in a PNG export (CSS pixels). */
const EXPORT_HEAD_PX = 22;
/** A symmetric axis shows its half ticks from this plot height on (CSS pixels). */
const HALF_TICKS_PX = 110;
const TITLES = {
  live: { text: "Live telemetry", base: "vehicle time", long: "time axis: vehicle time, seconds since the station started" },
  replay: { text: "Replay", base: "dive time", long: "time axis: dive time, seconds since the dive's first sample (the replay bar's position)" },
};

/** @param {number} windowS */
function redrawIntervalMs(windowS) {
  if (windowS <= 30) return 50;
  if (windowS <= 60) return 100;
  if (windowS <= 120) return 200;
  return 250;
}

/** Axis steps: 1, 2, 2.5 and 5 times a power of ten. */
const LADDER = [1, 2, 2.5, 5];

/**
 * The smallest step of the ladder at or above x (x > 0).
 * @param {number} x
 */
export function niceCeil(x) {
  const p = 10 ** Math.floor(Math.log10(x));
  for (const m of LADDER) if (m * p >= x * (1 - 1e-9)) return m * p;
  return 10 * p;
}

/**
 * The largest step of the ladder below `step`.
 * @param {number} step
 */
function niceBelow(step) {
  const p = 10 ** Math.floor(Math.log10(step));
  for (const m of [...LADDER].reverse()) if (m * p < step * (1 - 1e-9)) return m * p;
  return 0.5 * p;
}

/**
 * The multiples of `step` in [lo, hi].
 * @param {number} lo
 * @param {number} hi
 * @param {number} step
 */
function multiples(lo, hi, step) {
  const out = [];
  for (let k = Math.ceil(lo / step - 1e-9); k * step <= hi + step * 1e-9; k++) out.push(Number((k * step).toPrecision(12)));
  return out;
}

/**
 * y range that always includes a minimum span. A symmetric one is ±(a step of the ladder), so
 * its ends and 0 are ticks whatever the data: ±(max × 1.1) put both ends between uPlot's steps
 * on a short chart, which then labelled only "0" (the errors chart's right axis at 1280 × 800
 * with yaw errors of 6 to 20°).
 * @param {number} minSpan
 * @param {boolean | undefined} symmetric
 * @returns {uPlot.Range.Function}
 */
function yRange(minSpan, symmetric) {
  return (u, lo, hi) => {
    if (lo === null || hi === null || !Number.isFinite(lo) || !Number.isFinite(hi)) {
      return symmetric ? [-niceCeil(minSpan), niceCeil(minSpan)] : [-minSpan, minSpan];
    }
    if (symmetric) {
      const m = niceCeil(Math.max(Math.abs(lo), Math.abs(hi), minSpan) * 1.05);
      return [-m, m];
    }
    const span = Math.max(hi - lo, minSpan);
    const mid = (hi + lo) / 2;
    return [mid - span * 0.55, mid + span * 0.55];
  };
}

/**
 * y ticks: a symmetric axis's ends and 0 (and its halves when the plot is tall enough); any
 * other axis uPlot's step, made smaller until at least two ticks fall inside.
 * @param {boolean | undefined} symmetric
 * @returns {uPlot.Axis.Splits}
 */
function ySplits(symmetric) {
  return (u, axisIdx, min, max, incr) => {
    if (symmetric) {
      const tall = u.bbox.height / uPlot.pxRatio >= HALF_TICKS_PX;
      return tall ? [min, min / 2, 0, max / 2, max] : [min, 0, max];
    }
    let step = incr > 0 ? incr : niceCeil((max - min) / 2);
    let out = multiples(min, max, step);
    while (out.length < 2 && step > 1e-12) {
      step = niceBelow(step);
      out = multiples(min, max, step);
    }
    return out;
  };
}

/** @type {{[unit: string]: number}} */
const MIN_SPAN = { m: 0.05, "°": 5, N: 1, "N·m": 0.1 };

/**
 * An answer's columns as samples (thrust_n a list per row), for TelemetryStore.
 * @param {HistoryAnswer} a
 * @returns {Sample[]}
 */
function samplesOf(a) {
  const cols = a.columns;
  const names = Object.keys(cols);
  return (cols.t ?? []).map((_, i) => /** @type {Sample} */ (Object.fromEntries(names.map((n) => [n, cols[n][i]]))));
}

export class Charts {
  /** @param {TelemetryStore} store */
  constructor(store) {
    this.store = store;
    this.windowS = 30;
    this.paused = false;
    /** @type {"live" | "replay"} */
    this.mode = "live";
    /** @type {Dive | null} the dive on show, once its overview arrived */
    this.dive = null;
    /** @type {string | null} the dive whose overview was asked for */
    this._diveAsked = null;
    /** @type {number | null} the replay position (dive time, s) */
    this.position = null;
    /** @type {Chart[]} */
    this.charts = [];
    this._lastDraw = 0;
    this._raf = 0;
    this._tEnd = 0;
    this._tMin = 0;
    this._hovered = 0; // charts under the mouse: their cursor is the pilot's, not the replay's
    // answers to requests made before a switch between live and replay (or, for the window of
    // the dive, before a later seek) are dropped
    this._modeGen = 0;
    this._fillGen = 0;
    this._historyBusy = false;
    addStylesheet("css/charts.css");
    this._buildHead();
    for (const def of DEFS) this._build(def);
    this._loop = this._loop.bind(this);
    this._raf = requestAnimationFrame(this._loop);
  }

  /** @param {string | number} seconds */
  setWindow(seconds) {
    const s = Number(seconds);
    if (!WINDOWS_S.includes(s)) return;
    const wider = s > this.windowS;
    this.windowS = s;
    this._lastDraw = 0;
    if (!wider) return;
    if (this.mode === "live") this.loadHistory();
    else if (this.position !== null) this.fillDiveWindow(this.position);
  }

  /** @param {boolean} p */
  setPaused(p) {
    this.paused = p;
    this._lastDraw = 0;
  }

  // ---- live and replay ----------------------------------------------------------------------

  /** Live: vehicle time, the station's history first (the store was cleared by the caller). */
  showLive() {
    if (this.mode !== "live") {
      this.mode = "live";
      this._modeGen++;
      this.dive = null;
      this._diveAsked = null;
      this.position = null;
      for (const c of this.charts) {
        c.cursorAt = null;
        c.u.setCursor({ left: -10, top: -10 });
      }
      this._renderHead();
    }
    this.loadHistory();
  }

  /**
   * Replay of `state.recording` at `state.time_s`: dive time, the whole dive in the whole charts.
   * @param {{recording?: string | null, time_s?: number | null}} state
   */
  showReplay(state) {
    const entering = this.mode !== "replay";
    if (entering) {
      this.mode = "replay";
      this._modeGen++;
      this._renderHead();
    }
    const rec = state.recording ?? null;
    if (rec !== null && rec !== this._diveAsked) {
      this._diveAsked = rec;
      this.dive = null;
      this.loadDive(rec);
    }
    if (typeof state.time_s === "number") {
      const first = entering || this.position === null;
      this.setPosition(state.time_s);
      if (first) this.fillDiveWindow(state.time_s);
    }
  }

  /** @param {number} timeS the replay position, dive time */
  setPosition(timeS) {
    this.position = timeS;
  }

  /** The station's last `windowS` of live telemetry before what the store holds. */
  async loadHistory() {
    const st = this.store;
    if (this.mode !== "live" || this._historyBusy) return;
    if (st.size && st.lastT() - st.firstT() >= this.windowS - 0.5) return; // the window is full
    this._historyBusy = true;
    const gen = this._modeGen;
    try {
      const a = /** @type {HistoryAnswer} */ (await request("GET", `/telemetry/history?seconds=${this.windowS}`));
      if (gen === this._modeGen) this._prepend(samplesOf(a));
    } catch { /* none yet, or not signed in: the charts fill as samples come */ } finally {
      this._historyBusy = false;
    }
  }

  /**
   * The window of the dive before `timeS` (after entering, a seek, a wider window), before the
   * samples of the replay the store holds.
   * @param {number} timeS dive time
   */
  async fillDiveWindow(timeS) {
    if (this.mode !== "replay" || !(timeS > 0)) return;
    const gen = this._modeGen;
    const fill = ++this._fillGen;
    const from = Math.max(0, timeS - this.windowS);
    const points = Math.max(2, Math.round((timeS - from) * HISTORY_HZ));
    try {
      const a = /** @type {HistoryAnswer} */ (await request("GET", `/replay/overview?from_s=${from}&to_s=${timeS}&points=${points}`));
      if (gen === this._modeGen && fill === this._fillGen) this._prepend(samplesOf(a));
    } catch { /* back to live meanwhile: nothing to fill */ }
  }

  /**
   * The whole dive for the whole charts, read through a store of its own (the same columns,
   * references and errors as the live charts).
   * @param {string} recording
   */
  async loadDive(recording) {
    const gen = this._modeGen;
    try {
      const a = /** @type {HistoryAnswer} */ (await request("GET", `/replay/overview?points=${OVERVIEW_POINTS}`));
      if (gen !== this._modeGen || a.recording !== recording) return;
      const rows = samplesOf(a);
      const st = new TelemetryStore(rows.length + 1);
      for (const s of rows) st.push(s);
      /** @type {Dive["data"]} */
      const data = {};
      for (const def of DEFS) {
        if (!def.whole) continue;
        data[def.id] = st.window(-Infinity, def.cols);
        if (def.wrap) unwrapAngles(data[def.id], def.wrap);
      }
      this.dive = { recording, duration: Number(a.duration_s) || 0, data };
      this._lastDraw = 0;
    } catch {
      this._diveAsked = null; // asked again with the next state
    }
  }

  /** @param {Sample[]} rows */
  _prepend(rows) {
    if (this.store.prepend(rows)) this._lastDraw = 0;
  }

  // ---- building -----------------------------------------------------------------------------

  _buildHead() {
    const h2 = document.querySelector(".charts-card .card-head h2");
    if (h2 instanceof HTMLElement) {
      h2.id = "charts-title";
      this._title = h2;
      this._base = el("span", { id: "charts-timebase", class: "charts-timebase small muted" });
      h2.after(this._base);
    }
    this._renderHead();
  }

  _renderHead() {
    const t = TITLES[this.mode];
    const box = document.getElementById("charts");
    if (box) setAttr(box, "data-mode", this.mode);
    if (this._title) setText(this._title, t.text);
    if (this._base) {
      setText(this._base, t.base);
      setAttr(this._base, "title", t.long);
    }
  }

  /** @param {ChartDef} def */
  _build(def) {
    const root = /** @type {HTMLElement} */ (document.getElementById(def.id)); // in index.html
    if (def.whole) root.classList.add("chart-whole");
    const chipBox = el("span", { class: "chart-chips" });
    const chips = def.series.map((s) => {
      const val = el("span", { class: def.compact ? "chip-val chip-val-compact mono" : "chip-val mono", text: "—" });
      const chip = el("span", { class: "chip", title: s.label },
        el("span", { class: "chip-swatch", style: `background:${s.stroke}` }), el("span", { class: "chip-label", text: s.label }), val);
      chipBox.append(chip);
      return val;
    });
    const png = el("button", { class: "chart-export-btn", id: `${def.id}-png`, type: "button", title: "Download this chart as a PNG image" }, "PNG");
    const csv = el("button", { class: "chart-export-btn", id: `${def.id}-csv`, type: "button", title: "Download the data of this chart as CSV" }, "CSV");
    const head = el("div", { class: "chart-head" }, el("span", { class: "chart-title", text: root.dataset.title || "" }), chipBox,
      el("span", { class: "chart-export" }, png, csv));
    const body = el("div", { class: "chart-body" });
    root.append(head, body);

    const self = this;
    /** @type {{chart?: Chart}} */
    const ref = {};
    /** @type {{[key: string]: uPlot.Scale}} */
    const scales = {
      x: { time: false, range: () => self._xRange(/** @type {Chart} */ (ref.chart)) },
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
        splits: ySplits(a.symmetric),
        // headings in the one heading format (000-359°), other angles with their degree sign,
        // the rest as plain numbers beside their unit
        values: (u, splits) => splits.map((v) => (def.wrap ? fmtHeading(v) : a.unit === "°" ? `${trimNum(v)}°` : trimNum(v))),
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
        setCursor: [(u) => {
          const left = u.cursor.left;
          if (left === undefined || left < 0) chart.cursorAt = null; // the replay's cursor is put back
          self._updateChips(chart, u.cursor.idx);
        }],
      },
    };
    /** @type {(number | null)[][]} */
    const empty = [[], ...def.cols.map(() => [])];
    const u = new uPlot(opts, /** @type {uPlot.AlignedData} */ (empty), body);
    /** @type {Chart} */
    const chart = { def, u, root, body, chips, data: empty, cursorAt: null };
    ref.chart = chart;
    this.charts.push(chart);
    u.over.addEventListener("mouseenter", () => { this._hovered++; });
    u.over.addEventListener("mouseleave", () => { this._hovered = Math.max(0, this._hovered - 1); this._lastDraw = 0; });
    png.addEventListener("click", () => this.exportPng(chart));
    csv.addEventListener("click", () => this.exportCsv(chart));

    const ro = new ResizeObserver(() => {
      const w = Math.floor(body.clientWidth);
      const h = Math.floor(body.clientHeight);
      if (w > 0 && h > 0) {
        u.setSize({ width: w, height: h });
        chart.cursorAt = null;
      }
    });
    ro.observe(body);
  }

  /**
   * @param {Chart} chart
   * @returns {uPlot.Range.MinMax}
   */
  _xRange(chart) {
    if (this._showsWholeDive(chart)) return [0, Math.max(/** @type {Dive} */ (this.dive).duration, 1e-3)];
    return [this._tMin, this._tMin + this.windowS];
  }

  /** @param {Chart} chart */
  _showsWholeDive(chart) {
    return this.mode === "replay" && !!chart.def.whole && this.dive !== null;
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
      setText(chart.chips[k], v === null || v === undefined ? "—"
        : heading ? fmtHeading(v) : fmtQty(v, chart.def.compact ? 0 : s.digits, s.unit));
    });
  }

  // ---- drawing ------------------------------------------------------------------------------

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
    if (store.size) {
      this._tEnd = store.lastT();
      // Scroll once the history is longer than the window; until then fill it from the left.
      this._tMin = Math.max(this._tEnd - this.windowS, store.firstT());
    }
    for (const chart of this.charts) {
      if (this._showsWholeDive(chart)) {
        this._drawWholeDive(chart);
        continue;
      }
      if (!store.size) continue;
      const width = Math.max(100, chart.body.clientWidth);
      const estCount = this.windowS * Math.max(20, store.rxHz || 20);
      const stride = Math.max(1, Math.floor(estCount / (1.5 * width)));
      const data = store.window(this._tMin, chart.def.cols, stride);
      if (chart.def.wrap) unwrapAngles(data, chart.def.wrap);
      chart.data = data;
      chart.u.setData(/** @type {uPlot.AlignedData} */ (data), true);
      if (chart.u.cursor.idx === null || chart.u.cursor.idx === undefined) this._updateChips(chart, null);
    }
  }

  /**
   * The whole dive, set once; the cursor moved to the replay position (unless the pilot's mouse
   * is over a chart: the charts' cursors then follow it, and come back here when it leaves).
   * @param {Chart} chart
   */
  _drawWholeDive(chart) {
    const data = /** @type {Dive} */ (this.dive).data[chart.def.id];
    if (chart.data !== data) {
      chart.data = data;
      chart.u.setData(/** @type {uPlot.AlignedData} */ (data), true);
      chart.cursorAt = null;
    }
    const pos = this.position;
    if (pos === null || this._hovered > 0 || chart.cursorAt === pos) return;
    chart.u.setCursor({ left: chart.u.valToPos(pos, "x"), top: -1000 });
    chart.cursorAt = pos;
  }

  // ---- exports ------------------------------------------------------------------------------

  /**
   * The chart's data as CSV: a header naming each series and its unit, then one row per point
   * the chart holds (headings as 0-360°, the chart draws them unwrapped).
   * @param {Chart} chart
   */
  csv(chart) {
    const d = chart.data;
    const time = `${TITLES[this.mode].base} (s)`;
    const head = [time, ...chart.def.series.map((s) => `${s.name ?? s.label} (${s.unit})`)];
    const lines = [head.join(",")];
    for (let i = 0; i < d[0].length; i++) {
      const row = [String(d[0][i])];
      chart.def.series.forEach((s, k) => {
        const v = d[k + 1][i];
        row.push(v === null || v === undefined ? "" : String(chart.def.wrap?.[k] ? wrap360(v) : v));
      });
      lines.push(row.join(","));
    }
    return `${lines.join("\n")}\n`;
  }

  /** @param {Chart} chart */
  exportCsv(chart) {
    download(new Blob([this.csv(chart)], { type: "text/csv;charset=utf-8" }), this._fileName(chart, "csv"));
  }

  /**
   * The chart as a PNG: uPlot's canvas (plot and axes) under a band with the chart's title and
   * its legend (each series's colour, name and the value shown), the replay cursor drawn in.
   * @param {Chart} chart
   * @returns {Promise<Blob>}
   */
  pngBlob(chart) {
    const src = chart.u.ctx.canvas;
    const pr = uPlot.pxRatio;
    const headH = Math.round(EXPORT_HEAD_PX * pr);
    const out = document.createElement("canvas");
    out.width = src.width;
    out.height = src.height + headH;
    const g = /** @type {CanvasRenderingContext2D} */ (out.getContext("2d"));
    const card = chart.root.closest(".card");
    const bg = card ? getComputedStyle(card).backgroundColor : "";
    g.fillStyle = bg && bg !== "rgba(0, 0, 0, 0)" ? bg : "#111823";
    g.fillRect(0, 0, out.width, out.height);
    g.textBaseline = "middle";
    const y = headH / 2;
    let x = 6 * pr;
    g.font = `600 ${11 * pr}px system-ui, sans-serif`;
    g.fillStyle = C.axis;
    const title = `${chart.root.dataset.title || ""}${this.mode === "replay" ? " · replay" : ""}`;
    g.fillText(title, x, y);
    x += g.measureText(title).width + 12 * pr;
    g.font = `${11 * pr}px system-ui, sans-serif`;
    chart.def.series.forEach((s, k) => {
      g.fillStyle = s.stroke;
      g.fillRect(Math.round(x), Math.round(y - 4 * pr), Math.round(10 * pr), Math.round(8 * pr));
      x = Math.round(x) + Math.round(14 * pr);
      const text = `${s.label} ${chart.chips[k].textContent ?? ""}`;
      g.fillStyle = C.meas;
      g.fillText(text, x, y);
      x += g.measureText(text).width + 10 * pr;
    });
    g.drawImage(src, 0, headH);
    if (this._showsWholeDive(chart) && this.position !== null) {
      const b = chart.u.bbox;
      const px = chart.u.valToPos(this.position, "x", true);
      g.strokeStyle = C.replay;
      g.lineWidth = 2 * pr;
      g.beginPath();
      g.moveTo(px, headH + b.top);
      g.lineTo(px, headH + b.top + b.height);
      g.stroke();
    }
    return new Promise((resolve, reject) => out.toBlob((blob) => (blob ? resolve(blob) : reject(new Error("no PNG"))), "image/png"));
  }

  /** @param {Chart} chart */
  async exportPng(chart) {
    download(await this.pngBlob(chart), this._fileName(chart, "png"));
  }

  /**
   * @param {Chart} chart
   * @param {string} ext
   */
  _fileName(chart, ext) {
    const what = chart.def.id.replace(/^chart-/, "");
    const where = this.mode === "replay" ? `replay-${this.dive?.recording ?? this._diveAsked ?? "dive"}` : "live";
    return `${what}-${where}.${ext}`;
  }
}

/**
 * Save a blob as a file, the way a download link does.
 * @param {Blob} blob
 * @param {string} name
 */
function download(blob, name) {
  const url = URL.createObjectURL(blob);
  const a = el("a", { href: url, download: name, hidden: true });
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10_000);
}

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
