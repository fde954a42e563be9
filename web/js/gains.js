// Gain editor for the saturation-based PD+ depth and yaw controllers.
// Each axis has P and D terms with gains b (> 0), d (> 0, or ∞ = linear) and μ ∈ [0, 1].

import { api, ApiError } from "./api.js";
import { $, el, flash, parseNum } from "./dom.js";
import { SaturationPlot } from "./saturation.js";

export const FIELDS = ["b_p", "d_p", "mu_p", "b_d", "d_d", "mu_d"];

const AXES = {
  depth: {
    title: "Depth",
    terms: {
      p: { name: "P term", h: "e (m)", u: "u_p (N)", dUnit: "m", bUnit: "N/m^μ", hRange: 0.3 },
      d: { name: "D term", h: "ė (m/s)", u: "u_d (N)", dUnit: "m/s", bUnit: "N/(m/s)^μ", hRange: 0.3 },
    },
  },
  yaw: {
    title: "Yaw",
    terms: {
      p: { name: "P term", h: "e (rad)", u: "u_p (N·m)", dUnit: "rad", bUnit: "N·m/rad^μ", hRange: Math.PI / 2, deg: true },
      d: { name: "D term", h: "ė (rad/s)", u: "u_d (N·m)", dUnit: "rad/s", bUnit: "N·m/(rad/s)^μ", hRange: 1.0, deg: true },
    },
  },
};

// Logarithmic slider ranges (log10 of the value) and linear μ.
const LOG_RANGE = { b: [-3, 3], d: [-3, 1] };
const SLIDER_STEPS = 600;

function toSlider(kind, v) {
  if (kind === "mu") return String(Math.round(v * 100));
  const [lo, hi] = LOG_RANGE[kind];
  if (!(v > 0)) return "0";
  const s = ((Math.log10(v) - lo) / (hi - lo)) * SLIDER_STEPS;
  return String(Math.round(Math.max(0, Math.min(SLIDER_STEPS, s))));
}

function fromSlider(kind, s) {
  if (kind === "mu") return Number(s) / 100;
  const [lo, hi] = LOG_RANGE[kind];
  const v = 10 ** (lo + ((hi - lo) * Number(s)) / SLIDER_STEPS);
  return Number(v.toPrecision(3));
}

function kindOf(field) {
  return field.split("_")[0]; // b | d | mu
}

/** Full precision (shortest round-trip form) so Apply never alters a value nobody edited. */
function fmtValue(v) {
  if (v === null) return "";
  return String(v);
}

/** Client-side checks (worded like the station's 422 messages); returns {field: message}. */
export function validateGains(g) {
  const errs = {};
  for (const f of FIELDS) {
    const v = g[f];
    const kind = kindOf(f);
    if (kind === "d" && v === null) continue;
    if (!Number.isFinite(v)) {
      errs[f] = `${f} must be a number${kind === "d" ? " (or ∞)" : ""}`;
      continue;
    }
    if (kind === "b" && !(v > 0)) errs[f] = `${f} = ${v} is outside the allowed range (0, ∞)`;
    if (kind === "d" && !(v > 0)) errs[f] = `${f} = ${v} is outside the allowed range (0, ∞] (tick ∞ for the linear law)`;
    if (kind === "mu" && !(v >= 0 && v <= 1)) errs[f] = `${f} = ${v} is outside the allowed range [0, 1]`;
  }
  return errs;
}

function sameGains(a, b) {
  if (!a || !b) return false;
  return FIELDS.every((f) => {
    const x = a[f], y = b[f];
    if (x === null || y === null) return x === y;
    return Math.abs(x - y) <= 1e-9 * Math.max(1, Math.abs(x), Math.abs(y));
  });
}

