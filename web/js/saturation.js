// @ts-check
// The paper's saturation-based control law (its Figure 5) and a canvas plot of it.
//
//   u(h) = b · |h|^μ · sign(h)     if |h| > d
//   u(h) = b · d^(μ−1) · h         if |h| ≤ d          (continuous at |h| = d)
//   d = ∞ (null)  →  u(h) = b · h  (the linear PD law)
//
// The station's law is gcs/control/saturation.py; satLaw is tested against values it wrote
// (web/tests/golden.json, from tests/write_golden.py).

import { fitCanvas } from "./dom.js";

/** One term's gains: b, d (null for ∞) and μ. */
/** @typedef {{b: number, d: number | null, mu: number}} Law */

/**
 * u(h; b, d, μ) with d = null (or Infinity) for ∞; the gains' ranges are the station's.
 * @param {number} h
 * @param {number} b
 * @param {number | null | undefined} d
 * @param {number} mu
 */
export function satLaw(h, b, d, mu) {
  if (d === null || d === undefined || d === Infinity) return b * h;
  const a = Math.abs(h);
  if (a > d) return b * a ** mu * Math.sign(h);
  return b * d ** (mu - 1) * h;
}

/**
 * @param {number} lo
 * @param {number} hi
 * @param {number} [n]
 * @returns {number[]}
 */
function niceTicks(lo, hi, n = 4) {
  const span = hi - lo;
  if (!(span > 0)) return [lo];
  const raw = span / n;
  const p = 10 ** Math.floor(Math.log10(raw));
  const step = [1, 2, 2.5, 5, 10].map((m) => m * p).find((s) => s >= raw) ?? 10 * p;
  const out = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) out.push(Math.abs(v) < step * 1e-9 ? 0 : v);
  return out;
}

/** @param {number} v */
function fmtTick(v) {
  const a = Math.abs(v);
  if (a === 0) return "0";
  if (a >= 100) return v.toFixed(0);
  if (a >= 1) return String(+v.toFixed(2));
  return String(+v.toPrecision(2));
}

/**
 * Plot of u(h) over h ∈ [−hMax, hMax] for the law being edited, with the linear region |h| ≤ d
 * shaded, the applied (server) law dashed behind it, and an optional live operating point.
 */
export class SaturationPlot {
  /**
   * @param {HTMLCanvasElement} canvas
   * @param {{hLabel:string, uLabel:string, hRange:number}} opts  hRange: default half-width of h
   */
  constructor(canvas, opts) {
    this.canvas = canvas;
    this.opts = opts;
    /** @type {Law | null} */
    this.edit = null; // {b, d, mu}
    /** @type {Law | null} */
    this.applied = null;
    this.valid = false;
    this.live = NaN;
    this._pending = false;
    new ResizeObserver(() => this.draw()).observe(canvas);
  }

  /** The law being edited (drawn only when `valid`: its gains are within the station's
   * ranges) and the one in force.
   * @param {Law | null} edit
   * @param {Law | null} applied
   * @param {boolean} [valid] */
  set(edit, applied, valid = true) {
    this.edit = edit;
    this.applied = applied;
    this.valid = valid;
    const c = this.canvas;
    if (edit) {
      c.dataset.b = String(edit.b);
      c.dataset.d = edit.d === null ? "inf" : String(edit.d);
      c.dataset.mu = String(edit.mu);
    }
    this.request();
  }

  /**
   * @param {string} hLabel
   * @param {string} uLabel
   */
  setLabels(hLabel, uLabel) {
    this.opts = { ...this.opts, hLabel, uLabel };
    this.request();
  }

  /** @param {number} h */
  setLive(h) {
    this.live = h;
    this.request();
  }

  request() {
    if (this._pending) return;
    this._pending = true;
    requestAnimationFrame(() => {
      this._pending = false;
      this.draw();
    });
  }

  _hMax() {
    const e = this.edit;
    let hMax = this.opts.hRange;
    if (e && Number.isFinite(e.d) && e.d !== null && e.d > 0) hMax = Math.max(hMax, e.d * 1.6);
    return hMax;
  }

