// @ts-check
// The Mission tab's pure logic (web/js/mission.js): `npm test` inside web/.

import { test } from "node:test";
import assert from "node:assert/strict";

import { overallProgress, secs } from "../js/mission.js";

test("overall progress counts the steps done and the current step's share", () => {
  const m = { active: true, steps_done: 2, steps_total: 4, step: { progress: 0.5 } };
  assert.equal(overallProgress(m), 2.5 / 4);
  assert.equal(overallProgress({ ...m, step: { progress: null } }), 0.5);  // a wait: no share
  assert.equal(overallProgress({ ...m, active: false, steps_done: 4 }), 1);  // ended: steps done only
  assert.equal(overallProgress({ ...m, active: false, steps_done: 1 }), 0.25);
  assert.equal(overallProgress(null), 0);
});

test("seconds are shown with one decimal, unknown as a dash", () => {
  assert.equal(secs(12.345), "12.3 s");
  assert.equal(secs(null), "—");
  assert.equal(secs(Number.NaN), "—");
});
