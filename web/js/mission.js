// @ts-check
// The Mission tab: the mission the station is flying (step list, current step, progress, time
// left, pause / resume / abort) and loading a mission file to check and start.
//
// The mission runs in the station (gcs/mission), not here: this panel only shows GET
// /api/v1/missions and sends the requests, so closing the page changes nothing for the mission.
// It polls once a second while a mission flies (every 3 s otherwise) and lights the tab while
// one flies, so a pilot on another tab sees that the station is flying a mission.

import { request, ApiError } from "./api.js";
import { $, el, flash } from "./dom.js";
import { fmtQty } from "./format.js";

/** @typedef {import("../types/wire").MissionRun} MissionRun */
/** @typedef {import("../types/wire").MissionsAnswer} MissionsAnswer */
/** @typedef {import("../types/wire").MissionCheck} MissionCheck */
/** @typedef {import("../types/wire").Problem} Problem */

/** @param {string} id */
const button = (id) => /** @type {HTMLButtonElement} */ ($(id));
/** @param {string} id */
const progress = (id) => /** @type {HTMLProgressElement} */ ($(id));

const ACTIVE_POLL_MS = 1000;
const IDLE_POLL_MS = 3000;
const YAML = /\.ya?ml$/i;

/**
 * Text for a number of seconds: "12.3 s", "—" when unknown (the dashboard's quantity format).
 * @param {unknown} x
 */
export function secs(x) {
  return fmtQty(typeof x === "number" ? x : null, 1, "s");
}

/**
 * Overall progress in [0, 1] of a mission state (steps done plus the current step's share).
 * @param {Pick<MissionRun, "steps_total" | "steps_done" | "active"> & {step?: {progress?: number | null} | null} | null | undefined} m
 */
export function overallProgress(m) {
  if (!m || !m.steps_total) return 0;
  let done = m.steps_done;
  if (m.active && m.step && typeof m.step.progress === "number") done += m.step.progress;
  return Math.min(1, done / m.steps_total);
}

export class MissionPanel {
  constructor() {
    /** @type {MissionRun | null} */
    this.current = null;
    /** @type {{name: string, text: string, contentType: string} | null} */
    this.file = null; // {name, text, contentType} of the loaded file
    /** @type {ReturnType<typeof setTimeout> | undefined} */
    this._timer = undefined;
    this.busy = false;
    this.tab = $("tab-mission");
    this.panel = $("panel-mission");
    this.msg = $("mission-message");
    this.errors = $("mission-errors");
    this._wireTabs();
    $("mission-file").addEventListener("change", (e) => this.load(/** @type {HTMLInputElement} */ (e.target).files?.[0]));
    $("mission-start").addEventListener("click", () => this.start());
    $("mission-pause").addEventListener("click", () => this.act("pause"));
    $("mission-resume").addEventListener("click", () => this.act("resume"));
    $("mission-abort").addEventListener("click", () => this.act("abort"));
    this._schedule(0);
  }

  /** The other tabs are managed by main.js; this one shows itself and hides them, and hides
   *  itself when another is chosen. */
  _wireTabs() {
    const tabs = [...document.querySelectorAll(".tools .tabs .tab")];
    this.tab.addEventListener("click", () => {
      for (const t of tabs) t.setAttribute("aria-selected", String(t === this.tab));
      for (const p of /** @type {NodeListOf<HTMLElement>} */ (document.querySelectorAll(".tools .tab-panel"))) p.hidden = p !== this.panel;
      this.refresh();
    });
    for (const t of tabs) {
      if (t === this.tab) continue;
      t.addEventListener("click", () => {
        this.tab.setAttribute("aria-selected", "false");
        this.panel.hidden = true;
      });
    }
  }

  /** @param {number} ms */
  _schedule(ms) {
    clearTimeout(this._timer);
    this._timer = setTimeout(async () => {
      if (!document.hidden) await this.refresh();
      this._schedule(this.current?.active ? ACTIVE_POLL_MS : IDLE_POLL_MS);
    }, ms);
  }

  async refresh() {
    try {
      const out = /** @type {MissionsAnswer} */ (await request("GET", "/missions"));
      this.render(out.current);
    } catch (e) {
      if (!(e instanceof ApiError && e.status === 401)) flash(this.msg, `unavailable: ${e.message}`, "err", 0);
    }
  }

