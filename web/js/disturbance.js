// Simulator disturbances (only when status.simulated): extra buoyancy, damping scales, current.

import { api, ApiError } from "./api.js";
import { $, flash, parseNum } from "./dom.js";

const DOF = ["surge", "sway", "heave", "roll", "pitch", "yaw"];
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
      const b = parseNum($("dist-buoyancy").value);
      $("dist-buoyancy").value = String(+((Number.isFinite(b) ? b : 0) + FLOAT_N).toFixed(3));
      this.apply(this.read());
    });
    $("dist-preset-sheet").addEventListener("click", () => {
      $("dist-damping-yaw").value = String(SHEET_YAW_SCALE);
      this.apply(this.read());
    });
  }

  /** Called with each status: the panel (and its tab) exists only for the simulator. */
  setSimulated(sim) {
    if (sim === this.enabled) return;
    this.enabled = sim;
    if (sim) this.load();
  }

  read() {
    const n = (id) => parseNum($(id).value);
    return {
      buoyancy_n: n("dist-buoyancy"),
      damping_scale: Object.fromEntries(DOF.map((d) => [d, n(`dist-damping-${d}`)])),
      current_mps: ["x", "y", "z"].map((c) => n(`dist-current-${c}`)),
    };
  }

  fill(d) {
    if (!d) return;
    if (typeof d.buoyancy_n === "number") $("dist-buoyancy").value = String(d.buoyancy_n);
    for (const dof of DOF) {
      const v = d.damping_scale?.[dof];
      if (typeof v === "number") $(`dist-damping-${dof}`).value = String(v);
    }
    if (Array.isArray(d.current_mps)) ["x", "y", "z"].forEach((c, i) => { $(`dist-current-${c}`).value = String(d.current_mps[i] ?? 0); });
    this._markActive(d);
  }

  _markActive(d) {
    const off = d.buoyancy_n === 0 && DOF.every((k) => (d.damping_scale?.[k] ?? 1) === 1) && (d.current_mps || []).every((v) => v === 0);
    $("tab-disturbance").classList.toggle("tab-alert", !off);
    $("tab-disturbance").title = off ? "Simulator disturbances" : "Disturbances are active";
  }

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
