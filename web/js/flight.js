// @ts-check
// Flight controls: arm/disarm with confirmation, auto-depth / auto-heading, typed setpoints.
// A mode switch shows the station's mode and what it does now: "holding" (armed, the loop acts,
// its target shown), "on arm" (disarmed: the station keeps the mode and engages it on arming,
// holding where the vehicle is then; no target shown, none acts) or "manual".

import { api, ApiError } from "./api.js";
import { $, flash, parseNum, setAttr, setText } from "./dom.js";
import { fmtHeading, fmtQty, headingValue } from "./format.js";
import { acting, shownSample } from "./acting.js";
import { Echo } from "./echo.js";

/** @typedef {import("../types/wire").Status} Status */
/** @typedef {import("../types/wire").Modes} Modes */
/** @typedef {import("../types/wire").Sample} Sample */
/** @typedef {import("../types/wire").SetpointIn} SetpointIn */
/** @typedef {"auto_depth" | "auto_heading"} ModeName */
/** @type {[ModeName, string][]} */
const MODE_TOGGLES = [["auto_depth", "auto-depth-toggle"], ["auto_heading", "auto-heading-toggle"]];
/** What each mode's switch row says, by what the mode does now. */
const MODE_STATES = {
  holding: { text: "holding", title: (/** @type {string} */ axis) => `Armed: the ${axis} loop holds the target shown` },
  "on-arm": { text: "on arm", title: (/** @type {string} */ axis) => `Disarmed: nothing acts. Arming engages it, holding the ${axis} the vehicle is at then` },
  off: { text: "manual", title: (/** @type {string} */ axis) => `Manual ${axis}: the thrusters respond to pilot input only` },
};

/**
 * What arming will do, in the pilot's words, from the live modes and the present state.
 * @param {Partial<Modes> | null | undefined} modes
 * @param {Partial<Sample> | null | undefined} tel
 * @returns {{text: string, depth: number | null, heading: number | null}}
 */
export function armPlan(modes, tel) {
  const depth = Math.max(0, Number(tel?.depth_m));
  const heading = Number(tel?.yaw_deg);
  const d = modes?.auto_depth, h = modes?.auto_heading;
  if (!d && !h) return { text: "Manual, thrusters neutral: they respond to pilot input only.", depth: null, heading: null };
  const holds = [d ? fmtQty(depth, 2, "m") : null, h ? fmtHeading(heading) : null].filter(Boolean).join(" and ");
  const manual = !d ? " Depth stays manual." : !h ? " Heading stays manual." : "";
  return { text: `Holds ${holds}, where the vehicle is now.${manual}`, depth: d ? depth : null, heading: h ? heading : null };
}

export class FlightControls {
  /** @param {(st: Status) => void} onStatus receives the status returned by arm/disarm */
  constructor(onStatus) {
    this.onStatus = onStatus;
    this.armed = false;
    this.maxDepth = Infinity;
    /** @type {number | null} the floor's depth where the station knows it */
    this.floorDepth = null;
    /** @type {Record<ModeName, number>} */
    this.pendingMode = { auto_depth: 0, auto_heading: 0 };
    /** the modes a command's answer confirmed, held against samples sent before it */
    this.echo = new Echo();
    /** @type {Modes} */
    this.modes = { auto_depth: false, auto_heading: false };
    this.err = $("setpoint-error");
    this.armBtn = $("arm-button");
    this.dialog = /** @type {HTMLDialogElement} */ ($("arm-dialog"));
    /** what the arm dialog, once confirmed, does */
    this._dialogWantsArm = false;

    // Disarming is one action (no dialog); arming asks first, saying what will happen.
    this.armBtn.addEventListener("click", () => (this.armed ? this._doArm(false) : this.openArmDialog()));
    this.dialog.addEventListener("close", () => {
      if (this.dialog.returnValue === "confirm") this._doArm(this._dialogWantsArm);
    });

    for (const [mode, id] of MODE_TOGGLES) {
      const box = /** @type {HTMLInputElement} */ ($(id));
      box.addEventListener("change", () => this.setMode(mode, box.checked));
    }
    $("setpoint-depth-form").addEventListener("submit", (e) => {
      e.preventDefault();
      const v = parseNum(/** @type {HTMLInputElement} */ ($("setpoint-depth")).value);
      if (!Number.isFinite(v)) return this._error("depth setpoint must be a number", "setpoint-depth");
      if (v < 0 || v > this.maxDepth) {
        const why = v > this.maxDepth && this.floorDepth !== null && this.maxDepth < this.floorDepth
          ? `: below the floor at ${this.floorDepth} m (targets stay ${+(this.floorDepth - this.maxDepth).toFixed(3)} m above it)`
          : v > this.maxDepth ? ": deeper than the station's depth limit" : "";
        return this._error(`depth ${v} m is outside [0, ${this.maxDepth}] m${why}`, "setpoint-depth");
      }
      this.setSetpoint({ depth_m: v });
    });
    $("setpoint-yaw-form").addEventListener("submit", (e) => {
      e.preventDefault();
      const v = parseNum(/** @type {HTMLInputElement} */ ($("setpoint-yaw")).value);
      if (!Number.isFinite(v)) return this._error("heading setpoint must be a number", "setpoint-yaw");
      this.setSetpoint({ yaw_deg: v });
    });
    for (const id of ["setpoint-depth", "setpoint-yaw"]) $(id).addEventListener("input", () => { $(id).classList.remove("invalid"); this.err.textContent = ""; });

    this._renderModes();
  }

