// @ts-check
// Gain editor for the saturation-based PD+ depth and yaw controllers.
// Each axis has P and D terms with gains b, d (or ∞ = linear) and μ. Their allowed ranges, units
// and the presets come from the station (GET /api/v1/schema, schema.js); this module only lays
// them out, checks values against them, and plots u(h).

import { api, ApiError } from "./api.js";
import { $, el, flash, parseNum } from "./dom.js";
import { SaturationPlot } from "./saturation.js";
import { boundsOf, checkValue, loadSchema, prettyUnit } from "./schema.js";

/** @typedef {import("../types/wire").AxisGains} AxisGains */
/** @typedef {import("../types/wire").GainSet} GainSet */
/** @typedef {import("../types/wire").GainFieldSpec} GainFieldSpec */
/** @typedef {import("../types/wire").GainAxisSchema} GainAxisSchema */
/** @typedef {import("../types/wire").SchemaDocument} SchemaDocument */
/** @typedef {import("../types/wire").Sample} Sample */
/** Gain values by field name: a number (NaN when the typed text is not one), null for ∞. */
/** @typedef {{[field: string]: number | null}} GainValues */
/** @typedef {{[field: string]: Partial<GainFieldSpec>}} FieldSpecs */
/** A slider's scale: linear over [lo, hi], or over log10 of the value in [lo, hi]. */
/** @typedef {{log: boolean, lo: number, hi: number, steps: number}} Scale */
/** @typedef {"depth" | "yaw"} Axis */
/** @typedef {"p" | "d"} Term */
/** @typedef {import("./saturation.js").Law} Law */

/** The fields this editor shows (the others, k_i and i_limit, are kept as the station has them). */
/** @type {(keyof AxisGains)[]} */
export const FIELDS = ["b_p", "d_p", "mu_p", "b_d", "d_d", "mu_d"];

// Layout only: titles, the symbol of each term's input, and the default half-width of its plot
// (in the units of h). Units and ranges are the station's.
const AXES = {
  depth: {
    title: "Depth",
    terms: { p: { name: "P term", h: "e", u: "u_p", hRange: 0.3 }, d: { name: "D term", h: "ė", u: "u_d", hRange: 0.3 } },
  },
  yaw: {
    title: "Yaw",
    terms: { p: { name: "P term", h: "e", u: "u_p", hRange: Math.PI / 2 }, d: { name: "D term", h: "ė", u: "u_d", hRange: 1.0 } },
  },
};

/** @type {Term[]} */
const TERMS = ["p", "d"];
/** @type {Axis[]} */
const AXIS_NAMES = ["depth", "yaw"];

// Sliders: a field whose range is narrow (μ in [0, 1]) slides linearly over it; one that spans
// decades (b, d) or is unbounded slides on log10 of the value over these decades (what is useful
// to reach by dragging), within its allowed range. Typing reaches the whole range.
/** @type {{[kind: string]: [number, number]}} */
const LOG_DECADES = { b: [-3, 3], d: [-3, 1] };
const LOG_WHEN_RATIO = 100; // a positive range wider than two decades is a log slider
const LOG_STEPS = 600;
const LIN_STEPS = 100;

/**
 * The slider scale of a field from its schema spec, or null (slider off) without one.
 * @param {string} kind b | d | mu
 * @param {Partial<GainFieldSpec> | null | undefined} spec
 * @returns {Scale | null}
 */
export function sliderScale(kind, spec) {
  if (!spec) return null;
  const { lo, hi } = boundsOf(spec);
  const finite = Number.isFinite(lo) && Number.isFinite(hi);
  if (finite && !(lo > 0 && hi / lo > LOG_WHEN_RATIO)) return { log: false, lo, hi, steps: LIN_STEPS };
  const [a, b] = LOG_DECADES[kind] ?? LOG_DECADES.b;
  return { log: true, lo: lo > 0 ? Math.max(a, Math.log10(lo)) : a, hi: Number.isFinite(hi) ? Math.min(b, Math.log10(hi)) : b,
           steps: LOG_STEPS };
}

/**
 * @param {Scale | null | undefined} scale
 * @param {number} v
 * @returns {string} the slider's value
 */
