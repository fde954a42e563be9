// @ts-check
// The pilot's instruments, drawn in SVG: vertical depth gauge, heading compass, attitude indicator.

import { svg, wrap180, clamp } from "./dom.js";
import { fmtHeading } from "./format.js";

const NICE_RANGES = [0.5, 1, 1.5, 2, 3, 5, 10, 20, 30, 50, 100, 200, 300, 500, 1000, 2000, 5000, 10000];

/** @param {number} range */
function niceStep(range) {
  const raw = range / 5;
  const p = 10 ** Math.floor(Math.log10(raw));
  for (const m of [1, 2, 2.5, 5, 10]) if (m * p >= raw) return m * p;
  return 10 * p;
}

/**
 * @param {number} v
 * @param {number} step
 */
function fmtDepthLabel(v, step) {
  return step < 0.1 ? v.toFixed(2) : step < 1 ? v.toFixed(1) : v.toFixed(0);
}

/**
 * Map a client (mouse) point into an SVG's user coordinates.
 * @param {SVGSVGElement} el
 * @param {number} clientX
 * @param {number} clientY
 */
function svgPoint(el, clientX, clientY) {
  const pt = el.createSVGPoint();
  pt.x = clientX;
  pt.y = clientY;
  const m = el.getScreenCTM();
  return m ? pt.matrixTransform(m.inverse()) : { x: 0, y: 0 };
}

// ---------------------------------------------------------------------------------------------

export class DepthGauge {
  /**
   * @param {SVGSVGElement} root
   * @param {(depth_m:number)=>void} onPick called with the clicked depth
   */
  constructor(root, onPick) {
    this.root = root;
    this.onPick = onPick;
    this.maxDepth = 100;
    this.floorDepth = NaN; // sea/pool floor, when the station knows it
    this.rangeMode = "auto";
    this.range = 1;
    this.depth = NaN;
    this.target = NaN;
    this.top = 10;
    this.bottom = 330;
    this.x0 = 40;
    this.x1 = 62;
    // the parts _build() draws
    /** @type {SVGRectElement} */
    this.fill;
    /** @type {SVGGElement} */
    this.floor;
    /** @type {SVGGElement} */
    this.ticks;
    /** @type {SVGGElement} */
    this.targetG;
    /** @type {SVGGElement} */
    this.pointer;
    /** @type {SVGGElement} */
    this.hoverG;
    this._build();
    root.addEventListener("click", (e) => {
      const d = this._depthAt(e);
      if (d !== null) this.onPick(d);
    });
    root.addEventListener("mousemove", (e) => this._hover(this._depthAt(e)));
    root.addEventListener("mouseleave", () => this._hover(null));
  }

  _build() {
    const r = this.root;
    r.replaceChildren();
    const defs = svg("defs", {},
      svg("linearGradient", { id: "dg-water", x1: 0, y1: 0, x2: 0, y2: 1 },
        svg("stop", { offset: "0%", "stop-color": "#38bdf8", "stop-opacity": 0.85 }),
        svg("stop", { offset: "100%", "stop-color": "#1e3a8a", "stop-opacity": 0.95 })));
    r.append(defs);
    // Surface label and bar.
    r.append(svg("rect", { x: this.x0, y: this.top, width: this.x1 - this.x0, height: this.bottom - this.top, rx: 3, class: "dg-track" }));
    this.fill = svg("rect", { x: this.x0 + 1, y: this.top, width: this.x1 - this.x0 - 2, height: 0, rx: 2, fill: "url(#dg-water)" });
    r.append(this.fill);
    defs.append(svg("pattern", { id: "dg-floor", width: 6, height: 6, patternUnits: "userSpaceOnUse", patternTransform: "rotate(45)" },
      svg("rect", { width: 6, height: 6, fill: "#3b2a1a" }), svg("line", { x1: 0, y1: 0, x2: 0, y2: 6, stroke: "#7c5a36", "stroke-width": 2 })));
    this.floor = svg("g", { class: "dg-floor", visibility: "hidden" },
      svg("rect", { x: this.x0 + 1, y: 0, width: this.x1 - this.x0 - 2, height: 0, fill: "url(#dg-floor)" }),
      svg("line", { x1: this.x0 - 3, x2: this.x1 + 3, y1: 0, y2: 0 }));
    r.append(this.floor);
    this.ticks = svg("g", { class: "dg-ticks" });
    r.append(this.ticks);
    // Target: dashed line across, cyan bug on the left.
    this.targetG = svg("g", { class: "dg-target", visibility: "hidden" },
      svg("line", { x1: this.x0 - 4, x2: this.x1 + 4, y1: 0, y2: 0 }),
      svg("path", { d: `M ${this.x0 - 12} -6 L ${this.x0 - 3} 0 L ${this.x0 - 12} 6 Z` }));
    r.append(this.targetG);
    // Measured depth: white pointer on the right.
    this.pointer = svg("g", { class: "dg-pointer", visibility: "hidden" },
      svg("line", { x1: this.x0, x2: this.x1, y1: 0, y2: 0 }),
      svg("path", { d: `M ${this.x1 + 2} 0 L ${this.x1 + 12} -6 L ${this.x1 + 12} 6 Z` }));
    r.append(this.pointer);
    // Hover preview.
    this.hoverG = svg("g", { class: "dg-hover", visibility: "hidden" },
      svg("line", { x1: this.x0 - 2, x2: this.x1 + 2, y1: 0, y2: 0 }),
      svg("text", { x: this.x1 + 14, y: 3, "text-anchor": "start" }));
    r.append(this.hoverG);
    // Invisible hit area over the whole scale so clicks near the bar count.
    r.append(svg("rect", { x: 0, y: this.top - 6, width: 96, height: this.bottom - this.top + 12, fill: "transparent", class: "dg-hit" }));
    this._drawTicks();
  }

