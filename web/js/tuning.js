// @ts-check
// The Tuning tab: start a `gcs tune` / `gcs study` job on the station (POST /api/v1/tuning/jobs),
// follow it (websocket {"type": "tuning", "job"}), and read its result: the convergence curve,
// the Pareto front, the best candidates' metrics beside the gains in force, a candidate's
// simulated response over theirs, "apply to the station" (PUT /api/v1/gains/{axis}: the gain
// editor's validation and control lease, with what changes shown first) and "save as preset".
// The guided Case 2 assistant is js/guided.js. Loaded by index.html after main.js (window.gcs).
//
// Hooks: tab-tuning, panel-tuning; tuning-kind, tuning-axis, tuning-law, tuning-scenario,
// tuning-uncertainty, tuning-objective, tuning-trials, tuning-vehicles, tuning-seed, tuning-gains;
// tuning-start, tuning-cancel, tuning-progress (value = done/total), tuning-status (data-state =
// the job's state, data-job = its id), tuning-error; tuning-convergence, tuning-front (uPlot,
// data-points = points drawn); tuning-candidates (rows [testid] tuning-candidate-i with
// data-objective; radio tuning-pick-i; row "current" first); tuning-response (data-series);
// tuning-apply, tuning-diff (rows with class "changed"), tuning-apply-confirm,
// tuning-apply-cancel; tuning-preset-name, tuning-save-preset; tuning-user-presets,
// tuning-apply-preset; tuning-message. window.gcs.tuning is this panel.

import uPlot from "/vendor/uplot/dist/uPlot.esm.js";
import { request } from "./api.js";
import { $, el, flash } from "./dom.js";
import { fmtSig } from "./format.js";
import { GuidedPanel } from "./guided.js";
import { FIELDS, gainDiff, specFromForm, topCandidates } from "./tuning_model.js";

/** @typedef {import("../types/wire").TuningJob} TuningJob */
/** @typedef {import("../types/wire").TuneResult} TuneResult */
/** @typedef {import("../types/wire").StudyResult} StudyResult */
/** @typedef {import("../types/wire").JobSpec} JobSpec */
/** @typedef {import("../types/wire").GainSet} GainSet */
/** @typedef {import("../types/wire").SimulateAnswer} SimulateAnswer */
/** @typedef {import("../types/wire").PresetBodyIn} PresetBodyIn */
/** @typedef {import("../types/wire").GainsIn} GainsIn */
/** @typedef {import("./tuning_model.js").Candidate} Candidate */
/** @typedef {import("./tuning_model.js").GainTable} GainTable */
/** A job's result as the panel keeps it: with the job's id. */
/** @typedef {(TuneResult | StudyResult) & {id: TuningJob["id"]}} KeptResult */

/** @param {string} id */
const input = (id) => /** @type {HTMLInputElement} */ ($(id));
/** @param {string} id */
const table = (id) => /** @type {HTMLTableElement} */ ($(id));
/** @param {string} id */
const button = (id) => /** @type {HTMLButtonElement} */ ($(id));

/** The columns of a study's table. */
/** @type {(keyof import("../types/wire").MetricStats)[]} */
const STATS = ["mean", "p5", "p50", "p95", "worst"];

/** @type {[string, string, number][]} */
const METRICS = [["istse", "ISTSE", 4], ["rmse", "RMSE", 4], ["int", "INT", 0], ["max_abs_err", "max |e|", 3], ["time_saturated_s", "t sat (s)", 2]];

/** The Tuning tab's REST calls, each with the answer's type (types/wire.d.ts). */
export const tuningApi = {
  /** @type {(spec: JobSpec) => Promise<TuningJob>} */
  start: (spec) => /** @type {Promise<TuningJob>} */ (request("POST", "/tuning/jobs", spec)),
  /** @type {(id: TuningJob["id"]) => Promise<TuningJob>} */
  job: (id) => /** @type {Promise<TuningJob>} */ (request("GET", `/tuning/jobs/${id}`)),
  /** @returns {Promise<TuningJob[]>} */
  jobs: () => /** @type {Promise<TuningJob[]>} */ (request("GET", "/tuning/jobs")),
  /** @type {(id: TuningJob["id"]) => Promise<TuningJob>} */
  cancel: (id) => /** @type {Promise<TuningJob>} */ (request("DELETE", `/tuning/jobs/${id}`)),
  /** @type {(scenario: unknown, gains: {[name: string]: GainTable}) => Promise<SimulateAnswer>} */
  simulate: (scenario, gains) => /** @type {Promise<SimulateAnswer>} */ (request("POST", "/tuning/simulate", { scenario, gains })),
  /** @returns {Promise<{[name: string]: unknown}>} */
  userPresets: () => /** @type {Promise<{[name: string]: unknown}>} */ (request("GET", "/gains/user-presets")),
  /** @type {(name: string, g: PresetBodyIn | GainTable) => Promise<unknown>} */
  savePreset: (name, g) => request("PUT", `/gains/user-presets/${encodeURIComponent(name)}`, g),
  /** @type {(name: string) => Promise<unknown>} */
  applyPreset: (name) => request("POST", `/gains/user-presets/${encodeURIComponent(name)}/apply`),
  /** @returns {Promise<GainSet>} */
  gains: () => /** @type {Promise<GainSet>} */ (request("GET", "/gains")),
  /** @type {(axis: string, g: GainsIn | {[field: string]: number | null}) => Promise<GainSet>} */
  setGains: (axis, g) => /** @type {Promise<GainSet>} */ (request("PUT", `/gains/${axis}`, g)),
};

