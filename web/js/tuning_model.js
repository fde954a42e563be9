// @ts-check
// The Tuning tab's pure part (no DOM): the job spec from the form, candidates from a tune
// result, the gain diff shown before "apply to the station". Tested by web/tests/tuning.test.js.

/** @typedef {import("../types/wire").JobSpec} JobSpec */
/** @typedef {import("../types/wire").GainSet} GainSet */
/** @typedef {import("../types/wire").TuneResult} TuneResult */
/**
 * The Tuning tab's form.
 * @typedef {{kind: string, axis: string, law: string, scenario: string, uncertainty: string, objective: string,
 *   trials: number, vehicles: number, seed: number, gains: string}} TuningForm
 */
/** Gains by axis and field (a gain set, or a part of one). */
/** @typedef {{[axis: string]: {[field: string]: number | null}}} GainTable */
/** @typedef {{trial: number, objective: number, values: number[], gains: GainTable}} Candidate */
/** @typedef {{axis: string, field: string, from: number | null, to: number | null, changed: boolean}} DiffRow */

export const FIELDS = ["b_p", "d_p", "mu_p", "b_d", "d_d", "mu_d"];
const TOP = 5;

/**
 * The form as a job spec (the fields of gcs.tuning's TuneSpec / StudySpec).
 * @param {TuningForm} f
 * @returns {JobSpec}
 */
export function specFromForm(f) {
  const axes = f.axis.split(",");
  if (f.kind === "study") {
    return { kind: "study", gains: f.gains, scenario: f.scenario, uncertainty: f.uncertainty,
      n_vehicles: f.vehicles, seed: f.seed };
  }
  /** @type {JobSpec} */
  const spec = { kind: "tune", axes, law: f.law, scenario: f.scenario, uncertainty: f.uncertainty,
    n_trials: f.trials, n_vehicles: f.vehicles, seed: f.seed };
  if (f.objective === "pareto") spec.objectives = ["istse", "int"];
  if (f.objective === "istse-q90") Object.assign(spec, { robust: "quantile", quantile: 0.9 });
  return spec;
}

/**
 * A history entry's gains: its params ("depth.b_p": v) over the job's base gain set.
 * @param {GainSet} base
 * @param {{[param: string]: number | null} | null | undefined} params
 * @returns {GainTable}
 */
export function candidateGains(base, params) {
  /** @type {GainTable} */
  const g = { depth: { ...base.depth }, yaw: { ...base.yaw } };
  for (const [k, v] of Object.entries(params ?? {})) {
    const [axis, field] = k.split(".");
    if (g[axis]) g[axis][field] = v;
  }
  return g;
}

/**
 * The best distinct feasible candidates of a tune result, best first.
 * @param {{history?: import("../types/wire").TuneTrial[], spec: {base: GainSet}}} result
 * @param {number} [n]
 * @returns {Candidate[]}
 */
export function topCandidates(result, n = TOP) {
  const seen = new Set();
  const rows = (result.history ?? []).filter((h) => h.feasible && Number.isFinite(h.objective))
    .sort((a, b) => a.objective - b.objective);
  /** @type {Candidate[]} */
  const out = [];
  for (const h of rows) {
    const key = JSON.stringify(h.params);
    if (seen.has(key)) continue;
    seen.add(key);
    out.push({ trial: h.trial, objective: h.objective, values: h.values, gains: candidateGains(result.spec.base, h.params) });
    if (out.length >= n) break;
  }
  return out;
}

/**
 * Rows of the gain diff for the axes tuned: [{axis, field, from, to, changed}].
 * @param {GainTable | null | undefined} current
 * @param {GainTable | null | undefined} candidate
 * @param {string[]} axes
 * @returns {DiffRow[]}
 */
export function gainDiff(current, candidate, axes) {
  /** @type {DiffRow[]} */
  const rows = [];
  for (const axis of axes) {
    for (const f of FIELDS) {
      const from = current?.[axis]?.[f] ?? null;
      const to = candidate?.[axis]?.[f] ?? null;
      const changed = from === null || to === null ? from !== to : Math.abs(from - to) > 1e-12 * Math.max(1, Math.abs(from));
      rows.push({ axis, field: f, from, to, changed });
    }
  }
  return rows;
}