  /** @param {number} m */
  setMaxDepth(m) {
    if (Number.isFinite(m) && m > 0 && m !== this.maxDepth) {
      this.maxDepth = m;
      this._recomputeRange(true);
    }
  }

  /**
   * Floor depth in m (NaN/null: unknown); drawn as the bottom and kept in the auto range.
   * @param {number} m
   */
  setFloorDepth(m) {
    const v = Number.isFinite(m) && m > 0 ? m : NaN;
    if (v === this.floorDepth || (Number.isNaN(v) && Number.isNaN(this.floorDepth))) return;
    this.floorDepth = v;
    this._recomputeRange(true);
  }

  /**
   * "auto", "max" or a number of metres.
   * @param {string} mode
   */
  setRangeMode(mode) {
    this.rangeMode = mode;
    this._recomputeRange(true);
  }

  _recomputeRange(force = false) {
    let range;
    if (this.rangeMode === "max") range = this.maxDepth;
    else if (this.rangeMode !== "auto") range = Math.min(Number(this.rangeMode), this.maxDepth);
    else {
      const deepest = Math.max(Number.isFinite(this.depth) ? this.depth : 0, Number.isFinite(this.target) ? this.target : 0);
      const floor = Number.isFinite(this.floorDepth) ? this.floorDepth * 1.05 : 0;
      const need = Math.max(deepest * 1.25, floor);
      // Grow at once; shrink only when well inside the smaller range (no flapping).
      if (!force && need <= this.range && need > this.range * 0.4) return;
      range = NICE_RANGES.find((v) => v >= Math.max(need, 1)) ?? this.maxDepth;
      range = Math.min(range, this.maxDepth);
    }
    if (force || range !== this.range) {
      this.range = range;
      this._drawTicks();
      this._place();
    }
  }

  /** @param {number} d */
  _y(d) {
    return this.top + (clamp(d, 0, this.range) / this.range) * (this.bottom - this.top);
  }

  _drawTicks() {
    const g = this.ticks;
    g.replaceChildren();
    const step = niceStep(this.range);
    const minor = step / 5;
    for (let v = 0; v <= this.range + 1e-9; v += minor) {
      const y = this._y(v);
      const major = Math.abs(v / step - Math.round(v / step)) < 1e-6;
      g.append(svg("line", { x1: this.x0 - (major ? 8 : 4), x2: this.x0, y1: y, y2: y, class: major ? "tick-major" : "tick-minor" }));
      if (major) g.append(svg("text", { x: this.x0 - 10, y: y + 3.5, "text-anchor": "end", text: fmtDepthLabel(v, step) }));
    }
    this.root.dataset.range = String(this.range);
  }

  /** @param {MouseEvent} e */
  _depthAt(e) {
    const p = svgPoint(this.root, e.clientX, e.clientY);
    if (p.y < this.top - 6 || p.y > this.bottom + 6) return null;
    const d = clamp(((p.y - this.top) / (this.bottom - this.top)) * this.range, 0, Math.min(this.range, this.maxDepth));
    const res = this.range <= 2 ? 0.01 : this.range <= 20 ? 0.1 : 1;
    return Math.round(d / res) * res;
  }