class AxisEditor {
  constructor(axis, container, onApplied) {
    this.axis = axis;
    this.cfg = AXES[axis];
    this.applied = null;
    this.onApplied = onApplied;
    this.inputs = {};
    this.sliders = {};
    this.errors = {};
    this.infs = {};
    this.lastFiniteD = { d_p: 0.1, d_d: 0.1 };
    this.serverErrors = {};
    this.root = el("div", { class: "gain-editor", id: `gains-editor-${axis}` });
    const terms = el("div", { class: "gain-terms" });
    const plots = el("div", { class: "gain-plots" });
    for (const term of ["p", "d"]) {
      const { block, figure } = this._termBlock(term);
      terms.append(block);
      plots.append(figure);
    }
    this.dirtyBadge = el("span", { class: "badge badge-warn", id: `gain-${axis}-dirty`, hidden: true, text: "unsaved" });
    this.message = el("span", { class: "form-msg", id: `gain-${axis}-message` });
    this.revertBtn = el("button", { class: "btn btn-sm btn-ghost", id: `gain-${axis}-revert`, type: "button", text: "Revert", title: "Back to the gains in force" });
    this.applyBtn = el("button", { class: "btn btn-sm btn-primary", id: `gain-${axis}-apply`, type: "button", text: `Apply ${this.cfg.title.toLowerCase()}` });
    this.revertBtn.addEventListener("click", () => this.revert());
    this.applyBtn.addEventListener("click", () => this.apply());
    const legend = el("div", { class: "legend-key" },
      el("i", { class: "lk-edit" }), "being edited", el("i", { class: "lk-applied" }), "in force",
      el("i", { class: "lk-linear" }), "linear region |h| ≤ d", el("i", { class: "lk-live" }), "live error");
    this.root.append(terms, plots, legend, el("div", { class: "form-actions" }, this.dirtyBadge, this.message, el("span", { class: "spacer" }), this.revertBtn, this.applyBtn));
    container.append(this.root);
    this._refresh();
  }

  _termBlock(term) {
    const t = this.cfg.terms[term];
    const rows = el("div", { class: "gain-rows" });
    for (const kind of ["b", "d", "mu"]) rows.append(this._row(kind, term, t));
    const block = el("div", { class: "gain-term" },
      el("div", { class: "gain-term-head" }, el("h3", { text: t.name }), el("span", { class: "muted small", text: `h = ${t.h}` })),
      rows);
    const canvas = el("canvas", { class: "sat-plot", id: `gain-${this.axis}-plot-${term}` });
    this[`plot_${term}`] = new SaturationPlot(canvas, { hLabel: t.h, uLabel: t.u, hRange: t.hRange });
    const figure = el("figure", { class: "gain-plot" }, el("figcaption", { text: `${t.name}: u(h)` }), canvas);
    return { block, figure };
  }

  _row(kind, term, t) {
    const f = `${kind}_${term}`;
    const id = `gain-${this.axis}-${f}`;
    const symbol = { b: "b", d: "d", mu: "μ" }[kind];
    const unit = kind === "b" ? t.bUnit : kind === "d" ? t.dUnit : "";
    const input = el("input", { type: "number", id, step: "any", "aria-label": `${this.axis} ${f}`, class: "num" });
    const slider = el("input", {
      type: "range", id: `${id}-slider`, min: 0, max: kind === "mu" ? 100 : SLIDER_STEPS, step: 1,
      "aria-label": `${this.axis} ${f} slider`, tabindex: -1,
    });
    const err = el("div", { class: "field-error", id: `${id}-error`, role: "alert" });
    this.inputs[f] = input;
    this.sliders[f] = slider;
    this.errors[f] = err;
    input.addEventListener("input", () => {
      delete this.serverErrors[f];
      const v = parseNum(input.value);
      if (Number.isFinite(v)) slider.value = toSlider(kind, v);
      this._refresh();
    });
    slider.addEventListener("input", () => {
      delete this.serverErrors[f];
      input.value = fmtValue(fromSlider(kind, slider.value));
      this._refresh();
    });
    const cells = [
      el("label", { class: "gain-sym", for: id, title: `${f}${unit ? ` (${unit})` : ""}` }, symbol, el("sub", { text: term.toUpperCase() })),
      slider,
      input,
    ];
    if (kind === "d") {
      const inf = el("input", { type: "checkbox", id: `${id}-inf`, "aria-label": `${this.axis} ${f} infinite` });
      this.infs[f] = inf;
      inf.addEventListener("change", () => {
        delete this.serverErrors[f];
        if (inf.checked) {
          const v = parseNum(input.value);
          if (v > 0) this.lastFiniteD[f] = v;
          input.value = "";
        } else {
          input.value = fmtValue(this.lastFiniteD[f]);
          slider.value = toSlider("d", this.lastFiniteD[f]);
        }
        this._refresh();
      });
      cells.push(el("label", { class: "inf-toggle", title: "d = ∞: the linear law b·h" }, inf, el("span", { text: "∞" })));
    } else {
      cells.push(el("span", { class: "inf-spacer" }));
    }
    const unitText = kind === "mu" ? "" : unit;
    const unitEl = el("span", { class: "unit small", text: unitText });
    if (kind === "d" && t.deg) this[`degHint_${f}`] = unitEl;
    cells.push(unitEl);
    return el("div", { class: "gain-row-wrap" }, el("div", { class: "gain-row" }, ...cells), err);
  }