export function toSlider(scale, v) {
  if (!scale || !Number.isFinite(v)) return "0";
  let s;
  if (scale.log) {
    if (!(v > 0)) return "0";
    s = ((Math.log10(v) - scale.lo) / (scale.hi - scale.lo)) * scale.steps;
  } else {
    s = ((v - scale.lo) / (scale.hi - scale.lo)) * scale.steps;
  }
  return String(Math.round(Math.max(0, Math.min(scale.steps, s))));
}

/**
 * @param {Scale} scale
 * @param {string | number} s the slider's value
 */
export function fromSlider(scale, s) {
  if (scale.log) return Number((10 ** (scale.lo + ((scale.hi - scale.lo) * Number(s)) / scale.steps)).toPrecision(3));
  return scale.lo + ((scale.hi - scale.lo) * Number(s)) / scale.steps;
}

/** @param {string} field */
function kindOf(field) {
  return field.split("_")[0]; // b | d | mu
}

/**
 * Full precision (shortest round-trip form) so Apply never alters a value nobody edited.
 * @param {number | null} v
 */
function fmtValue(v) {
  if (v === null) return "";
  return String(v);
}

/**
 * Client-side checks against the station's ranges (`specs`: the schema's fields of an axis),
 * worded like its 422 messages; returns {field: message}. A field without a spec is only
 * checked to be a number (or null); the station checks it when it is sent.
 * @param {{[field: string]: unknown}} g
 * @param {FieldSpecs | null | undefined} specs
 * @param {string[]} [fields]
 * @returns {{[field: string]: string}}
 */
export function validateGains(g, specs, fields = FIELDS) {
  /** @type {{[field: string]: string}} */
  const errs = {};
  for (const f of fields) {
    const v = g[f];
    const spec = specs?.[f];
    const msg = spec ? checkValue(f, spec, v) : v === null || Number.isFinite(v) ? "" : `${f} must be a number`;
    if (msg) errs[f] = msg;
  }
  return errs;
}

/**
 * @param {GainValues | null | undefined} a
 * @param {GainValues | null | undefined} b
 */
function sameGains(a, b) {
  if (!a || !b) return false;
  return FIELDS.every((f) => {
    const x = a[f], y = b[f];
    if (x === null || y === null) return x === y;
    return Math.abs(x - y) <= 1e-9 * Math.max(1, Math.abs(x), Math.abs(y));
  });
}