/**
 * A gain or a metric at `d` significant digits; a gain d = null is ∞ (the linear law).
 * @param {number | null | undefined} v
 * @param {number} [d] significant digits
 */
const num = (v, d = 4) => (v === null || v === undefined ? "∞" : Math.abs(v) >= 10 ** d ? v.toFixed(0) : fmtSig(v, d));
/** The whole value, for a title. @param {number | null | undefined} v */
const whole = (v) => (v === null || v === undefined ? "∞" : String(v));

/** @param {number | null | undefined} s */
function fmtEta(s) {
  if (s === null || s === undefined) return "ETA —";
  if (s < 60) return `ETA ${s.toFixed(0)} s`;
  return `ETA ${Math.floor(s / 60)} min ${Math.round(s % 60)} s`;
}

/**
 * @param {HTMLElement} node
 * @param {{label: string, stroke: string, dash?: number[]}[]} series
 * @param {{xLabel?: string, yLabel?: string, points?: boolean, height?: number}} [o]
 */
function plot(node, series, { xLabel, yLabel, points = false, height = 150 } = {}) {
  /** @type {uPlot.Options} */
  const opts = {
    width: Math.max(200, node.clientWidth || 300), height,
    scales: { x: { time: false } },
    axes: [{ label: xLabel, size: 30, stroke: "#8aa0b4", grid: { stroke: "#1d2b3a" } },
      { label: yLabel, size: 56, stroke: "#8aa0b4", grid: { stroke: "#1d2b3a" } }],
    series: [{}, ...series.map((s) => ({ label: s.label, stroke: s.stroke, width: 1.5, dash: s.dash,
      points: { show: points, size: 5, fill: s.stroke } }))],
    legend: { show: true },
    cursor: { drag: { x: false, y: false } },
  };
  node.replaceChildren();
  const u = new uPlot(opts, /** @type {uPlot.AlignedData} */ ([[], ...series.map(() => [])]), node);
  new ResizeObserver(() => { if (node.clientWidth > 0) u.setSize({ width: node.clientWidth, height }); }).observe(node);
  return u;
}

export class TuningPanel {
  constructor() {
    /** @type {TuningJob | null} */
    this.job = null;
    /** @type {KeptResult | null} */
    this.result = null;
    /** @type {Candidate[]} */
    this.candidates = [];
    /** @type {GainSet | null} the gains in force, as last read */
    this.current = null;
    this.picked = 0;
    /** @type {SimulateAnswer | null} */
    this.responses = null;
    this.convergence = plot($("tuning-convergence"), [{ label: "best", stroke: "#4cc3ff" }], { xLabel: "evaluations", yLabel: "objective" });
    this.front = plot($("tuning-front"), [{ label: "front", stroke: "#ffb347" }], { xLabel: "ISTSE", yLabel: "INT", points: true });
    this.response = plot($("tuning-response"), [
      { label: "reference", stroke: "#8aa0b4", dash: [4, 4] },
      { label: "in force", stroke: "#e06c75" },
      { label: "candidate", stroke: "#4cc3ff" }], { xLabel: "t (s)", yLabel: "", height: 170 });
    $("tuning-start").addEventListener("click", () => this.start());
    $("tuning-cancel").addEventListener("click", () => this.cancel());
    $("tuning-apply").addEventListener("click", () => this.showDiff());
    $("tuning-apply-cancel").addEventListener("click", () => { $("tuning-diff").hidden = true; });
    $("tuning-apply-confirm").addEventListener("click", () => this.apply());
    $("tuning-save-preset").addEventListener("click", () => this.savePreset());
    $("tuning-apply-preset").addEventListener("click", () => this.applyUserPreset());
    $("tuning-kind").addEventListener("change", () => this._formState());
    this._formState();
    this.guided = new GuidedPanel();
  }

