// @ts-check
// The guided Case 2 assistant of the Tuning tab (POST /api/v1/tuning/guided, gcs/tuning/guided.py):
// the station proposes each step's gains, runs the experiment on the live vehicle, and says what
// the telemetry showed (amplitude, period, decay per cycle); the pilot accepts (optionally with
// a value of their own), undoes, aborts (the gains before are restored) or finishes.
//
// Hooks: guided-axis, guided-setpoint, guided-step, guided-dp, guided-start, guided-state
// (data-state = the session's state), guided-rule (the detection rule, from the station),
// guided-proposal (data-phase), guided-why, guided-field, guided-value, guided-live (the running
// experiment's progress), guided-accept, guided-undo, guided-abort, guided-finish,
// guided-message, guided-steps (rows [testid] guided-step-N with data-phase, data-sustained).

import { request } from "./api.js";
import { $, el } from "./dom.js";
import { fmtSig } from "./format.js";
import { fieldNumber, showNumber } from "./number_field.js";

/** @typedef {import("../types/wire").GuidedSession} GuidedSession */
/** @typedef {import("../types/wire").GuidedIn} GuidedIn */
/** @typedef {import("../types/wire").GuidedActionIn} GuidedActionIn */

/** @param {string} id */
const input = (id) => /** @type {HTMLInputElement} */ ($(id));
/** @param {string} id */
const button = (id) => /** @type {HTMLButtonElement} */ ($(id));

const api = {
  /** @returns {Promise<GuidedSession>} */
  session: () => /** @type {Promise<GuidedSession>} */ (request("GET", "/tuning/guided")),
  /** @type {(body: GuidedIn) => Promise<GuidedSession>} */
  start: (body) => /** @type {Promise<GuidedSession>} */ (request("POST", "/tuning/guided", body)),
  /** @type {(action: GuidedActionIn["action"], value?: number) => Promise<GuidedSession>} */
  act: (action, value) => /** @type {Promise<GuidedSession>} */ (request("POST", "/tuning/guided/action", value === undefined ? { action } : { action, value })),
};

/** @type {{[phase: string]: string}} */
const PHASE_NAMES = { raise_b_p: "raise b_p", raise_b_d: "raise b_d", mu_p: "adjust μ_p", done: "done" };
/** @param {number | null | undefined} v */
const n3 = (v) => fmtSig(v, 3);

/**
 * The detection rule in words, from the session's own parameters.
 * @param {GuidedSession["detection"]} det
 */
export function ruleText(det) {
  return `An oscillation is counted from half-cycles of at least ${det.threshold} ${det.unit} (half peak-to-trough, ` +
    `found by prominence). Sustained: at least ${det.min_cycles} full cycles, each at least ${det.sustained_decay} ` +
    `times the one before, still going at the end of the window. Died down: at most ${det.died_half_cycles} ` +
    `half-cycles above the threshold. The period is twice the mean time between alternate extrema.`;
}

export class GuidedPanel {
  constructor() {
    /** @type {GuidedSession | null} */
    this.session = null;
    $("guided-start").addEventListener("click", () => this.start());
    $("guided-accept").addEventListener("click", () => this.act("accept"));
    $("guided-undo").addEventListener("click", () => this.act("undo"));
    $("guided-abort").addEventListener("click", () => this.act("abort"));
    $("guided-finish").addEventListener("click", () => this.act("finish"));
    this._poll = setInterval(() => this._refresh(), 1000);
  }

  async load() {
    try { this.onSession(await api.session()); } catch { /* no session yet (404) */ }
  }

  async _refresh() {
    if (this.session && ["settling", "running", "finishing"].includes(this.session.state)) await this.load();
  }

  async start() {
    /** @param {string} id */
    const num = (id) => (input(id).value.trim() === "" ? undefined : Number(input(id).value));
    /** @type {GuidedIn} */
    const body = { axis: /** @type {GuidedIn["axis"]} */ (/** @type {HTMLSelectElement} */ ($("guided-axis")).value), setpoint: num("guided-setpoint"), step: num("guided-step"), d_p: num("guided-dp") };
    for (const k of /** @type {(keyof GuidedIn)[]} */ (Object.keys(body))) if (body[k] === undefined) delete body[k];
    try {
      this.onSession(await api.start(body));
    } catch (e) {
      this._say(e.message, "err");
    }
  }

  /** @param {GuidedActionIn["action"]} action */
  async act(action) {
    /** @type {number | undefined} */
    let value;
    if (action === "accept" && this.session?.proposal?.field) {
      const typed = fieldNumber(input("guided-value")); // the whole proposed value unless another was typed
      if (input("guided-value").value.trim() !== "" && typed !== this.session.proposal.value) value = typed;
    }
    try {
      this.onSession(await api.act(action, value));
    } catch (e) {
      this._say(e.message, "err");
    }
  }

  /**
   * @param {string} text
   * @param {string} [kind]
   */
  _say(text, kind = "ok") {
    const m = $("guided-message");
    m.textContent = text;
    m.dataset.kind = kind;
  }

  /**
   * A session's state (GET, POST answers and the websocket's {"type": "tuning", "guided"}).
   * @param {GuidedSession} s
   */
  onSession(s) {
    const valueFocused = document.activeElement === $("guided-value");
    const prevProposal = JSON.stringify(this.session?.proposal ?? null);
    this.session = s;
    const active = ["ready", "settling", "running", "finishing"].includes(s.state);
    const st = $("guided-state");
    st.dataset.state = s.state;
    st.textContent = `${s.axis}: ${s.state}`;
    $("guided-rule").textContent = ruleText(s.detection);
    const ready = s.state === "ready";
    button("guided-accept").disabled = !ready;
    button("guided-undo").disabled = !ready || s.steps.length === 0;
    button("guided-finish").disabled = !ready;
    button("guided-abort").disabled = !active;
    button("guided-start").disabled = active;
    this._say(s.message, s.state === "failed" ? "err" : "ok");
    const p = s.proposal;
    const box = $("guided-proposal");
    box.hidden = !p;
    if (p) {
      box.dataset.phase = p.phase;
      $("guided-why").textContent = `${PHASE_NAMES[p.phase]}: ${p.why}`;
      $("guided-field").textContent = p.field ?? "";
      $("guided-value").hidden = !p.field;
      if (!valueFocused && JSON.stringify(p) !== prevProposal) showNumber(input("guided-value"), p.value);
    }
    const live = /** @type {HTMLProgressElement} */ ($("guided-live"));
    live.max = s.live?.duration_s ?? 1;
    live.value = s.live?.t ?? 0;
    const unit = s.detection.unit;
    /** @type {HTMLTableElement} */ ($("guided-steps")).tBodies[0].replaceChildren(...s.steps.map((x) => {
      const o = x.oscillation;
      const seen = x.outcome !== "ok" ? x.outcome : o.sustained ? "sustained" : o.died_down ? "died down" : "decaying";
      return el("tr", { "data-testid": `guided-step-${x.index}`, "data-phase": x.phase, "data-sustained": String(o.sustained) },
        el("td", { text: String(x.index) }), el("td", { text: PHASE_NAMES[x.phase] }),
        el("td", { class: "mono", text: `${x.field} = ${n3(x.value)}` }),
        el("td", { class: "mono", text: `${n3(o.amplitude)} ${unit}` }),
        el("td", { class: "mono", text: o.period_s === null ? "—" : `${n3(o.period_s)} s` }),
        el("td", { class: "mono", text: n3(o.decay_per_cycle) }), el("td", { text: seen }),
        el("td", { class: "mono", text: n3(x.istse) }));
    }));
  }
}
