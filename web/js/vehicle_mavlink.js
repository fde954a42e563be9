// @ts-check
// A MAVLink (ArduSub) vehicle in the status bar: firmware, frame, the mode and armed state the
// vehicle itself reports, and the choice of who holds depth. Hidden on every other link.
//
// The mode select is the one place the vehicle's own depth hold (ALT_HOLD) is offered: it is
// labelled as the vehicle's, never chosen by the station on its own, and choosing it turns the
// station's auto-depth off (PUT /api/v1/vehicle/mode).
//
// The vehicle's pilot gain in force (ArduSub scales every command by it: 0.5 on a fresh
// vehicle), and, below full authority, the pilot's explicit choice to bring it to 1: a dialog
// says which parameters are written and which button is pressed before anything is sent
// (POST /api/v1/vehicle/authority). "Holds" says which loop holds depth and heading: the
// station's laws, or the vehicle's own (STABILIZE, ALT_HOLD).

import { request } from "./api.js";
import { $, toast } from "./dom.js";

/** @typedef {import("../types/wire").Status} Status */
/** @typedef {import("../types/wire").StatusLink} StatusLink */
/** @typedef {import("../types/wire").AuthorityPlan} AuthorityPlan */
/** @typedef {import("../types/wire").VehicleModeIn} VehicleModeIn */

export const VEHICLE_MODES = [
  ["MANUAL", "MANUAL: the station flies (NLPD+ topside)"],
  ["ALT_HOLD", "ALT_HOLD: the vehicle's own depth hold"],
  ["STABILIZE", "STABILIZE: the vehicle levels itself"],
];

export class MavlinkVehicle {
  constructor() {
    this.box = $("status-mavlink");
    this.facts = $("mavlink-facts");
    this.select = /** @type {HTMLSelectElement} */ ($("mavlink-mode"));
    for (const [value, label] of VEHICLE_MODES) {
      const o = document.createElement("option");
      o.value = value;
      o.textContent = label;
      this.select.append(o);
    }
    this.select.addEventListener("change", () => this.choose(this.select.value));
    this.gain = $("mavlink-gain");
    this.holds = $("mavlink-holds");
    this.authorityButton = $("mavlink-authority");
    this.authorityDialog = /** @type {HTMLDialogElement} */ ($("authority-dialog"));
    /** @type {StatusLink} */
    this.link = {};
    this.authorityButton.addEventListener("click", () => this.askAuthority());
    this.authorityDialog.addEventListener("close", () => {
      if (this.authorityDialog.returnValue === "confirm") this.fullAuthority();
    });
  }

  /**
   * What bringing the vehicle to gain 1 writes and presses, in words (exported for the tests).
   * @param {StatusLink | null | undefined} link
   */
  static authorityPlan(link) {
    const p = (link && link.params) || {};
    const writes = [];
    if ((p.JS_GAIN_MAX ?? 1) < 1) writes.push("JS_GAIN_MAX = 1");
    if ((p.JS_GAIN_DEFAULT ?? 0.5) !== 1) writes.push("JS_GAIN_DEFAULT = 1 (the gain at the next boot)");
    let button = null;
    for (let i = 0; i < 16; i++) if (p[`BTN${i}_FUNCTION`] === 42) { button = i; break; }
    const gain = link?.authority?.pilot_gain ?? 0.5;
    const lo = p.JS_GAIN_MIN ?? 0.25, hi = 1, steps = p.JS_GAIN_STEPS ?? 4;
    const presses = steps <= 1 ? 1 : Math.max(0, Math.ceil((hi - gain) / ((hi - lo) / (steps - 1)) - 1e-6));
    const press = button === null ? "no joystick button has gain_inc (BTNn_FUNCTION = 42): the gain changes at the next boot"
      : `presses button ${button} (gain_inc) ${presses} time${presses === 1 ? "" : "s"}`;
    return `Writes ${writes.length ? writes.join(" and ") : "no parameter"}, then ${press}. ` +
      `The gain is now ${Math.round(100 * gain)} %.`;
  }

  /** @param {StatusLink} link */
  static holdsText(link) {
    const h = link.holds || {};
    return `depth ${h.depth ?? "?"} · heading ${h.heading ?? "?"}`;
  }

  askAuthority() {
    $("authority-dialog-text").textContent = MavlinkVehicle.authorityPlan(this.link);
    this.authorityDialog.returnValue = "";
    this.authorityDialog.showModal();
    $("authority-cancel").focus();
  }

  async fullAuthority() {
    try {
      const plan = /** @type {AuthorityPlan} */ (await request("POST", "/vehicle/authority"));
      toast(`Pilot gain: ${plan.presses} press(es) of button ${plan.button}; wrote ${Object.keys(plan.writes).join(", ") || "nothing"}`);
    } catch (e) {
      toast(e.message, "err");
    }
  }

  /**
   * Text of the vehicle facts of a status's link block (exported for the tests).
   * @param {StatusLink} link
   */
  static describe(link) {
    const fw = link.firmware ? `ArduSub ${link.firmware}` : "ArduSub ?";
    const armed = link.vehicle_armed ? "armed" : "disarmed";
    return `${fw} · ${link.frame ?? "frame ?"} · ${link.mode ?? "?"} · vehicle ${armed}`;
  }

  /** @param {Status | null | undefined} st */
  render(st) {
    const link = (st && st.link) || {};
    const on = link.kind === "mavlink";
    this.box.hidden = !on;
    if (!on) return;
    this.facts.textContent = MavlinkVehicle.describe(link);
    this.facts.title = `system ${link.system_id ?? "?"} on ${link.url}; parser errors ${link.parser?.errors ?? 0}; ` +
      `other systems ${Object.keys(link.other_systems || {}).join(", ") || "none"}`;
    if (document.activeElement !== this.select && link.mode) this.select.value = link.mode;
    this.link = link;
    const a = link.authority || {};
    const g = a.pilot_gain;
    this.gain.textContent = g === null || g === undefined ? "?" : `${Math.round(100 * g)} %`;
    this.gain.dataset.gain = g === null || g === undefined ? "" : String(g);
    this.gain.classList.toggle("warn", g !== null && g !== undefined && g < 1);
    this.gain.title = `PilotGain from ${a.gain_source ?? "?"}; JS_THR_GAIN ${a.thr_gain ?? "?"}` +
      (a.input_hold ? "; INPUT HOLD ON" : "") + (a.roll_pitch ? "; ROLL/PITCH MODE ON" : "");
    this.authorityButton.hidden = !(g !== null && g !== undefined && g < 1) || !!link.vehicle_armed;
    this.holds.textContent = MavlinkVehicle.holdsText(link);
  }

  /** @param {string} mode one of VEHICLE_MODES (the station refuses any other) */
  async choose(mode) {
    try {
      await request("PUT", "/vehicle/mode", { mode });
      toast(mode === "ALT_HOLD" ? "Depth held by the vehicle (ALT_HOLD); station auto-depth off" : `Vehicle mode ${mode}`);
    } catch (e) {
      toast(e.message, "err");
    }
  }
}
