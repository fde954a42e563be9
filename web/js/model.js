// @ts-check
// The Model tab: fly the identification manoeuvre, identify a recorded dive, compare the vehicle
// file's parameters with the identified ones (95 % intervals, verdicts), and use them for control.
//
// The station does the work: POST /api/v1/identification flies the manoeuvre, POST
// /api/v1/recordings/{id}/identify runs `gcs identify` on a dive in a process of its own, PUT
// /api/v1/model makes an identified overlay the controller's nominal model (lease and validation
// like the gains; refused while a trajectory runs), DELETE /api/v1/model goes back to the file.
//
// Whether the manoeuvre flies is the station's to say (GET /api/v1/identification: flying, or how
// the last one ended: completed, aborted, disarmed, lost), polled every second while the tab is
// shown, so the tab says the truth after a reload, for a manoeuvre a mission started, and once
// the manoeuvre ends, is aborted or the vehicle disarms. The dive picker offers the complete
// dives that are not short (a dive under 10 s cannot be identified) and shows the newest, unless
// the user chose another one (dive_choice.js); it follows the list as dives appear.
//
// Loaded by index.html after main.js; it owns its tab button and panel (tab-model, panel-model)
// and hides them when another tab of the bar is chosen.
//
// Test hooks: tab-model, panel-model; manoeuvre form model-axis-heave, model-axis-yaw, model-depth,
// model-depth-amp, model-yaw-amp, model-duration, model-start, model-start-error;
// model-start-message (the station's account of the manoeuvre; data-state none|flying|completed|
// aborted|disarmed|lost); model-dive (select of complete dives, newest first; data-chosen = the
// user's explicit choice, empty while it follows the newest), model-dives-refresh, model-identify,
// model-identify-status;
// model-origin (data-origin="vehicle file|overlay"), model-table (tbody; rows [testid]
// model-row-AXIS-PARAM with cells .m-file .m-used .m-identified .m-ci .m-verdict), model-axis-verdicts,
// model-use (enabled once a dive is identified), model-revert, model-message, model-error.

import { request } from "./api.js";
import { chooseDive, choiceOf } from "./dive_choice.js";
import { $, el } from "./dom.js";

/** @typedef {import("../types/wire").ModelState} ModelState */
/** @typedef {import("../types/wire").IdentifyReport} IdentifyReport */
/** @typedef {import("../types/wire").IdentificationIn} IdentificationIn */
/** @typedef {import("../types/wire").DiveRow} DiveRow */
/** @typedef {import("../types/wire").IdentifiedParameter} IdentifiedParameter */
/** @typedef {import("../types/wire").ManoeuvreState} ManoeuvreState */
/** A parameter of the model state as modelRows reads it (an interval may be missing). */
/** @typedef {Omit<import("../types/wire").ModelParameter, "ci95"> & {ci95?: number[] | null}} ModelParameterIn */
/**
 * A row of the model table.
 * @typedef {{axis: string, name: string, unit: string, symbol: string, file: number | null, used: number | null,
 *   usedSource: string, identified: number | null, ci95: number[] | null, verdict: string, trusted: boolean | null}} ModelRow
 */

/** @param {string} id */
const input = (id) => /** @type {HTMLInputElement} */ ($(id));

/** @type {{[param: string]: string}} */
export const PARAM_LABELS = {
  inertia: "inertia",
  linear_damping: "linear damping",
  quadratic_damping: "quadratic damping",
  net_buoyancy: "net buoyancy",
  time_constant: "thruster lag",
};

/**
 * Significant figures, or a dash.
 * @param {unknown} x
 * @param {number} [n]
 */
export function sig(x, n = 4) {
  return typeof x === "number" && Number.isFinite(x) ? String(Number(x.toPrecision(n))) : "—";
}

/**
 * The table's rows: every parameter of the station's model state (file value, value in use),
 * with the identified value, interval and verdict of a report when there is one.
 * @param {{parameters?: {[axis: string]: {[param: string]: ModelParameterIn}}} | null | undefined} state
 * @param {{axes?: {[axis: string]: {parameters?: {[param: string]: Pick<IdentifiedParameter, "value" | "verdict" | "trusted"> & {ci95: number[]}}}}} | null | undefined} report
 * @returns {ModelRow[]}
 */
export function modelRows(state, report) {
  /** @type {ModelRow[]} */
  const rows = [];
  const params = state?.parameters ?? {};
  for (const [axis, table] of Object.entries(params)) {
    for (const [name, p] of Object.entries(table)) {
      const id = report?.axes?.[axis]?.parameters?.[name] ?? null;
      rows.push({
        axis, name, unit: p.unit, symbol: p.symbol,
        file: p.file, used: p.value, usedSource: p.source,
        identified: id ? id.value : null, ci95: id ? id.ci95 : p.ci95?.length === 2 ? p.ci95 : null,
        verdict: id ? id.verdict : "", trusted: id ? id.trusted : null,
      });
    }
  }
  return rows;
}