  /** @param {number | null} d */
  _hover(d) {
    if (d === null) {
      this.hoverG.setAttribute("visibility", "hidden");
      return;
    }
    this.hoverG.setAttribute("visibility", "visible");
    this.hoverG.setAttribute("transform", `translate(0 ${this._y(d)})`);
    const digits = this.range <= 2 ? 2 : this.range <= 20 ? 1 : 0;
    /** @type {SVGTextElement} */ (this.hoverG.querySelector("text")).textContent = `${d.toFixed(digits)} m`;
  }

  /**
   * @param {number} depth measured depth (m; NaN: unknown)
   * @param {number} target its reference (m; NaN: none)
   */
  update(depth, target) {
    this.depth = depth;
    this.target = target;
    this._recomputeRange();
    this._place();
  }

  _place() {
    if (Number.isFinite(this.floorDepth) && this.floorDepth < this.range) {
      const y = this._y(this.floorDepth);
      this.floor.setAttribute("visibility", "visible");
      const rect = /** @type {SVGRectElement} */ (this.floor.querySelector("rect"));
      rect.setAttribute("y", String(y));
      rect.setAttribute("height", String(Math.max(0, this.bottom - y)));
      const line = /** @type {SVGLineElement} */ (this.floor.querySelector("line"));
      line.setAttribute("y1", String(y));
      line.setAttribute("y2", String(y));
    } else {
      this.floor.setAttribute("visibility", "hidden");
    }
    if (Number.isFinite(this.depth)) {
      const y = this._y(this.depth);
      this.pointer.setAttribute("visibility", "visible");
      this.pointer.setAttribute("transform", `translate(0 ${y})`);
      this.fill.setAttribute("height", String(Math.max(0, y - this.top)));
      this.pointer.classList.toggle("off-scale", this.depth > this.range || this.depth < 0);
    } else {
      this.pointer.setAttribute("visibility", "hidden");
      this.fill.setAttribute("height", "0");
    }
    if (Number.isFinite(this.target)) {
      this.targetG.setAttribute("visibility", "visible");
      this.targetG.setAttribute("transform", `translate(0 ${this._y(this.target)})`);
    } else {
      this.targetG.setAttribute("visibility", "hidden");
    }
  }
}

// ---------------------------------------------------------------------------------------------

export class Compass {
  /**
   * @param {SVGSVGElement} root
   * @param {(yaw_deg:number)=>void} onPick called with the clicked heading in (-180, 180]
   */
  constructor(root, onPick) {
    this.root = root;
    this.onPick = onPick;
    this.heading = NaN;
    this.target = NaN;
    this.rate = 0;
    this.cx = 100;
    this.cy = 100;
    this.R = 84;
    // the parts _build() draws
    /** @type {SVGGElement} */
    this.card;
    /** @type {SVGPathElement} */
    this.bug;
    /** @type {SVGPathElement} */
    this.trend;
    /** @type {SVGTextElement} */
    this.readout;
    /** @type {SVGLineElement} */
    this.hoverLine;
    this._build();
    root.addEventListener("click", (e) => {
      const h = this._headingAt(e);
      if (h !== null) this.onPick(h);
    });
    root.addEventListener("mousemove", (e) => this._hover(this._headingAt(e)));
    root.addEventListener("mouseleave", () => this._hover(null));
  }