  /** The values in the fields (NaN for junk, null for ∞). */
  values() {
    const g = {};
    for (const f of FIELDS) {
      if (kindOf(f) === "d" && this.infs[f].checked) g[f] = null;
      else g[f] = parseNum(this.inputs[f].value);
    }
    return g;
  }

  setFields(g) {
    for (const f of FIELDS) {
      const v = g[f];
      const kind = kindOf(f);
      if (kind === "d") {
        this.infs[f].checked = v === null;
        if (v !== null) this.lastFiniteD[f] = v;
      }
      this.inputs[f].value = v === null ? "" : fmtValue(v);
      this.sliders[f].value = toSlider(kind, v === null ? this.lastFiniteD[f] : v);
    }
    this.serverErrors = {};
    this._refresh();
  }

  setApplied(g, { overwrite = false } = {}) {
    const wasDirty = this.isDirty();
    this.applied = { ...g };
    if (overwrite || !wasDirty) this.setFields(g);
    else this._refresh();
  }

  isDirty() {
    return this.applied !== null && !sameGains(this.values(), this.applied);
  }

  revert() {
    if (this.applied) this.setFields(this.applied);
    flash(this.message, "reverted", "ok", 2000);
  }

  async apply() {
    const g = this.values();
    const errs = validateGains(g);
    if (Object.keys(errs).length) {
      this._refresh();
      flash(this.message, "not sent: fix the fields marked in red", "err", 4000);
      return;
    }
    this.applyBtn.disabled = true;
    try {
      // Keep fields this editor does not show (e.g. k_i, i_limit) as the station has them.
      const res = await api.setGains(this.axis, { ...(this.applied ?? {}), ...g });
      this.applied = res && typeof res === "object" && "b_p" in res ? res : g;
      this.setFields(this.applied);
      flash(this.message, "applied", "ok", 3000);
      this.onApplied?.();
    } catch (e) {
      if (e instanceof ApiError && e.status === 422) {
        this.serverErrors = e.fieldErrors();
        const unplaced = Object.entries(this.serverErrors).filter(([f]) => !FIELDS.includes(f)).map(([, m]) => m);
        flash(this.message, unplaced.length ? unplaced.join("; ") : "rejected by the station", "err", 0);
      } else {
        flash(this.message, `not applied: ${e.message}`, "err", 0);
      }
      this._refresh();
    } finally {
      this.applyBtn.disabled = false;
      this._refresh();
    }
  }

  /** Re-validate, update messages, dirty flag, sliders' state and the u(h) plots. */
  _refresh() {
    const g = this.values();
    const errs = validateGains(g);
    for (const f of FIELDS) {
      const msg = errs[f] || this.serverErrors[f] || "";
      this.errors[f].textContent = msg;
      this.inputs[f].classList.toggle("invalid", !!msg);
      this.inputs[f].setAttribute("aria-invalid", msg ? "true" : "false");
      if (kindOf(f) === "d") {
        const inf = this.infs[f].checked;
        this.inputs[f].disabled = inf;
        this.inputs[f].placeholder = inf ? "∞" : "";
        this.sliders[f].disabled = inf;
        const hint = this[`degHint_${f}`];
        if (hint) {
          const unit = this.cfg.terms[f.endsWith("_p") ? "p" : "d"].dUnit;
          hint.textContent = !inf && g[f] > 0 ? `${unit} ≈ ${((g[f] * 180) / Math.PI).toFixed(1)}°${unit === "rad/s" ? "/s" : ""}` : unit;
        }
      }
    }
    const dirty = this.isDirty();
    this.dirtyBadge.hidden = !dirty;
    const invalid = Object.keys(errs).length > 0;
    this.applyBtn.classList.toggle("invalid", invalid);
    this.applyBtn.title = invalid ? "Fix the fields marked in red first" : "Send these gains to the station";
    this.root.dataset.valid = String(!invalid);
    this.root.dataset.dirty = String(dirty);
    const ap = this.applied;
    this.plot_p.set({ b: g.b_p, d: g.d_p, mu: g.mu_p }, ap ? { b: ap.b_p, d: ap.d_p, mu: ap.mu_p } : null);
    this.plot_d.set({ b: g.b_d, d: g.d_d, mu: g.mu_d }, ap ? { b: ap.b_d, d: ap.d_d, mu: ap.mu_d } : null);
  }