  /** @returns {import("./tuning_model.js").TuningForm} */
  _form() {
    /** @param {string} id */
    const v = (id) => input(id).value;
    return { kind: v("tuning-kind"), axis: v("tuning-axis"), law: v("tuning-law"), scenario: v("tuning-scenario"),
      uncertainty: v("tuning-uncertainty"), objective: v("tuning-objective"), trials: Number(v("tuning-trials")),
      vehicles: Number(v("tuning-vehicles")), seed: Number(v("tuning-seed")), gains: v("tuning-gains") };
  }

  _formState() {
    const study = input("tuning-kind").value === "study";
    for (const id of ["tuning-law", "tuning-objective", "tuning-trials", "tuning-axis"]) input(id).disabled = study;
    input("tuning-gains").disabled = !study;
  }

  async load() {
    this.refreshPresets();
    this.guided.load();
    try {
      const jobs = await tuningApi.jobs();
      if (jobs.length) this.onJob(await tuningApi.job(jobs[0].id));
    } catch { /* none yet */ }
  }

  async start() {
    const f = this._form();
    const spec = specFromForm(f);
    if (spec.kind === "study" && f.gains === "current") spec.gains = await tuningApi.gains();
    $("tuning-error").textContent = "";
    try {
      this.onJob(await tuningApi.start(spec));
    } catch (e) {
      $("tuning-error").textContent = e.message;
    }
  }

  async cancel() {
    if (!this.job) return;
    try { this.onJob(await tuningApi.cancel(this.job.id)); } catch (e) { $("tuning-error").textContent = e.message; }
  }

  /**
   * A job's state from the websocket or a GET: progress, ETA, convergence; the result once ended.
   * @param {TuningJob} job
   */
  onJob(job) {
    const fresh = !this.job || this.job.id !== job.id;
    this.job = job;
    const active = ["queued", "running", "cancelling"].includes(job.state);
    const bar = /** @type {HTMLProgressElement} */ ($("tuning-progress"));
    bar.max = Math.max(1, job.total);
    bar.value = job.done;
    const st = $("tuning-status");
    st.dataset.state = job.state;
    st.dataset.job = String(job.id);
    const best = job.best?.objective;
    st.textContent = `${job.kind} #${job.id} ${job.state}: ${job.done}/${job.total || "?"}` +
      (best !== undefined && Number.isFinite(best) ? `, best ${num(best)}` : "") + (active ? `, ${fmtEta(job.eta_s)}` : "") +
      (job.error ? ` (${job.error})` : "");
    button("tuning-start").disabled = active;
    button("tuning-cancel").disabled = !active;
    const conv = job.convergence ?? [];
    this.convergence.setData([conv.map((p) => p[0]), conv.map((p) => p[1])]);
    $("tuning-convergence").dataset.points = String(conv.length);
    if (fresh && active) this._clearResult();
    if (!active && !job.result && (fresh || !this.result || this.result.id !== job.id)) {
      tuningApi.job(job.id).then((j) => j.result && this.onResult(j), () => {});
    } else if (job.result && (!this.result || this.result.id !== job.id)) {
      this.onResult(job);
    }
  }

  _clearResult() {
    this.result = null;
    this.candidates = [];
    table("tuning-candidates").tBodies[0].replaceChildren();
    /** @type {HTMLTableSectionElement} */ (table("tuning-candidates").tHead).replaceChildren();
    this.front.setData([[], []]);
    this.response.setData([[], [], [], []]);
    button("tuning-apply").disabled = button("tuning-save-preset").disabled = true;
  }

  /** @param {TuningJob} job one that has its result */
  async onResult(job) {
    const res = /** @type {TuneResult | StudyResult} */ (job.result);
    this.result = { id: job.id, ...res };
    if (res.kind === "tune") {
      const front = [...(res.front ?? [])].sort((a, b) => a.istse - b.istse);
      this.front.setData([front.map((p) => p.istse), front.map((p) => p.int)]);
      $("tuning-front").dataset.points = String(front.length);
      if (res.convergence?.length) {
        this.convergence.setData([res.convergence.map((p) => p[0]), res.convergence.map((p) => p[1])]);
        $("tuning-convergence").dataset.points = String(res.convergence.length);
      }
      this.candidates = topCandidates(res);
      await this._evaluate();
    } else {
      this._studyTable(res);
    }
  }