  _build() {
    const { cx, cy, R } = this;
    const r = this.root;
    r.replaceChildren();
    r.append(svg("circle", { cx, cy, r: R + 12, class: "cp-bezel" }));
    r.append(svg("circle", { cx, cy, r: R, class: "cp-face" }));
    // Rotating card.
    this.card = svg("g", { class: "cp-card" });
    for (let a = 0; a < 360; a += 5) {
      const major = a % 30 === 0;
      const mid = a % 10 === 0;
      const len = major ? 10 : mid ? 7 : 4;
      const rad = (a * Math.PI) / 180;
      const sx = Math.sin(rad), sy = -Math.cos(rad);
      this.card.append(svg("line", {
        x1: cx + sx * R, y1: cy + sy * R, x2: cx + sx * (R - len), y2: cy + sy * (R - len),
        class: major ? "tick-major" : "tick-minor",
      }));
      if (major) {
        const lbl = /** @type {{[deg: number]: string}} */ ({ 0: "N", 90: "E", 180: "S", 270: "W" })[a] ?? String(a / 10);
        const tr = R - 22;
        this.card.append(svg("text", {
          x: cx + sx * tr, y: cy + sy * tr + 4, "text-anchor": "middle",
          transform: `rotate(${a} ${cx + sx * tr} ${cy + sy * tr})`,
          class: a % 90 === 0 ? "cp-cardinal" : "cp-num", text: lbl,
        }));
      }
    }
    // Target bug on the card (rotates with it).
    this.bug = svg("path", { class: "cp-bug", visibility: "hidden", d: `M ${cx - 7} ${cy - R - 1} L ${cx - 7} ${cy - R + 8} L ${cx} ${cy - R + 3} L ${cx + 7} ${cy - R + 8} L ${cx + 7} ${cy - R - 1} Z` });
    this.card.append(this.bug);
    r.append(this.card);
    // Turn-rate trend arc (heading in 6 s at the current rate).
    this.trend = svg("path", { class: "cp-trend" });
    r.append(this.trend);
    // Fixed lubber line and vehicle symbol.
    r.append(svg("path", { class: "cp-lubber", d: `M ${cx} ${cy - R + 14} L ${cx - 7} ${cy - R - 6} L ${cx + 7} ${cy - R - 6} Z` }));
    r.append(svg("path", { class: "cp-vehicle", d: `M ${cx} ${cy - 18} L ${cx + 9} ${cy + 10} L ${cx} ${cy + 5} L ${cx - 9} ${cy + 10} Z` }));
    this.readout = svg("text", { x: cx, y: cy + 34, "text-anchor": "middle", class: "cp-readout", text: "—" });
    r.append(this.readout);
    this.hoverLine = svg("line", { class: "cp-hover", x1: cx, y1: cy, x2: cx, y2: cy - R, visibility: "hidden" });
    r.append(this.hoverLine);
  }

  /** @param {MouseEvent} e */
  _headingAt(e) {
    if (!Number.isFinite(this.heading)) return null;
    const p = svgPoint(this.root, e.clientX, e.clientY);
    const dx = p.x - this.cx, dy = p.y - this.cy;
    const dist = Math.hypot(dx, dy);
    if (dist < 25 || dist > this.R + 14) return null;
    const rel = (Math.atan2(dx, -dy) * 180) / Math.PI;
    return wrap180(Math.round(this.heading + rel));
  }

  /** @param {number | null} h */
  _hover(h) {
    if (h === null) {
      this.hoverLine.setAttribute("visibility", "hidden");
      return;
    }
    this.hoverLine.setAttribute("visibility", "visible");
    this.hoverLine.setAttribute("transform", `rotate(${h - this.heading} ${this.cx} ${this.cy})`);
  }

  /**
   * @param {number} heading (deg; NaN: unknown)
   * @param {number} target its reference (deg; NaN: none)
   * @param {number} rateDps
   */
  update(heading, target, rateDps) {
    this.heading = heading;
    this.target = target;
    const { cx, cy, R } = this;
    if (!Number.isFinite(heading)) {
      this.readout.textContent = "—";
      return;
    }
    this.card.setAttribute("transform", `rotate(${-heading} ${cx} ${cy})`);
    this.readout.textContent = fmtHeading(heading);
    if (Number.isFinite(target)) {
      this.bug.setAttribute("visibility", "visible");
      this.bug.setAttribute("transform", `rotate(${target} ${cx} ${cy})`);
    } else {
      this.bug.setAttribute("visibility", "hidden");
    }
    const sweep = clamp((rateDps || 0) * 6, -170, 170);
    if (Math.abs(sweep) < 1) {
      this.trend.setAttribute("d", "");
    } else {
      const rr = R + 6;
      const a = (sweep * Math.PI) / 180;
      const x = cx + rr * Math.sin(a), y = cy - rr * Math.cos(a);
      this.trend.setAttribute("d", `M ${cx} ${cy - rr} A ${rr} ${rr} 0 ${Math.abs(sweep) > 180 ? 1 : 0} ${sweep > 0 ? 1 : 0} ${x} ${y}`);
    }
  }
}

// ---------------------------------------------------------------------------------------------

export class AttitudeIndicator {
  /** @param {SVGSVGElement} root */
  constructor(root) {
    this.root = root;
    this.W = 200;
    this.H = 150;
    this.pxPerDeg = 2.4;
    // what _build() draws and where
    /** @type {number} */
    this.cx;
    /** @type {number} */
    this.cy;
    /** @type {SVGGElement} */
    this.horizon;
    /** @type {SVGPathElement} */
    this.rollPtr;
    this._build();
  }

