// @ts-check
// The alarm panel: the station's alarms that a pilot must see (GET /api/v1/alarms), critical
// ones staying until a pilot acknowledges them (POST /api/v1/alarms/ack), and the history of
// alarms and station events, newest first, scrollable. Observers see the same list without the
// acknowledge buttons (the station refuses them anyway). An optional audible alert (Web Audio)
// beeps every few seconds while a critical alarm waits for an acknowledgement. Times are vehicle
// time, the dashboard's one time base (as the charts write it), with the wall clock on hover.

import { request } from "./api.js";
import { $, el } from "./dom.js";
import { LeaseFolder, foldLine } from "./lease_history.js";
import { fmtVehicleTime, fmtWallClock } from "./format.js";

const POLL_MS = 1000;
const HISTORY_MAX = 500;
const BEEP_EVERY_MS = 2500;
const SOUND_KEY = "gcs-alarm-sound";

/** @typedef {import("../types/wire").PanelAlarm} PanelAlarm */
/** @typedef {import("../types/wire").AlarmsAnswer} AlarmsAnswer */
/** @typedef {import("../types/wire").AckAnswer} AckAnswer */
/** @typedef {import("../types/wire").StationEvent} StationEvent */
/** @typedef {{wall: number, t: number | null | undefined, severity: string, text: string}} HistoryLine */

/** A moment as the panel writes it: vehicle time, the wall clock in its title.
 * @param {string} cls
 * @param {number | null | undefined} t vehicle time (s)
 * @param {unknown} wall seconds since the epoch
 * @param {string} [prefix] words before the time ("cleared ") */
function timeSpan(cls, t, wall, prefix = "") {
  return el("span", { class: cls, text: `${prefix}${fmtVehicleTime(t)}`, title: `wall clock ${fmtWallClock(wall)}` });
}

export class AlarmPanel {
  /** @param {import("../types/globals").GcsHandle} gcs */
  constructor(gcs) {
    this.gcs = gcs;
    this.card = $("alarm-panel");
    this.list = $("alarm-list");
    this.history = $("alarm-history");
    this.sound = /** @type {HTMLInputElement} */ ($("alarm-sound"));
    this.ackAll = $("alarm-ack-all");
    /** @type {PanelAlarm[]} */
    this.rows = [];
    this.afterAlarm = 0;
    this.afterEvent = 0;
    this.leases = new LeaseFolder(); // one line for a pilot's repeated lease moves
    this.beeps = 0;
    /** @type {AudioContext | null} */
    this.audio = null;
    this._key = "";
    try { this.sound.checked = localStorage.getItem(SOUND_KEY) === "1"; } catch { /* private mode */ }
    this.sound.addEventListener("change", () => {
      try { localStorage.setItem(SOUND_KEY, this.sound.checked ? "1" : "0"); } catch { /* ignore */ }
      if (this.sound.checked) this._audio()?.resume?.(); // a user gesture: the browser lets it play
    });
    this.ackAll.addEventListener("click", () => this.acknowledge(null));
    gcs.socket.on("status", (st) => { if (Array.isArray(st?.alarm_panel)) this.render(st.alarm_panel); });
    this.poll();
    setInterval(() => this.poll(), POLL_MS);
    setInterval(() => this._beepIfWaiting(), BEEP_EVERY_MS);
  }

  get observer() {
    return document.body.dataset.role === "observer";
  }

  async poll() {
    try {
      const [alarms, events] = /** @type {[AlarmsAnswer, StationEvent[]]} */ (await Promise.all([
        request("GET", `/alarms?after=${this.afterAlarm}`),
        request("GET", `/events?after=${this.afterEvent}`),
      ]));
      this.render(alarms.panel);
      /** @type {HistoryLine[]} */
      const lines = [];
      for (const h of alarms.history) {
        this.afterAlarm = Math.max(this.afterAlarm, h.id);
        lines.push({ wall: h.wall_time, t: h.t, severity: h.severity, text: `${h.code} ${h.what}${h.by ? ` by ${h.by}` : ""}: ${h.message}` });
      }
      for (const e of events) {
        this.afterEvent = Math.max(this.afterEvent, e.id);
        lines.push({ wall: e.wall_time, t: e.t, severity: e.severity, text: `${e.code}: ${e.message}` });
      }
      lines.sort((a, b) => a.wall - b.wall);
      for (const l of lines) this._historyLine(l);
    } catch { /* the status bar says when the station is unreachable */ }
  }