  setLive(hp, hd) {
    this.plot_p.setLive(hp);
    this.plot_d.setLive(hd);
  }
}

export class GainsPanel {
  constructor() {
    const box = $("gains-editors");
    this.editors = {
      depth: new AxisEditor("depth", box, () => this._markPresets()),
      yaw: new AxisEditor("yaw", box, () => this._markPresets()),
    };
    this.presets = null;
    this.message = $("gains-message");
    for (const axis of ["depth", "yaw"]) $(`gains-axis-${axis}`).addEventListener("click", () => this.showAxis(axis));
    this.showAxis("depth");
    $("gains-preset-case1").addEventListener("click", () => this.applyPreset("paper-case1"));
    $("gains-preset-case2").addEventListener("click", () => this.applyPreset("paper-case2"));
  }

  showAxis(axis) {
    for (const a of ["depth", "yaw"]) {
      $(`gains-axis-${a}`).setAttribute("aria-selected", String(a === axis));
      this.editors[a].root.hidden = a !== axis;
    }
  }

  async load() {
    try {
      const g = await api.gains();
      this._setAll(g, false);
    } catch (e) {
      flash(this.message, `gains unavailable: ${e.message}`, "err", 0);
    }
    try {
      this.presets = await api.presets();
      const describe = (p) => ["depth", "yaw"].map((a) => `${a}: ${FIELDS.map((f) => `${f}=${p[a][f] === null ? "∞" : p[a][f]}`).join(" ")}`).join("\n");
      if (this.presets["paper-case1"]) $("gains-preset-case1").title = describe(this.presets["paper-case1"]);
      if (this.presets["paper-case2"]) $("gains-preset-case2").title = describe(this.presets["paper-case2"]);
      this._markPresets();
    } catch { /* presets are optional decoration */ }
  }

  _setAll(g, overwrite) {
    if (g?.depth) this.editors.depth.setApplied(g.depth, { overwrite });
    if (g?.yaw) this.editors.yaw.setApplied(g.yaw, { overwrite });
    this._markPresets();
  }

  _markPresets() {
    if (!this.presets) return;
    for (const [name, id] of [["paper-case1", "gains-preset-case1"], ["paper-case2", "gains-preset-case2"]]) {
      const p = this.presets[name];
      const on = !!p && sameGains(p.depth, this.editors.depth.applied) && sameGains(p.yaw, this.editors.yaw.applied);
      $(id).classList.toggle("active", on);
      $(id).setAttribute("aria-pressed", String(on));
    }
  }

  async applyPreset(name) {
    try {
      const g = await api.applyPreset(name);
      this._setAll(g, true);
      flash(this.message, `${name} applied to both axes`, "ok", 3000);
    } catch (e) {
      flash(this.message, `preset not applied: ${e.message}`, "err", 0);
    }
  }

  /** Periodic refresh from the station; never overwrites unsaved edits. */
  async poll() {
    try {
      const g = await api.gains();
      this._setAll(g, false);
    } catch { /* keep what we have */ }
  }

  /** Live operating point on the u(h) plots from a telemetry sample. */
  updateLive(s) {
    const rad = Math.PI / 180;
    const num = (v) => (typeof v === "number" ? v : NaN);
    this.editors.depth.setLive(num(s.depth_err_m), num(s.depth_rate_mps) - num(s.depth_rate_ref_mps));
    this.editors.yaw.setLive(num(s.yaw_err_deg) * rad, (num(s.yaw_rate_dps) - num(s.yaw_rate_ref_dps)) * rad);
  }
}