  _build() {
    const { W, H } = this;
    const cx = W / 2, cy = H / 2 + 6;
    this.cx = cx;
    this.cy = cy;
    const r = this.root;
    r.replaceChildren();
    const clipId = "att-clip";
    r.append(svg("defs", {}, svg("clipPath", { id: clipId }, svg("rect", { x: 4, y: 4, width: W - 8, height: H - 8, rx: 10 }))));
    const clipped = svg("g", { "clip-path": `url(#${clipId})` });
    this.horizon = svg("g", {});
    this.horizon.append(svg("rect", { x: -400, y: -800, width: 800, height: 800, class: "att-sky", transform: `translate(${cx} ${cy})` }));
    this.horizon.append(svg("rect", { x: -400, y: 0, width: 800, height: 800, class: "att-ground", transform: `translate(${cx} ${cy})` }));
    this.horizon.append(svg("line", { x1: cx - 400, x2: cx + 400, y1: cy, y2: cy, class: "att-horizon" }));
    for (let p = -40; p <= 40; p += 5) {
      if (p === 0) continue;
      const y = cy - p * this.pxPerDeg;
      const w = p % 10 === 0 ? 26 : 12;
      this.horizon.append(svg("line", { x1: cx - w, x2: cx + w, y1: y, y2: y, class: "att-ladder" }));
      if (p % 10 === 0) {
        this.horizon.append(svg("text", { x: cx - w - 4, y: y + 3, "text-anchor": "end", class: "att-ladder-txt", text: Math.abs(p) }));
        this.horizon.append(svg("text", { x: cx + w + 4, y: y + 3, "text-anchor": "start", class: "att-ladder-txt", text: Math.abs(p) }));
      }
    }
    clipped.append(this.horizon);
    // Roll scale (fixed) and roll pointer (rotates).
    const rr = 62;
    const scale = svg("g", { class: "att-rollscale" });
    for (const a of [-60, -45, -30, -20, -10, 0, 10, 20, 30, 45, 60]) {
      const rad = (a * Math.PI) / 180;
      const len = a % 30 === 0 ? 9 : 5;
      scale.append(svg("line", {
        x1: cx + rr * Math.sin(rad), y1: cy - rr * Math.cos(rad),
        x2: cx + (rr + len) * Math.sin(rad), y2: cy - (rr + len) * Math.cos(rad),
      }));
    }
    scale.append(svg("path", { d: `M ${cx + rr * Math.sin(-Math.PI / 3)} ${cy - rr * Math.cos(-Math.PI / 3)} A ${rr} ${rr} 0 0 1 ${cx + rr * Math.sin(Math.PI / 3)} ${cy - rr * Math.cos(Math.PI / 3)}`, fill: "none" }));
    clipped.append(scale);
    this.rollPtr = svg("path", { class: "att-rollptr", d: `M ${cx} ${cy - rr + 1} L ${cx - 6} ${cy - rr + 11} L ${cx + 6} ${cy - rr + 11} Z` });
    clipped.append(this.rollPtr);
    // Fixed vehicle symbol.
    clipped.append(svg("path", { class: "att-symbol", d: `M ${cx - 44} ${cy} L ${cx - 16} ${cy} L ${cx - 8} ${cy + 8} L ${cx} ${cy} L ${cx + 8} ${cy + 8} L ${cx + 16} ${cy} L ${cx + 44} ${cy}` }));
    clipped.append(svg("circle", { cx, cy, r: 2.5, class: "att-dot" }));
    r.append(clipped);
    r.append(svg("rect", { x: 4, y: 4, width: W - 8, height: H - 8, rx: 10, class: "att-frame" }));
  }

  /**
   * @param {number} rollDeg
   * @param {number} pitchDeg
   */
  update(rollDeg, pitchDeg) {
    const roll = Number.isFinite(rollDeg) ? rollDeg : 0;
    const pitch = Number.isFinite(pitchDeg) ? clamp(pitchDeg, -45, 45) : 0;
    const { cx, cy } = this;
    this.horizon.setAttribute("transform", `rotate(${-roll} ${cx} ${cy}) translate(0 ${pitch * this.pxPerDeg})`);
    this.rollPtr.setAttribute("transform", `rotate(${-roll} ${cx} ${cy})`);
  }
}
