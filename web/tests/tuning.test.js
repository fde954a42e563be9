// @ts-check
// Unit tests of the Tuning tab's pure part (js/tuning_model.js).

import { test } from "node:test";
import assert from "node:assert/strict";

import { candidateGains, gainDiff, specFromForm, topCandidates } from "../js/tuning_model.js";

const FORM = { kind: "tune", axis: "depth", law: "case2", scenario: "paper2", uncertainty: "default",
  objective: "istse", trials: 500, vehicles: 16, seed: 7, gains: "current" };
const G = { b_p: 20, d_p: 0.05, mu_p: 0.1, b_d: 13, d_d: 0.25, mu_d: 0.2, k_i: 0, i_limit: 0 };
const BASE = { depth: { ...G }, yaw: { ...G, b_p: 4 } };

test("the form becomes the job spec gcs.tuning takes", () => {
  assert.deepEqual(specFromForm(FORM), { kind: "tune", axes: ["depth"], law: "case2", scenario: "paper2",
    uncertainty: "default", n_trials: 500, n_vehicles: 16, seed: 7 });
  assert.deepEqual(specFromForm({ ...FORM, objective: "pareto", axis: "depth,yaw" }).objectives, ["istse", "int"]);
  assert.deepEqual(specFromForm({ ...FORM, axis: "depth,yaw" }).axes, ["depth", "yaw"]);
  const q = specFromForm({ ...FORM, objective: "istse-q90" });
  assert.equal(q.robust, "quantile");
  assert.equal(q.quantile, 0.9);
  assert.deepEqual(specFromForm({ ...FORM, kind: "study", gains: "paper-case1" }), { kind: "study",
    gains: "paper-case1", scenario: "paper2", uncertainty: "default", n_vehicles: 16, seed: 7 });
});

test("a candidate's gains are its parameters over the job's base gains", () => {
  const g = candidateGains(BASE, { "depth.b_p": 33, "depth.mu_d": 0.5 });
  assert.deepEqual(g.depth, { ...G, b_p: 33, mu_d: 0.5 });
  assert.deepEqual(g.yaw, BASE.yaw);
  assert.equal(BASE.depth.b_p, 20); // the base is not changed
});

test("the best distinct feasible candidates, best first", () => {
  /** @type {(trial: number, objective: number, feasible?: boolean, b?: number) => import("../types/wire").TuneTrial} */
  const h = (trial, objective, feasible = true, b = trial) => ({ trial, objective, feasible, values: [objective], params: { "depth.b_p": b } });
  const result = { spec: { base: BASE }, history: [h(0, 3), h(1, 1), h(2, 0.5, false), h(3, 2), h(4, 1, true, 1), h(5, NaN)] };
  const top = topCandidates(result, 5);
  assert.deepEqual(top.map((c) => c.trial), [1, 3, 0]); // trial 4 repeats trial 1's gains; 2 is infeasible
  assert.equal(top[0].gains.depth.b_p, 1);
  assert.deepEqual(topCandidates(result, 2).map((c) => c.trial), [1, 3]);
});

test("the diff marks exactly the gains that change, ∞ included", () => {
  const cand = { depth: { ...G, b_p: 25, d_d: null } };
  const rows = gainDiff({ depth: G }, cand, ["depth"]);
  assert.equal(rows.length, 6);
  assert.deepEqual(rows.filter((r) => r.changed).map((r) => r.field), ["b_p", "d_d"]);
  assert.deepEqual(rows.find((r) => r.field === "d_d"), { axis: "depth", field: "d_d", from: 0.25, to: null, changed: true });
});
