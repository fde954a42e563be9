// @ts-check
// The status bar: link, station websocket, armed, loop timing, vehicle time, alarms.

import { $, el, fmt, setAttr, setText } from "./dom.js";
import { fmtVehicleTime, fmtWallClock } from "./format.js";

/** @typedef {import("../types/wire").Status} Status */
/** @typedef {import("../types/wire").Alarm} Alarm */

/** @type {{[severity: string]: number}} */
const SEVERITY_ORDER = { critical: 0, warning: 1, info: 2 };
const MAX_CHIPS = 4;

/**
 * What the status bar lists: the active alarms, and those the alarm panel still holds for an
 * acknowledgement after they cleared (so the bar never says "no alarms" beside a panel asking
 * for one).
 * @param {Status} st
 * @returns {Alarm[]}
 */
export function shownAlarms(st) {
  const active = Array.isArray(st.alarms) ? st.alarms : [];
  const codes = new Set(active.map((a) => a.code));
  const waiting = (Array.isArray(st.alarm_panel) ? st.alarm_panel : [])
    .filter((p) => p.needs_ack && !p.acknowledged && !p.active && !codes.has(p.code))
    .map((p) => ({ code: p.code, severity: p.severity, message: `${p.message} (cleared: acknowledge)` }));
  return [...active, ...waiting];
}

export class StatusBar {
  constructor() {
    this.link = $("status-link");
    this.ws = $("status-ws");
    this.armed = $("status-armed");
    this.loop = $("status-loop");
    this.time = $("status-time");
    this.alarms = $("status-alarms");
    this.sim = $("status-sim");
    this.vehicle = $("status-vehicle");
    this.stale = $("telemetry-stale");
    this._alarmKey = "";
    /** @type {number | undefined} */
    this._scale = undefined;
  }

  /** @param {Status | null | undefined} st */
  render(st) {
    if (!st) return;
    const link = st.link || {};
    this.link.dataset.ok = String(!!link.ok);
    txt(this.link).textContent = `${link.kind ?? "?"} · ${link.ok ? "ok" : "down"}`;
    this.setArmed(!!st.armed);
    const lp = st.loop || {};
    const over = Number(lp.overruns) || 0;
    this.loop.textContent = `${fmt(lp.rate_hz, 0)} Hz · p99 ${fmt(lp.jitter_p99_ms, 1)} ms${over ? ` · ${over} overrun${over === 1 ? "" : "s"}` : ""}`;
    const extra = [
      typeof lp.jitter_max_ms === "number" ? `max ${fmt(lp.jitter_max_ms, 2)} ms` : "",
      typeof lp.tick_p99_ms === "number" ? `tick p99 ${fmt(lp.tick_p99_ms, 2)} ms` : "",
      typeof lp.missed_deadlines === "number" ? `missed deadlines ${lp.missed_deadlines}` : "",
    ].filter(Boolean).join("; ");
    this.loop.title = `jitter p50 ${fmt(lp.jitter_p50_ms, 2)} ms, p99 ${fmt(lp.jitter_p99_ms, 2)} ms; ticks ${lp.ticks ?? "—"}; overruns ${over}${extra ? `; ${extra}` : ""}`;
    // orange while an overrun is recent (the station's loop_overrun alarm, 5 s), not for the
    // rest of the run: the count stays in the text and the tooltip
    const recentOverrun = Array.isArray(st.alarms) && st.alarms.some((a) => a.code === "loop_overrun");
    this.loop.classList.toggle("warn", recentOverrun || /** @type {number} */ (lp.jitter_p99_ms) > 10);
    this.setTime(st.t, st.time_scale);
    this.sim.hidden = !st.simulated;
    if (st.vehicle) this.vehicle.textContent = String(st.vehicle).toUpperCase();
    this.renderAlarms(shownAlarms(st));
  }

  /** The station does not answer at all: what we last knew is no longer current. */
  unreachable() {
    this.link.dataset.ok = "false";
    txt(this.link).textContent = "station unreachable";
  }

  /** @param {boolean} armed */
  setArmed(armed) {
    setAttr(this.armed, "data-armed", String(armed));
    setText(this.armed, armed ? "ARMED" : "DISARMED");
  }

  /**
   * Vehicle time, the dashboard's one time base (as the charts and the alarm panel write it);
   * the wall clock in the tooltip.
   * @param {unknown} t vehicle time (s)
   * @param {number} [scale] the station's time scale
   */
  setTime(t, scale) {
    if (typeof t !== "number") return;
    this._scale = scale ?? this._scale ?? 1;
    const sc = this._scale !== 1 ? ` ×${this._scale}` : "";
    setText(this.time, `${fmtVehicleTime(t, 1)}${sc}`);
    setAttr(this.time, "title", `vehicle time ${t.toFixed(1)} s${sc ? `, time scale ${this._scale}` : ""}; wall clock ${fmtWallClock(Date.now() / 1000)}`);
  }

  /** @param {Alarm[]} alarms */
  renderAlarms(alarms) {
    const key = JSON.stringify(alarms);
    if (key === this._alarmKey) return;
    this._alarmKey = key;
    const sorted = [...alarms].sort((a, b) => (SEVERITY_ORDER[a.severity] ?? 3) - (SEVERITY_ORDER[b.severity] ?? 3));
    this.alarms.replaceChildren();
    if (!sorted.length) {
      this.alarms.append(el("span", { class: "alarm-none muted small", text: "no alarms" }));
      return;
    }
    for (const a of sorted.slice(0, MAX_CHIPS)) {
      this.alarms.append(el("span", {
        class: `alarm alarm-${a.severity || "info"}`, "data-testid": `alarm-${a.code}`,
        dataset: { severity: a.severity || "info", code: a.code }, title: `${a.code}: ${a.message}`, text: a.message || a.code,
      }));
    }
    if (sorted.length > MAX_CHIPS) {
      const rest = sorted.slice(MAX_CHIPS);
      this.alarms.append(el("span", { class: "alarm alarm-more", title: rest.map((a) => `${a.severity}: ${a.message}`).join("\n"), text: `+${rest.length}` }));
    }
  }

  /**
   * @param {string} state
   * @param {string} [detail]
   */
  renderSocket(state, detail = "") {
    this.ws.dataset.state = state;
    txt(this.ws).textContent = state === "open" ? "connected" : state === "connecting" ? "connecting" : "disconnected";
    this.ws.title = detail;
  }

  /** "TELEMETRY STALE" when samples stopped coming; "REPLAY PAUSED" when a paused replay
   *  is why none come.
   * @param {boolean} stale
   * @param {boolean} [paused] */
  setStale(stale, paused = false) {
    this.stale.hidden = !stale && !paused;
    const kind = paused ? "paused" : "stale";
    if (this.stale.dataset.kind !== kind) {
      this.stale.dataset.kind = kind;
      this.stale.textContent = paused ? "REPLAY PAUSED" : "TELEMETRY STALE";
    }
  }
}

/**
 * The `.txt` part of a status bar item (index.html has one in each).
 * @param {HTMLElement} item
 */
function txt(item) {
  return /** @type {HTMLElement} */ (item.querySelector(".txt"));
}
