// @ts-check
// Simulator disturbances (only when status.simulated): extra buoyancy, damping scales, current.

import { api, ApiError } from "./api.js";
import { $, flash, parseNum } from "./dom.js";

/** @typedef {import("../types/wire").Disturbance} Disturbance */
/** What the form holds, as POST /sim/disturbance takes it (NaN where a field is not a number). */
/** @typedef {{buoyancy_n: number, damping_scale: {[dof: string]: number}, current_mps: number[]}} DisturbanceForm */

/** @param {string} id */
const input = (id) => /** @type {HTMLInputElement} */ ($(id));

const DOF = ["surge", "sway", "heave", "roll", "pitch", "yaw"];
/** @type {DisturbanceForm} */
export const NEUTRAL = {
  buoyancy_n: 0,
  damping_scale: { surge: 1, sway: 1, heave: 1, roll: 1, pitch: 1, yaw: 1 },
  current_mps: [0, 0, 0],
};
const FLOAT_N = 2.0; // one float's extra buoyancy per click
const SHEET_YAW_SCALE = 1.9;

export class DisturbancePanel {
  constructor() {
    this.enabled = false;
    this.form = $("dist-form");
    this.msg = $("dist-message");
    this.err = $("dist-error");
    this.form.addEventListener("submit", (e) => {
      e.preventDefault();
      this.apply(this.read());
    });
    $("dist-clear").addEventListener("click", () => this.apply(structuredClone(NEUTRAL), "cleared"));
    $("dist-preset-float").addEventListener("click", () => {
      const b = parseNum(input("dist-buoyancy").value);
      input("dist-buoyancy").value = String(+((Number.isFinite(b) ? b : 0) + FLOAT_N).toFixed(3));
      this.apply(this.read());
    });
    $("dist-preset-sheet").addEventListener("click", () => {
      input("dist-damping-yaw").value = String(SHEET_YAW_SCALE);
      this.apply(this.read());
    });
  }

  /**
   * Called with each status: the panel (and its tab) exists only for the simulator.
   * @param {boolean} sim
   */
  setSimulated(sim) {
    if (sim === this.enabled) return;
    this.enabled = sim;
    if (sim) this.load();
  }

  /** @returns {DisturbanceForm} */
  read() {
    /** @param {string} id */
    const n = (id) => parseNum(input(id).value);
    return {
      buoyancy_n: n("dist-buoyancy"),
      damping_scale: Object.fromEntries(DOF.map((d) => [d, n(`dist-damping-${d}`)])),
      current_mps: ["x", "y", "z"].map((c) => n(`dist-current-${c}`)),
    };
  }

  /** @param {Partial<DisturbanceForm> | null | undefined} d */
  fill(d) {
    if (!d) return;
    if (typeof d.buoyancy_n === "number") input("dist-buoyancy").value = String(d.buoyancy_n);
    for (const dof of DOF) {
      const v = d.damping_scale?.[dof];
      if (typeof v === "number") input(`dist-damping-${dof}`).value = String(v);
    }
    const current = d.current_mps;
    if (Array.isArray(current)) ["x", "y", "z"].forEach((c, i) => { input(`dist-current-${c}`).value = String(current[i] ?? 0); });
    this._markActive(d);
  }

  /** @param {Partial<DisturbanceForm>} d */
  _markActive(d) {
    const off = d.buoyancy_n === 0 && DOF.every((k) => (d.damping_scale?.[k] ?? 1) === 1) && (d.current_mps || []).every((v) => v === 0);
    $("tab-disturbance").classList.toggle("tab-alert", !off);
    $("tab-disturbance").title = off ? "Simulator disturbances" : "Disturbances are active";
  }

  /**
   * @param {DisturbanceForm} d
   * @returns {string[]}
   */
  validate(d) {
    const errs = [];
    if (!Number.isFinite(d.buoyancy_n)) errs.push("buoyancy must be a number");
    for (const k of DOF) if (!(d.damping_scale[k] > 0)) errs.push(`${k} damping scale must be a number > 0`);
    d.current_mps.forEach((v, i) => { if (!Number.isFinite(v)) errs.push(`current ${"xyz"[i]} must be a number`); });
    return errs;
  }

  async load() {
    try {
      this.fill(await api.disturbance());
    } catch (e) {
      if (!(e instanceof ApiError && e.status === 409)) flash(this.msg, `unavailable: ${e.message}`, "err", 0);
    }
  }

  /**
   * @param {DisturbanceForm} d
   * @param {string} [okText]
   */
  async apply(d, okText = "applied") {
    const errs = this.validate(d);
    this.err.textContent = errs.join("; ");
    if (errs.length) return;
    try {
      const res = await api.setDisturbance(d);
      this.fill(res && typeof res === "object" && "buoyancy_n" in res ? res : d);
      flash(this.msg, okText, "ok", 3000);
    } catch (e) {
      if (e instanceof ApiError && e.status === 422) {
        this.err.textContent = Object.values(e.fieldErrors()).join("; ") || e.message;
      } else {
        this.err.textContent = `not applied: ${e.message}`;
      }
    }
  }
}