  /**
   * @param {string} msg
   * @param {string} [inputId] the field to mark invalid
   */
  _error(msg, inputId) {
    this.err.textContent = msg;
    this.err.dataset.kind = "err";
    if (inputId) $(inputId).classList.add("invalid");
  }

  openArmDialog() {
    const arming = !this.armed;
    this._dialogWantsArm = arming;
    $("arm-dialog-title").textContent = arming ? "Arm thrusters?" : "Disarm thrusters?";
    $("arm-dialog-text").textContent = arming ? "Reading the vehicle's state…"
      : "All thrusters stop. The vehicle will drift with its net buoyancy.";
    $("arm-dialog-note").hidden = !arming;
    const ok = $("arm-confirm");
    ok.textContent = arming ? "Arm" : "Disarm";
    ok.className = arming ? "btn btn-warn" : "btn btn-danger";
    this.dialog.returnValue = "";
    this.dialog.showModal();
    if (arming) this._showPlan();
    // Enter should never arm by accident, but should disarm at once.
    (arming ? $("arm-cancel") : ok).focus();
  }

  /** Fill the dialog with the plan from the live vehicle (REST: never a replayed sample), and
   *  keep it current while the dialog is open. */
  async _showPlan() {
    const text = $("arm-dialog-text");
    while (this.dialog.open && !this.armed) {
      try {
        const [st, tel] = await Promise.all([api.status(), api.telemetry()]);
        const plan = armPlan(st.modes, tel);
        text.textContent = plan.text;
        text.dataset.depthM = plan.depth === null ? "" : String(plan.depth);
        text.dataset.headingDeg = plan.heading === null ? "" : String(plan.heading);
      } catch (e) {
        text.textContent = `The station does not answer (${e.message}).`;
      }
      await new Promise((r) => setTimeout(r, 300));
    }
  }

  /** @param {boolean} arm */
  async _doArm(arm) {
    try {
      const st = arm ? await api.arm() : await api.disarm();
      if (st && typeof st === "object" && "armed" in st) this.onStatus(st);
      else this.setArmed(arm);
      // armed, but something the pilot must know (the dive not being recorded)
      if (arm && Array.isArray(st?.warnings) && st.warnings.length) this._error(`armed: ${st.warnings.join("; ")}`);
    } catch (e) {
      this._error(`${arm ? "arm" : "disarm"} failed: ${e.message}`);
    }
  }

  /** @param {boolean} armed */
  setArmed(armed) {
    this.armed = armed;
    this._renderModes();
    setAttr(this.armBtn, "data-armed", String(armed));
    setText(this.armBtn, armed ? "Disarm" : "Arm");
    setAttr(this.armBtn, "title", armed ? "Thrusters are enabled — click to disarm" : "Thrusters are disabled — click to arm");
  }

