// A MAVLink (ArduSub) vehicle in the status bar: firmware, frame, the mode and armed state the
// vehicle itself reports, and the choice of who holds depth. Hidden on every other link.
//
// The mode select is the one place the vehicle's own depth hold (ALT_HOLD) is offered: it is
// labelled as the vehicle's, never chosen by the station on its own, and choosing it turns the
// station's auto-depth off (PUT /api/v1/vehicle/mode).

import { request } from "./api.js";
import { $, toast } from "./dom.js";

export const VEHICLE_MODES = [
  ["MANUAL", "MANUAL: the station flies (NLPD+ topside)"],
  ["ALT_HOLD", "ALT_HOLD: the vehicle's own depth hold"],
  ["STABILIZE", "STABILIZE: the vehicle levels itself"],
];

export class MavlinkVehicle {
  constructor() {
    this.box = $("status-mavlink");
    this.facts = $("mavlink-facts");
    this.select = $("mavlink-mode");
    for (const [value, label] of VEHICLE_MODES) {
      const o = document.createElement("option");
      o.value = value;
      o.textContent = label;
      this.select.append(o);
    }
    this.select.addEventListener("change", () => this.choose(this.select.value));
  }

  /** Text of the vehicle facts of a status's link block (exported for the tests). */
  static describe(link) {
    const fw = link.firmware ? `ArduSub ${link.firmware}` : "ArduSub ?";
    const armed = link.vehicle_armed ? "armed" : "disarmed";
    return `${fw} · ${link.frame ?? "frame ?"} · ${link.mode ?? "?"} · vehicle ${armed}`;
  }

  render(st) {
    const link = (st && st.link) || {};
    const on = link.kind === "mavlink";
    this.box.hidden = !on;
    if (!on) return;
    this.facts.textContent = MavlinkVehicle.describe(link);
    this.facts.title = `system ${link.system_id ?? "?"} on ${link.url}; parser errors ${link.parser?.errors ?? 0}; ` +
      `other systems ${Object.keys(link.other_systems || {}).join(", ") || "none"}`;
    if (document.activeElement !== this.select && link.mode) this.select.value = link.mode;
  }

  async choose(mode) {
    try {
      await request("PUT", "/vehicle/mode", { mode });
      toast(mode === "ALT_HOLD" ? "Depth held by the vehicle (ALT_HOLD); station auto-depth off" : `Vehicle mode ${mode}`);
    } catch (e) {
      toast(e.message, "error");
    }
  }
}