/** How often the shown tab asks the station about the manoeuvre, and about the dives (ms). */
export const MANOEUVRE_POLL_MS = 1000;
export const DIVES_POLL_MS = 3000;

/**
 * The dives the picker offers: complete, not short, newest first (as the station lists them).
 * @param {DiveRow[]} dives
 */
export function identifiable(dives) {
  return dives.filter((d) => d.complete && !d.short);
}

export class ModelPanel {
  constructor() {
    /** @type {ModelState | null} */
    this.state = null;
    /** @type {IdentifyReport | null} */
    this.report = null;
    /** the dive the user chose in the picker (null: the newest) */
    /** @type {string | null} */
    this.chosen = null;
    /** @type {DiveRow[]} */
    this.offered = [];
    /** the manoeuvre as the station last said */
    /** @type {ManoeuvreState | null} */
    this.manoeuvre = null;
    /** @type {ReturnType<typeof setInterval> | 0} */
    this._timer = 0;
    this._polls = 0;
    this.tab = $("tab-model");
    this.panel = $("panel-model");
    this.tab.addEventListener("click", () => this.show());
    for (const t of document.querySelectorAll(".tools .tabs .tab")) {
      if (t !== this.tab) t.addEventListener("click", () => this.hide());
    }
    $("model-start").addEventListener("click", () => this.start());
    $("model-identify").addEventListener("click", () => this.identify());
    $("model-dives-refresh").addEventListener("click", () => this.loadDives());
    $("model-dive").addEventListener("change", () => {
      const sel = /** @type {HTMLSelectElement} */ ($("model-dive"));
      this.chosen = choiceOf(this.offered, sel.value);
      sel.dataset.chosen = this.chosen ?? "";
    });
    $("model-use").addEventListener("click", () => this.use());
    $("model-revert").addEventListener("click", () => this.revert());
  }

  show() {
    for (const t of document.querySelectorAll(".tools .tabs .tab")) t.setAttribute("aria-selected", String(t === this.tab));
    for (const p of /** @type {NodeListOf<HTMLElement>} */ (document.querySelectorAll(".tools .tab-panel"))) p.hidden = p !== this.panel;
    this.refresh();
    this.loadDives();
    this.pollManoeuvre();
    if (!this._timer) this._timer = setInterval(() => this.poll(), MANOEUVRE_POLL_MS);
  }

  hide() {
    this.tab.setAttribute("aria-selected", "false");
    this.panel.hidden = true;
    if (this._timer) clearInterval(this._timer);
    this._timer = 0;
  }

  /** While the tab is shown: the manoeuvre every second, the dives every few. */
  poll() {
    if (document.hidden) return;
    this.pollManoeuvre();
    if (++this._polls % Math.round(DIVES_POLL_MS / MANOEUVRE_POLL_MS) === 0) this.loadDives();
  }

  async pollManoeuvre() {
    try {
      const m = /** @type {ManoeuvreState} */ (await request("GET", "/identification"));
      const ended = this.manoeuvre?.state === "flying" && m.state !== "flying";
      this.manoeuvre = m;
      this.renderManoeuvre();
      if (ended) this.loadDives(); // the dive it flew is listed once the vehicle is disarmed
    } catch (e) {
      $("model-start-error").textContent = e.message;
    }
  }

  renderManoeuvre() {
    const m = this.manoeuvre;
    const msg = $("model-start-message");
    msg.dataset.state = m?.state ?? "none";
    msg.textContent = m && m.state !== "none" ? m.message ?? m.state : "";
  }

  async refresh() {
    try {
      this.state = /** @type {ModelState} */ (await request("GET", "/model"));
      this.render();
    } catch (e) {
      $("model-error").textContent = e.message;
    }
  }

  async loadDives() {
    const sel = /** @type {HTMLSelectElement} */ ($("model-dive"));
    try {
      const offered = identifiable(/** @type {DiveRow[]} */ (await request("GET", "/recordings")));
      const show = chooseDive(offered, this.chosen);
      if (show !== this.chosen) this.chosen = null; // the dive chosen is gone: follow the newest
      this.offered = offered;
      const same = sel.options.length === offered.length && offered.every((d, i) => sel.options[i].value === d.id);
      if (!same) {
        sel.replaceChildren(...offered.map((d) => el("option", { value: d.id, text: `${d.id} (${sig(d.duration_s, 3)} s)` })));
      }
      if (show !== null && sel.value !== show) sel.value = show;
      sel.dataset.chosen = this.chosen ?? "";
    } catch (e) {
      $("model-identify-status").textContent = e.message;
    }
  }