  /** @param {HistoryLine} line */
  _historyLine({ wall, t, severity, text }) {
    const run = this.leases.add(text, wall);
    const n = Number(this.history.dataset.count || 0) + 1;
    this.history.dataset.count = String(n);
    const item = el("li", { class: `hist hist-${severity || "info"}`, "data-testid": `history-${n}` },
      timeSpan("hist-time mono muted", t, wall), " ", el("span", { text }));
    this.history.prepend(item);
    if (run) foldLine(item, run);
    while (this.history.childElementCount > HISTORY_MAX) /** @type {Element} */ (this.history.lastElementChild).remove();
  }

  /** @param {PanelAlarm[]} rows */
  render(rows) {
    const key = JSON.stringify([rows, this.observer]);
    if (key === this._key) return;
    this._key = key;
    this.rows = rows;
    const waiting = rows.filter((r) => r.needs_ack);
    this.card.dataset.unacked = String(waiting.length);
    this.card.classList.toggle("alarm-waiting", waiting.length > 0);
    this.ackAll.hidden = this.observer || waiting.length < 2;
    const items = rows.map((r) => {
      const ack = r.acknowledged ? ` · ack ${r.acknowledged_by ?? ""}` : "";
      const state = r.active ? el("span", { class: "alarm-state small muted", text: `active${ack}` })
        : timeSpan("alarm-state small muted", r.cleared_t, r.cleared_at, "cleared ");
      return el("li", {
        class: `alarm-row alarm-row-${r.severity}`, "data-testid": `alarm-row-${r.code}`,
        dataset: { severity: r.severity, active: String(r.active), needsAck: String(r.needs_ack), code: r.code },
      },
      el("span", { class: `alarm-sev alarm-${r.severity}`, text: r.severity.toUpperCase() }),
      timeSpan("alarm-time mono", r.t, r.since),
      el("span", { class: "alarm-msg", text: r.message || r.code, title: r.code }),
      state,
      r.needs_ack && !this.observer
        ? el("button", { class: "btn btn-sm btn-warn", "data-testid": `alarm-ack-${r.code}`, onclick: () => this.acknowledge(r.code) }, "Acknowledge")
        : null);
    });
    if (!items.length) items.push(el("li", { class: "muted small", id: "alarm-none", text: "no alarms" }));
    this.list.replaceChildren(...items);
  }

  /** @param {string | null} code one alarm, or null for all */
  async acknowledge(code) {
    try {
      const r = /** @type {AckAnswer} */ (await request("POST", "/alarms/ack", code ? { code } : {}));
      this.render(r.panel);
    } catch (e) {
      this.list.prepend(el("li", { class: "form-error", text: `acknowledge failed: ${e.message}` }));
    }
  }

  /** @returns {AudioContext | null} */
  _audio() {
    if (this.audio) return this.audio;
    const Ctx = window.AudioContext || window.webkitAudioContext;
    if (!Ctx) return null;
    this.audio = new Ctx();
    return this.audio;
  }

  /** Two short tones while a critical alarm waits and the alert is on. */
  _beepIfWaiting() {
    if (!this.sound.checked || !this.rows.some((r) => r.needs_ack)) return;
    const ctx = this._audio();
    if (!ctx) return;
    const t0 = ctx.currentTime;
    for (const [dt, f] of [[0, 880], [0.25, 660]]) {
      const osc = ctx.createOscillator();
      const gain = ctx.createGain();
      osc.frequency.value = f;
      gain.gain.setValueAtTime(0.0001, t0 + dt);
      gain.gain.exponentialRampToValueAtTime(0.25, t0 + dt + 0.02);
      gain.gain.exponentialRampToValueAtTime(0.0001, t0 + dt + 0.2);
      osc.connect(gain).connect(ctx.destination);
      osc.start(t0 + dt);
      osc.stop(t0 + dt + 0.22);
    }
    this.beeps += 1;
    this.sound.dataset.beeps = String(this.beeps);
  }
}