  /** The candidates and the gains in force flown on the job's scenario (nominal vehicle). */
  async _evaluate() {
    const res = /** @type {TuneResult} */ (this.result);
    try {
      this.current = await tuningApi.gains();
      /** @type {{[name: string]: GainTable}} */
      const sets = { current: {} };
      this.candidates.forEach((c, i) => { sets[`c${i}`] = c.gains; });
      const sc = res.spec.scenario;
      this.responses = await tuningApi.simulate(["paper1", "paper2", "paper2-literal"].includes(sc.name) ? sc.name : sc, sets);
    } catch (e) {
      $("tuning-error").textContent = `candidates not simulated: ${e.message}`;
      this.responses = null;
    }
    this._candidateTable();
    this.pick(0);
  }

  _candidateTable() {
    const axes = /** @type {TuneResult} */ (this.result).spec.axes;
    const head = el("tr", {}, el("th", { text: "" }), el("th", { text: "gains" }), el("th", { text: "objective" }),
      ...axes.flatMap((a) => METRICS.map(([, label]) => el("th", { text: `${a} ${label}` }))));
    /** @type {HTMLTableSectionElement} */ (table("tuning-candidates").tHead).replaceChildren(head);
    /** @param {string} key */
    const metricCells = (key) => axes.flatMap((a) => METRICS.map(([m, , d]) => {
      const v = this.responses?.[key]?.metrics?.[a]?.[m];
      return el("td", { class: "mono", text: v === undefined ? "—" : num(v, d || 4) });
    }));
    const rows = [el("tr", { class: "current", "data-testid": "tuning-candidate-current" }, el("td", { text: "" }),
      el("td", { text: "in force" }), el("td", { text: "" }), ...metricCells("current"))];
    this.candidates.forEach((c, i) => {
      const radio = el("input", { type: "radio", name: "tuning-pick", id: `tuning-pick-${i}`, checked: i === 0 });
      radio.addEventListener("change", () => this.pick(i));
      /** @param {(v: number | null | undefined, d?: number) => string} f */
      const gains = (f) => axes.map((a) => `${a}: ${FIELDS.map((g) => `${g}=${f(c.gains[a][g], 3)}`).join(" ")}`).join("; ");
      rows.push(el("tr", { "data-testid": `tuning-candidate-${i}`, "data-objective": String(c.objective) },
        el("td", {}, radio), el("td", { class: "small tuning-gains", text: `#${c.trial} ${gains(num)}`, title: gains(whole) }),
        el("td", { class: "mono", text: num(c.objective), title: whole(c.objective) }), ...metricCells(`c${i}`)));
    });
    table("tuning-candidates").tBodies[0].replaceChildren(...rows);
  }

  /** @param {StudyResult} res */
  _studyTable(res) {
    const head = el("tr", {}, el("th", { text: "metric" }), ...["mean", "p5", "p50", "p95", "worst"].map((s) => el("th", { text: s })));
    /** @type {HTMLTableSectionElement} */ (table("tuning-candidates").tHead).replaceChildren(head);
    const rows = [];
    for (const [axis, ms] of Object.entries(res.metrics ?? {})) {
      for (const [m, st] of Object.entries(ms)) {
        rows.push(el("tr", { "data-testid": `tuning-study-${axis}-${m}` }, el("td", { text: `${axis} ${m}` }),
          ...STATS.map((s) => el("td", { class: "mono", text: num(st[s]) }))));
      }
    }
    const frac = res.pass?.fraction;
    if (frac !== null && frac !== undefined) rows.push(el("tr", {}, el("td", { text: "meeting the spec" }), el("td", { text: `${(100 * frac).toFixed(1)} %` })));
    table("tuning-candidates").tBodies[0].replaceChildren(...rows);
    flash($("tuning-message"), `study of ${res.runs} runs done`, "ok", 4000);
  }

  /**
   * Show candidate i's simulated response over the gains in force (first tuned axis).
   * @param {number} i
   */
  pick(i) {
    this.picked = i;
    const c = this.candidates[i];
    button("tuning-apply").disabled = button("tuning-save-preset").disabled = !c;
    if (!c || !this.responses) return;
    const axis = /** @type {TuneResult} */ (this.result).spec.axes[0];
    const cur = this.responses.current?.envelope;
    const cand = this.responses[`c${i}`]?.envelope;
    if (!cur || !cand) return;
    /** @typedef {{ref: number[], p50: number[]}} AxisEnvelope */
    const [curAxis, candAxis] = [/** @type {AxisEnvelope} */ (cur[axis]), /** @type {AxisEnvelope} */ (cand[axis])];
    this.response.setData([cand.t, candAxis.ref, curAxis.p50, candAxis.p50]);
    $("tuning-response").dataset.series = "3";
    $("tuning-response").dataset.candidate = String(i);
    $("tuning-response-caption").textContent = `Simulated ${axis} (${axis === "depth" ? "m" : "°"}): candidate #${c.trial} over the gains in force`;
  }