  async start() {
    /** @param {string} id */
    const num = (id) => { const v = input(id).value.trim(); return v === "" ? null : Number(v); };
    const axes = ["heave", "yaw"].filter((a) => input(`model-axis-${a}`).checked);
    /** @type {IdentificationIn} */
    const body = { axes };
    const depth = num("model-depth");
    if (depth !== null) body.depth_m = depth;
    for (const [id, key] of /** @type {const} */ ([["model-depth-amp", "depth_amplitude_m"], ["model-yaw-amp", "yaw_amplitude_deg"],
      ["model-duration", "duration_s"]])) {
      const v = num(id);
      if (v !== null) body[key] = v;
    }
    $("model-start-error").textContent = "";
    $("model-start-message").textContent = "";
    try {
      await request("POST", "/identification", body);
      await this.pollManoeuvre(); // what the station says it flies
    } catch (e) {
      $("model-start-error").textContent = e.message;
    }
  }

  async identify() {
    const id = /** @type {HTMLSelectElement} */ ($("model-dive")).value;
    const status = $("model-identify-status");
    if (!id) { status.textContent = "no recorded dive to identify"; return; }
    status.textContent = `identifying ${id}…`;
    status.dataset.state = "busy";
    $("model-error").textContent = "";
    try {
      this.report = /** @type {IdentifyReport} */ (await request("POST", `/recordings/${encodeURIComponent(id)}/identify`));
      status.textContent = `${id} identified`;
      status.dataset.state = "done";
    } catch (e) {
      this.report = null;
      status.textContent = e.message;
      status.dataset.state = "error";
    }
    this.render();
  }

  async use() {
    if (!this.report?.overlay) return;
    await this._send("PUT", { overlay: this.report.overlay }, "identified model in use for control");
  }

  async revert() {
    await this._send("DELETE", undefined, "vehicle file's model in use for control");
  }

  /**
   * @param {"PUT" | "DELETE"} method
   * @param {import("../types/wire").ModelIn | undefined} body
   * @param {string} ok what to say once done
   */
  async _send(method, body, ok) {
    $("model-error").textContent = "";
    $("model-message").textContent = "";
    try {
      this.state = /** @type {ModelState} */ (await request(method, "/model", body));
      $("model-message").textContent = ok;
    } catch (e) {
      $("model-error").textContent = e.message;
    }
    this.render();
  }

  render() {
    const origin = $("model-origin");
    origin.dataset.origin = this.state?.origin ?? "";
    origin.textContent = this.state ? `in use: ${this.state.origin}${this.state.overlay?.source ? ` (${this.state.overlay.source})` : ""}` : "—";
    const body = $("model-table");
    body.replaceChildren(...modelRows(this.state, this.report).map((r) => el("tr", {
      "data-testid": `model-row-${r.axis}-${r.name}`, class: r.trusted === false ? "m-poor" : "",
    },
    el("td", { text: r.axis }),
    el("td", { title: r.symbol, text: `${PARAM_LABELS[r.name] ?? r.name} (${r.unit})` }),
    el("td", { class: "m-file mono", text: sig(r.file) }),
    el("td", { class: "m-used mono", title: r.usedSource, text: sig(r.used) }),
    el("td", { class: "m-identified mono", text: sig(r.identified) }),
    el("td", { class: "m-ci mono", text: r.ci95 ? `[${sig(r.ci95[0])}, ${sig(r.ci95[1])}]` : "" }),
    // the verdict's first words in the table, the whole sentence (interval, what to fly) as tooltip
    el("td", { class: "m-verdict", title: r.verdict, text: r.verdict.split(/ \(|:/)[0] }))));
    const verdicts = $("model-axis-verdicts");
    verdicts.replaceChildren(...Object.entries(this.report?.axes ?? {}).map(([axis, a]) =>
      el("li", { text: `${axis}: ${a.verdict}` })),
    ...Object.entries(this.report?.errors ?? {}).map(([axis, why]) => el("li", { class: "m-poor", text: `${axis}: ${why}` })));
    /** @type {HTMLButtonElement} */ ($("model-use")).disabled = !this.report?.overlay;
  }
}

// The panel exists only in the dashboard page (this module's pure helpers are unit-tested in node).
export const model = typeof document !== "undefined" && document.getElementById("tab-model") ? new ModelPanel() : null;
if (model && window.gcs) window.gcs.model = model;