class AxisEditor {
  /**
   * @param {Axis} axis
   * @param {HTMLElement} container
   * @param {() => void} onApplied
   */
  constructor(axis, container, onApplied) {
    this.axis = axis;
    this.cfg = AXES[axis];
    /** @type {GainValues | null} */
    this.applied = null;
    /** @type {Set<string>} */
    this.typed = new Set(); // fields the pilot changed before the station's gains arrived
    this.onApplied = onApplied;
    /** @type {FieldSpecs | null} */
    this.specs = null; // the schema's fields of this axis: ranges, units, descriptions
    /** @type {{[field: string]: Scale | null}} */
    this.scales = {};
    /** @type {{[field: string]: HTMLInputElement}} */
    this.inputs = {};
    /** @type {{[field: string]: HTMLInputElement}} */
    this.sliders = {};
    /** @type {{[field: string]: HTMLElement}} */
    this.errors = {};
    /** @type {{[field: string]: HTMLInputElement}} the ∞ boxes of the d fields */
    this.infs = {};
    /** @type {{[field: string]: HTMLElement}} */
    this.symbols = {};
    /** @type {{[field: string]: HTMLElement}} */
    this.unitEls = {};
    /** @type {{[term: string]: HTMLElement}} */
    this.heads = {};
    /** @type {Record<Term, SaturationPlot>} */
    this.plots = /** @type {Record<Term, SaturationPlot>} */ ({});
    /** @type {{[field: string]: number}} */
    this.lastFiniteD = { d_p: 0.1, d_d: 0.1 };
    /** @type {{[field: string]: string}} */
    this.serverErrors = {};
    this.root = el("div", { class: "gain-editor", id: `gains-editor-${axis}` });
    const terms = el("div", { class: "gain-terms" });
    const plots = el("div", { class: "gain-plots" });
    for (const term of TERMS) {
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

  /**
   * Ranges, units and descriptions of this axis from the station's schema (gains.axes[axis]).
   * @param {Partial<GainAxisSchema> | null | undefined} axisSchema
   */
  applySchema(axisSchema) {
    const fields = axisSchema?.fields;
    if (!fields) return;
    this.specs = fields;
    for (const term of TERMS) {
      const t = this.cfg.terms[term];
      /** @type {Partial<import("../types/wire").GainTermSchema>} */
      const ts = axisSchema.terms?.[term] ?? {};
      const hLabel = `${t.h} (${prettyUnit(ts.h_unit)})`;
      this.heads[term].textContent = `h = ${hLabel}`;
      this.plots[term].setLabels(hLabel, `${t.u} (${prettyUnit(ts.u_unit)})`);
    }
    for (const f of FIELDS) {
      const spec = fields[f];
      const unit = prettyUnit(spec?.unit);
      this.unitEls[f].textContent = unit;
      this.symbols[f].title = `${f}${unit ? ` (${unit})` : ""}${spec?.description ? `: ${spec.description}` : ""}`;
      const scale = sliderScale(kindOf(f), spec);
      this.scales[f] = scale;
      if (scale) this.sliders[f].max = String(scale.steps);
      const v = parseNum(this.inputs[f].value);
      this.sliders[f].value = toSlider(scale, Number.isFinite(v) ? v : this.lastFiniteD[f]);
    }
    this._refresh();
  }

  /** @param {Term} term */
  _termBlock(term) {
    const t = this.cfg.terms[term];
    const rows = el("div", { class: "gain-rows" });
    for (const kind of /** @type {const} */ (["b", "d", "mu"])) rows.append(this._row(kind, term));
    this.heads[term] = el("span", { class: "muted small", text: `h = ${t.h}` });
    const block = el("div", { class: "gain-term" },
      el("div", { class: "gain-term-head" }, el("h3", { text: t.name }), this.heads[term]),
      rows);
    const canvas = el("canvas", { class: "sat-plot", id: `gain-${this.axis}-plot-${term}` });
    this.plots[term] = new SaturationPlot(canvas, { hLabel: t.h, uLabel: t.u, hRange: t.hRange });
    const figure = el("figure", { class: "gain-plot" }, el("figcaption", { text: `${t.name}: u(h)` }), canvas);
    return { block, figure };
  }

  /**
   * @param {"b" | "d" | "mu"} kind
   * @param {Term} term
   */
  _row(kind, term) {
    const f = `${kind}_${term}`;
    const id = `gain-${this.axis}-${f}`;
    const symbol = { b: "b", d: "d", mu: "μ" }[kind];
    const input = el("input", { type: "number", id, step: "any", "aria-label": `${this.axis} ${f}`, class: "num" });
    const slider = el("input", {
      type: "range", id: `${id}-slider`, min: 0, max: LOG_STEPS, step: 1,
      "aria-label": `${this.axis} ${f} slider`, tabindex: -1,
    });
    const err = el("div", { class: "field-error", id: `${id}-error`, role: "alert" });
    this.inputs[f] = input;
    this.sliders[f] = slider;
    this.errors[f] = err;
    input.addEventListener("input", () => {
      if (this.applied === null) this.typed.add(f);
      delete this.serverErrors[f];
      const v = parseNum(input.value);
      if (Number.isFinite(v)) slider.value = toSlider(this.scales[f], v);
      this._refresh();
    });
    slider.addEventListener("input", () => {
      const scale = this.scales[f];
      if (!scale) return;
      if (this.applied === null) this.typed.add(f);
      delete this.serverErrors[f];
      input.value = fmtValue(fromSlider(scale, slider.value));
      this._refresh();
    });
    const sym = el("label", { class: "gain-sym", for: id, title: f }, symbol, el("sub", { text: term.toUpperCase() }));
    this.symbols[f] = sym;
    /** @type {HTMLElement[]} */
    const cells = [sym, slider, input];
    if (kind === "d") {
      const inf = el("input", { type: "checkbox", id: `${id}-inf`, "aria-label": `${this.axis} ${f} infinite` });
      this.infs[f] = inf;
      inf.addEventListener("change", () => {
        if (this.applied === null) this.typed.add(f);
        delete this.serverErrors[f];
        if (inf.checked) {
          const v = parseNum(input.value);
          if (v > 0) this.lastFiniteD[f] = v;
          input.value = "";
        } else {
          input.value = fmtValue(this.lastFiniteD[f]);
          slider.value = toSlider(this.scales[f], this.lastFiniteD[f]);
        }
        this._refresh();
      });
      cells.push(el("label", { class: "inf-toggle", title: "d = ∞: the linear law b·h" }, inf, el("span", { text: "∞" })));
    } else {
      cells.push(el("span", { class: "inf-spacer" }));
    }
    const unitEl = el("span", { class: "unit small", text: "" });
    this.unitEls[f] = unitEl;
    cells.push(unitEl);
    return el("div", { class: "gain-row-wrap" }, el("div", { class: "gain-row" }, ...cells), err);
  }

  /**
   * The values in the fields (NaN for junk, null for ∞).
   * @returns {GainValues}
   */
  values() {
    /** @type {GainValues} */
    const g = {};
    for (const f of FIELDS) {
      if (kindOf(f) === "d" && this.infs[f].checked) g[f] = null;
      else g[f] = parseNum(this.inputs[f].value);
    }
    return g;
  }

  /** @param {GainValues} g */
  setFields(g) {
    for (const f of FIELDS) {
      const v = g[f];
      const kind = kindOf(f);
      if (kind === "d") {
        this.infs[f].checked = v === null;
        if (v !== null) this.lastFiniteD[f] = v;
      }
      this.inputs[f].value = v === null ? "" : fmtValue(v);
      this.sliders[f].value = toSlider(this.scales[f], v === null ? this.lastFiniteD[f] : v);
    }
    this.serverErrors = {};
    this._refresh();
  }

  /**
   * @param {GainValues} g
   * @param {{overwrite?: boolean}} [opts]
   */
  setApplied(g, { overwrite = false } = {}) {
    const wasDirty = this.isDirty();
    const typed = overwrite ? new Set() : this.typed; // edits made before the first load
    this.typed = new Set();
    this.applied = { ...g };
    this.root.dataset.loaded = "true"; // the station's gains are known (tests wait for it)
    if (typed.size) {
      // the station's values everywhere except where the pilot already typed: those stay,
      // and the editor shows them as not yet applied
      const kept = [...typed].map((f) => /** @type {const} */ ([f, this.inputs[f].value, this.infs[f]?.checked]));
      this.setFields(g);
      for (const [f, text, inf] of kept) {
        this.inputs[f].value = text;
        if (this.infs[f]) this.infs[f].checked = /** @type {boolean} */ (inf);
        const v = parseNum(text);
        if (Number.isFinite(v)) this.sliders[f].value = toSlider(this.scales[f], v);
      }
      this._refresh();
    } else if (overwrite || !wasDirty) this.setFields(g);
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
    const errs = validateGains(g, this.specs);
    if (Object.keys(errs).length) {
      this._refresh();
      flash(this.message, "not sent: fix the fields marked in red", "err", 4000);
      return;
    }
    this.applyBtn.disabled = true;
    try {
      // Keep fields this editor does not show (e.g. k_i, i_limit) as the station has them.
      // (the 422 of the station says which field, if any, is not a number)
      const body = /** @type {import("../types/wire").GainsIn} */ ({ ...(this.applied ?? {}), ...g });
      /** @type {unknown} */
      const res = await api.setGains(this.axis, body);
      this.applied = res && typeof res === "object" && "b_p" in res ? /** @type {GainValues} */ (res) : g;
      this.setFields(this.applied);
      flash(this.message, "applied", "ok", 3000);
      this.onApplied?.();
    } catch (e) {
      if (e instanceof ApiError && e.status === 422) {
        this.serverErrors = e.fieldErrors();
        const unplaced = Object.entries(this.serverErrors).filter(([f]) => !(/** @type {string[]} */ (FIELDS)).includes(f)).map(([, m]) => m);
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
    const errs = validateGains(g, this.specs);
    for (const f of FIELDS) {
      const msg = errs[f] || this.serverErrors[f] || "";
      this.errors[f].textContent = msg;
      this.inputs[f].classList.toggle("invalid", !!msg);
      this.inputs[f].setAttribute("aria-invalid", msg ? "true" : "false");
      const inf = kindOf(f) === "d" && this.infs[f].checked;
      this.sliders[f].disabled = inf || !this.scales[f];
      if (kindOf(f) === "d") {
        this.inputs[f].disabled = inf;
        this.inputs[f].placeholder = inf ? "∞" : "";
        // an angle in radians: its value in degrees beside the unit
        const unit = this.specs?.[f]?.unit ?? "";
        const v = g[f];
        if (unit.startsWith("rad")) {
          this.unitEls[f].textContent = !inf && v !== null && v > 0
            ? `${unit} ≈ ${((v * 180) / Math.PI).toFixed(1)}°${unit.slice(3)}` : unit;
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
    /** @param {Term} term */
    const ok = (term) => ["b", "d", "mu"].every((k) => !errs[`${k}_${term}`]);
    // b and μ are numbers (NaN when not typed as one); only d is null (∞)
    this.plots.p.set(/** @type {Law} */ ({ b: g.b_p, d: g.d_p, mu: g.mu_p }), ap ? /** @type {Law} */ ({ b: ap.b_p, d: ap.d_p, mu: ap.mu_p }) : null, ok("p"));
    this.plots.d.set(/** @type {Law} */ ({ b: g.b_d, d: g.d_d, mu: g.mu_d }), ap ? /** @type {Law} */ ({ b: ap.b_d, d: ap.d_d, mu: ap.mu_d }) : null, ok("d"));
  }

  /**
   * @param {number} hp
   * @param {number} hd
   */
  setLive(hp, hd) {
    this.plots.p.setLive(hp);
    this.plots.d.setLive(hd);
  }
}

export class GainsPanel {
  constructor() {
    const box = $("gains-editors");
    /** @type {Record<Axis, AxisEditor>} */
    this.editors = {
      depth: new AxisEditor("depth", box, () => this._markPresets()),
      yaw: new AxisEditor("yaw", box, () => this._markPresets()),
    };
    /** @type {{[name: string]: GainSet} | null} */
    this.presets = null;
    this.message = $("gains-message");
    for (const axis of AXIS_NAMES) $(`gains-axis-${axis}`).addEventListener("click", () => this.showAxis(axis));
    this.showAxis("depth");
    $("gains-preset-case1").addEventListener("click", () => this.applyPreset("paper-case1"));
    $("gains-preset-case2").addEventListener("click", () => this.applyPreset("paper-case2"));
  }

  /** @param {Axis} axis */
  showAxis(axis) {
    for (const a of AXIS_NAMES) {
      $(`gains-axis-${a}`).setAttribute("aria-selected", String(a === axis));
      this.editors[a].root.hidden = a !== axis;
    }
  }

  /** The station's schema (ranges, units, presets), then the gains in force. */
  async load() {
    try {
      this.applySchema(await loadSchema());
    } catch (e) {
      flash(this.message, `gain ranges unavailable: ${e.message}`, "err", 0);
    }
    try {
      const g = await api.gains();
      this._setAll(g, false);
    } catch (e) {
      flash(this.message, `gains unavailable: ${e.message}`, "err", 0);
    }
  }

  /** @param {SchemaDocument | null | undefined} schema */
  applySchema(schema) {
    const gs = schema?.gains;
    if (!gs) return;
    for (const axis of AXIS_NAMES) this.editors[axis].applySchema(gs.axes?.[axis]);
    this.presets = gs.presets ?? null;
    if (this.presets) {
      /** @param {GainSet} p */
      const describe = (p) => AXIS_NAMES.map((a) => `${a}: ${FIELDS.map((f) => `${f}=${p[a][f] === null ? "∞" : p[a][f]}`).join(" ")}`).join("\n");
      if (this.presets["paper-case1"]) $("gains-preset-case1").title = describe(this.presets["paper-case1"]);
      if (this.presets["paper-case2"]) $("gains-preset-case2").title = describe(this.presets["paper-case2"]);
    }
    this._markPresets();
  }

  /**
   * @param {Partial<GainSet> | null | undefined} g
   * @param {boolean} overwrite
   */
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

  /** @param {string} name */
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

  /**
   * Live operating point on the u(h) plots from a telemetry sample.
   * @param {Sample} s
   */
  updateLive(s) {
    const rad = Math.PI / 180;
    /** @param {unknown} v */
    const num = (v) => (typeof v === "number" ? v : NaN);
    this.editors.depth.setLive(num(s.depth_err_m), num(s.depth_rate_mps) - num(s.depth_rate_ref_mps));
    this.editors.yaw.setLive(num(s.yaw_err_deg) * rad, (num(s.yaw_rate_dps) - num(s.yaw_rate_ref_dps)) * rad);
  }
}