  async showDiff() {
    const c = this.candidates[this.picked];
    if (!c) return;
    try { this.current = await tuningApi.gains(); } catch { /* keep the last known */ }
    const rows = gainDiff(this.current, c.gains, /** @type {TuneResult} */ (this.result).spec.axes);
    table("tuning-diff-table").tBodies[0].replaceChildren(...rows.map((r) => el("tr", { class: r.changed ? "changed" : "" },
      el("td", { text: `${r.axis} ${r.field}` }), el("td", { class: "mono", text: num(r.from), title: whole(r.from) }),
      el("td", { class: "mono", text: num(r.to), title: whole(r.to) }))));
    $("tuning-diff").hidden = false;
  }

  /** The candidate's tuned axes through PUT /api/v1/gains/{axis}, as the gain editor sends them. */
  async apply() {
    const c = this.candidates[this.picked];
    if (!c) return;
    const axes = /** @type {TuneResult} */ (this.result).spec.axes;
    try {
      for (const axis of axes) {
        await tuningApi.setGains(axis, { ...(this.current?.[axis] ?? {}), ...c.gains[axis] });
      }
      $("tuning-diff").hidden = true;
      flash($("tuning-message"), `candidate #${c.trial} applied to ${axes.join(" and ")}`, "ok", 5000);
      window.gcs?.gains?.poll();
    } catch (e) {
      flash($("tuning-message"), `not applied: ${e.message}`, "err", 0);
    }
  }

  async savePreset() {
    const c = this.candidates[this.picked];
    const name = input("tuning-preset-name").value.trim();
    if (!c) return;
    const body = Object.fromEntries(/** @type {TuneResult} */ (this.result).spec.axes.map((a) => [a, c.gains[a]]));
    try {
      await tuningApi.savePreset(name, body);
      flash($("tuning-message"), `saved as preset ${name}`, "ok", 4000);
      await this.refreshPresets(name);
    } catch (e) {
      flash($("tuning-message"), `not saved: ${e.message}`, "err", 0);
    }
  }

  /** @param {string} [select] the preset to show selected */
  async refreshPresets(select) {
    try {
      const all = await tuningApi.userPresets();
      const sel = /** @type {HTMLSelectElement} */ ($("tuning-user-presets"));
      sel.replaceChildren(...Object.keys(all).sort().map((n) => el("option", { value: n, text: n })));
      if (select) sel.value = select;
    } catch { /* not signed in yet */ }
  }

  async applyUserPreset() {
    const name = /** @type {HTMLSelectElement} */ ($("tuning-user-presets")).value;
    if (!name) return;
    try {
      await tuningApi.applyPreset(name);
      flash($("tuning-message"), `preset ${name} applied`, "ok", 4000);
      window.gcs?.gains?.poll();
    } catch (e) {
      flash($("tuning-message"), `preset not applied: ${e.message}`, "err", 0);
    }
  }
}

// ---- the tab and the websocket ----------------------------------------------------------------

const TABS = ["gains", "trajectory", "disturbance", "tuning"];

/** @param {boolean} on */
function showTuning(on) {
  if (on) {
    for (const t of TABS) {
      $(`tab-${t}`)?.setAttribute("aria-selected", String(t === "tuning"));
      const p = $(`panel-${t}`);
      if (p) p.hidden = t !== "tuning";
    }
  } else {
    $("tab-tuning").setAttribute("aria-selected", "false");
    $("panel-tuning").hidden = true;
  }
}

const panel = new TuningPanel();
$("tab-tuning").addEventListener("click", () => showTuning(true));
for (const t of TABS.slice(0, 3)) $(`tab-${t}`)?.addEventListener("click", () => showTuning(false));
const gcs = window.gcs;
if (gcs) {
  gcs.tuning = panel;
  gcs.socket.on("message", (m) => {
    if (m?.type !== "tuning") return;
    if (m.job) panel.onJob(m.job);
    if (m.guided) panel.guided.onSession(m.guided);
  });
  gcs.socket.on("hello", () => panel.load()); // re-read after a reconnect: progress missed meanwhile
}
panel.load();