  /**
   * @param {ModeName} mode
   * @param {boolean} on
   */
  async setMode(mode, on) {
    this.pendingMode[mode] += 1;
    try {
      /** @type {Modes & {modes?: Modes}} */
      const res = await api.setModes({ [mode]: on });
      if (res && typeof res === "object") this.setModes(res.modes ?? res, true);
      this.err.textContent = "";
    } catch (e) {
      const msg = e instanceof ApiError && Array.isArray(e.detail) ? Object.values(e.fieldErrors()).join("; ") : e.message;
      this._error(`${mode.replace("_", " ")}: ${msg}`);
      this.setModes(this.modes, true);
    } finally {
      this.pendingMode[mode] -= 1;
    }
  }

  /**
   * Update the toggles (skipped for a mode whose change is in flight, or contradicting one a
   * command just confirmed (js/echo.js), unless forced: forced is a command's own answer).
   * @param {Partial<Modes> | null | undefined} modes
   * @param {boolean} [force]
   */
  setModes(modes, force = false) {
    if (!modes) return;
    for (const [mode, id] of MODE_TOGGLES) {
      const on = modes[mode];
      if (typeof on !== "boolean") continue;
      if (!force && (this.pendingMode[mode] > 0 || !this.echo.believe(mode, on, performance.now()))) continue;
      if (force) this.echo.confirmed(mode, on, performance.now());
      this.modes[mode] = on;
      /** @type {HTMLInputElement} */ ($(id)).checked = on;
    }
    this._renderModes();
  }

  /** Each switch row's state (data-state, its words, lit only while holding), from the
   *  station's armed state and modes as last reported. */
  _renderModes() {
    const now = acting({ armed: this.armed, ...this.modes });
    for (const [mode, id] of MODE_TOGGLES) {
      const axis = mode === "auto_depth" ? "depth" : "heading";
      const state = now[axis] ? "holding" : this.modes[mode] ? "on-arm" : "off";
      const row = /** @type {HTMLElement} */ ($(id).closest(".mode-row"));
      row.classList.toggle("on", state === "holding");
      setAttr(row, "data-state", state);
      const words = $(`auto-${axis}-state`);
      setText(words, MODE_STATES[state].text);
      setAttr(row, "title", MODE_STATES[state].title(axis));
    }
  }

  /** The targets the loops hold: "—" on an axis whose loop does not act (js/acting.js).
   * @param {Sample} sample */
  updateTargets(sample) {
    const s = shownSample(sample);
    setText($("auto-depth-target"), s.depth_ref_m === null ? "—" : `→ ${fmtQty(s.depth_ref_m, 2, "m")}`);
    setText($("auto-heading-target"), s.yaw_ref_deg === null ? "—" : `→ ${fmtHeading(s.yaw_ref_deg)}`);
  }

  /** @param {SetpointIn} sp one axis (the other is left as it is) */
  async setSetpoint(sp) {
    try {
      await api.setSetpoint(sp);
      const isDepth = "depth_m" in sp;
      const what = isDepth ? `depth ${fmtQty(sp.depth_m, 2, "m")}` : `heading ${fmtHeading(sp.yaw_deg)}`;
      const off = isDepth ? !this.modes.auto_depth : !this.modes.auto_heading;
      flash(this.err, `target ${what}${off ? ` (auto ${isDepth ? "depth" : "heading"} is off)` : ""}`, "ok", 3000);
      if ("depth_m" in sp) /** @type {HTMLInputElement} */ ($("setpoint-depth")).value = String(+(/** @type {number} */ (sp.depth_m)).toFixed(3));
      // the heading as the station holds it: -45 typed reads 315 once taken
      if ("yaw_deg" in sp) /** @type {HTMLInputElement} */ ($("setpoint-yaw")).value = String(headingValue(/** @type {number} */ (sp.yaw_deg), 1));
    } catch (e) {
      if (e instanceof ApiError && e.status === 422) {
        const fe = e.fieldErrors();
        if (fe.depth_m) $("setpoint-depth").classList.add("invalid");
        if (fe.yaw_deg) $("setpoint-yaw").classList.add("invalid");
        this._error(Object.values(fe).join("; ") || e.message);
      } else {
        this._error(`setpoint not sent: ${e.message}`);
      }
    }
  }
}