  /** @param {File | undefined} f */
  async load(f) {
    this.errors.replaceChildren();
    button("mission-start").disabled = true;
    if (!f) return;
    const text = await f.text();
    const contentType = YAML.test(f.name) ? "application/yaml" : "application/json";
    this.file = { name: f.name, text, contentType };
    $("mission-file-name").textContent = f.name;
    try {
      const res = /** @type {MissionCheck} */ (await request("POST", "/missions/check", text, contentType));
      this.preview(res);
      button("mission-start").disabled = false;
      flash(this.msg, `${f.name}: valid, ${res.steps.length} steps`, "ok", 4000);
    } catch (e) {
      this.showErrors(e);
    }
  }

  /** @param {MissionCheck} res */
  preview(res) {
    $("mission-name").textContent = res.mission.name;
    $("mission-state").textContent = "not started";
    $("mission-state").dataset.state = "loaded";
    $("mission-steps").replaceChildren(...res.steps.map((label, i) => el("li", {
      class: "mission-step", dataset: { index: i, state: "pending", testid: `mission-step-${i}` },
    }, el("span", { class: "mission-step-n mono", text: `${i + 1}` }), el("span", { text: label }))));
  }

  /** @param {Error} e */
  showErrors(e) {
    const items = e instanceof ApiError && e.status === 422 && Array.isArray(e.detail)
      ? e.detail.map((/** @type {Problem} */ d) => el("li", { dataset: { field: d.field } }, d.msg))
      : [el("li", {}, e.message)];
    this.errors.replaceChildren(...items);
  }

  async start() {
    if (!this.file || this.busy) return;
    this.busy = true;
    this.errors.replaceChildren();
    try {
      this.render(/** @type {MissionRun} */ (await request("POST", "/missions", this.file.text, this.file.contentType)));
      flash(this.msg, "mission started", "ok", 3000);
      this._schedule(ACTIVE_POLL_MS);
    } catch (e) {
      this.showErrors(e);
    } finally {
      this.busy = false;
    }
  }

  /** @param {"pause" | "resume" | "abort"} what */
  async act(what) {
    const m = this.current;
    if (!m || this.busy) return;
    this.busy = true;
    try {
      this.render(/** @type {MissionRun} */ (await request("POST", `/missions/${m.id}/${what}`)));
    } catch (e) {
      flash(this.msg, `${what}: ${e.message}`, "err", 6000);
    } finally {
      this.busy = false;
    }
  }

  /** @param {MissionRun | null} m */
  render(m) {
    this.current = m;
    const has = !!m;
    $("mission-view").hidden = !has && !this.file;
    if (!has) {
      for (const id of ["mission-pause", "mission-resume", "mission-abort"]) button(id).disabled = true;
      return;
    }
    $("mission-name").textContent = m.name;
    const state = $("mission-state");
    state.textContent = m.state;
    state.dataset.state = m.state;
    $("mission-reason").textContent = m.active ? "" : (m.reason ?? "");
    const p = overallProgress(m);
    progress("mission-progress").value = p;
    $("mission-progress-text").textContent =
      `${m.steps_done}/${m.steps_total} steps · left ${secs(m.time_left_s)}`;
    const step = m.step;
    $("mission-current").textContent = step && m.active
      ? `${step.index + 1}. ${step.label} · ${secs(step.elapsed_s)}${step.duration_s ? ` / ${secs(step.duration_s)}` : ""}`
        + (step.timeout_left_s != null ? ` · timeout in ${secs(step.timeout_left_s)}` : "")
      : "—";
    progress("mission-step-progress").value = step && typeof step.progress === "number" ? step.progress : 0;
    $("mission-steps").replaceChildren(...m.steps.map((s) => el("li", {
      class: "mission-step",
      dataset: { index: s.index, state: s.state, testid: `mission-step-${s.index}`, current: s.index === m.step_index && m.active },
    }, el("span", { class: "mission-step-n mono", text: `${s.index + 1}` }), el("span", { text: s.label }),
    el("span", { class: "mission-step-state muted small", text: s.state }))));
    button("mission-pause").disabled = m.state !== "running";
    button("mission-resume").disabled = m.state !== "paused";
    button("mission-abort").disabled = !m.active;
    this.tab.classList.toggle("tab-alert", m.active);
  }
}

if (typeof document !== "undefined" && document.getElementById("panel-mission")) new MissionPanel();