  draw() {
    const canvas = this.canvas;
    if (!canvas.isConnected || canvas.clientWidth === 0) return;
    const { ctx, w, h } = fitCanvas(canvas);
    ctx.clearRect(0, 0, w, h);
    const padL = 40, padR = 8, padT = 8, padB = 18;
    const pw = w - padL - padR, ph = h - padT - padB;
    const e = this.edit;
    const valid = !!e && this.valid && Number.isFinite(e.b) && Number.isFinite(e.mu) &&
      (e.d === null || Number.isFinite(e.d));
    const hMax = this._hMax();
    /** @type {Law[]} */
    const laws = [];
    if (valid) laws.push(e);
    const a = this.applied;
    if (a && Number.isFinite(a.b)) laws.push(a);
    let uMax = 0;
    for (const L of laws) uMax = Math.max(uMax, Math.abs(satLaw(hMax, L.b, L.d, L.mu)));
    if (!(uMax > 0)) uMax = 1;
    uMax *= 1.08;
    /** @param {number} x */
    const X = (x) => padL + ((x + hMax) / (2 * hMax)) * pw;
    /** @param {number} u */
    const Y = (u) => padT + ((uMax - u) / (2 * uMax)) * ph;

    // Linear region |h| ≤ d.
    if (valid && e.d !== null) {
      const d = Math.min(e.d, hMax);
      ctx.fillStyle = "rgba(34, 211, 238, 0.10)";
      ctx.fillRect(X(-d), padT, X(d) - X(-d), ph);
      ctx.strokeStyle = "rgba(34, 211, 238, 0.45)";
      ctx.setLineDash([3, 3]);
      ctx.lineWidth = 1;
      for (const x of [-d, d]) {
        ctx.beginPath();
        ctx.moveTo(Math.round(X(x)) + 0.5, padT);
        ctx.lineTo(Math.round(X(x)) + 0.5, padT + ph);
        ctx.stroke();
      }
      ctx.setLineDash([]);
    }

    // Grid and axes.
    ctx.font = "10px system-ui, sans-serif";
    ctx.fillStyle = "#8b9bb0";
    ctx.strokeStyle = "rgba(148,163,184,0.12)";
    ctx.lineWidth = 1;
    ctx.textAlign = "center";
    ctx.textBaseline = "top";
    for (const t of niceTicks(-hMax, hMax)) {
      const x = Math.round(X(t)) + 0.5;
      ctx.beginPath(); ctx.moveTo(x, padT); ctx.lineTo(x, padT + ph); ctx.stroke();
      ctx.fillText(fmtTick(t), x, padT + ph + 3);
    }
    ctx.textAlign = "right";
    ctx.textBaseline = "middle";
    for (const t of niceTicks(-uMax, uMax)) {
      const y = Math.round(Y(t)) + 0.5;
      ctx.beginPath(); ctx.moveTo(padL, y); ctx.lineTo(padL + pw, y); ctx.stroke();
      ctx.fillText(fmtTick(t), padL - 4, y);
    }
    ctx.strokeStyle = "rgba(148,163,184,0.35)";
    ctx.beginPath();
    ctx.moveTo(X(0) + 0.5, padT); ctx.lineTo(X(0) + 0.5, padT + ph);
    ctx.moveTo(padL, Y(0) + 0.5); ctx.lineTo(padL + pw, Y(0) + 0.5);
    ctx.stroke();
    ctx.textAlign = "left";
    ctx.textBaseline = "top";
    ctx.fillText(this.opts.uLabel, padL + 4, padT + 1);
    ctx.textAlign = "right";
    ctx.textBaseline = "bottom";
    ctx.fillText(this.opts.hLabel, padL + pw - 2, Y(0) - 2);

    /**
     * @param {Law} L
     * @param {string} style
     * @param {number} width
     * @param {number[]} dash
     */
    const curve = (L, style, width, dash) => {
      ctx.strokeStyle = style;
      ctx.lineWidth = width;
      ctx.setLineDash(dash);
      ctx.beginPath();
      const n = Math.max(60, Math.round(pw));
      for (let i = 0; i <= n; i++) {
        const x = -hMax + (2 * hMax * i) / n;
        const px = X(x), py = Y(satLaw(x, L.b, L.d, L.mu));
        if (i === 0) ctx.moveTo(px, py); else ctx.lineTo(px, py);
      }
      ctx.stroke();
      ctx.setLineDash([]);
    };
    if (a && Number.isFinite(a.b)) curve(a, "rgba(203,213,225,0.45)", 1.2, [4, 3]);
    if (valid) {
      curve(e, "#f59e0b", 2, []);
      if (Number.isFinite(this.live)) {
        const hx = Math.max(-hMax, Math.min(hMax, this.live));
        ctx.fillStyle = "#e8edf3";
        ctx.beginPath();
        ctx.arc(X(hx), Y(satLaw(hx, e.b, e.d, e.mu)), 3.5, 0, Math.PI * 2);
        ctx.fill();
      }
    } else {
      ctx.fillStyle = "#f87171";
      ctx.textAlign = "center";
      ctx.textBaseline = "middle";
      ctx.fillText("invalid gains", padL + pw / 2, padT + ph / 2);
    }
  }
}
