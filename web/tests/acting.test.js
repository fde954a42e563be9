// @ts-check
// What acts on the vehicle now (js/acting.js): references and errors hidden where no loop acts,
// and why held pilot input moves nothing.
import { test } from "node:test";
import assert from "node:assert/strict";

import { acting, inputHeld, shownSample } from "../js/acting.js";

const SAMPLE = {
  t: 12.5, depth_m: 0.42, depth_ref_m: 0.92, depth_err_m: -0.5, depth_rate_ref_mps: 0.01,
  yaw_deg: 10, yaw_ref_deg: 96.9, yaw_err_deg: -86.9, yaw_rate_ref_dps: 2,
};

test("a loop acts only while armed with its auto mode on", () => {
  assert.deepEqual(acting({ armed: true, auto_depth: true, auto_heading: false }), { armed: true, depth: true, heading: false });
  assert.deepEqual(acting({ armed: false, auto_depth: true, auto_heading: true }), { armed: false, depth: false, heading: false });
  // the control process being replaced: armed is null, nothing is known to act
  assert.deepEqual(acting({ armed: null, auto_depth: true, auto_heading: true }), { armed: false, depth: false, heading: false });
  assert.deepEqual(acting(null), { armed: false, depth: false, heading: false });
});

test("the references and errors of an axis that does not act are hidden", () => {
  const both = { ...SAMPLE, armed: true, auto_depth: true, auto_heading: true };
  assert.equal(shownSample(both), both); // both act: the sample itself
  const disarmed = shownSample({ ...SAMPLE, armed: false, auto_depth: true, auto_heading: true });
  assert.deepEqual([disarmed.depth_ref_m, disarmed.depth_err_m, disarmed.depth_rate_ref_mps,
    disarmed.yaw_ref_deg, disarmed.yaw_err_deg, disarmed.yaw_rate_ref_dps], [null, null, null, null, null, null]);
  assert.equal(disarmed.depth_m, 0.42); // what is measured stays
  assert.equal(disarmed.yaw_deg, 10);
  assert.equal(disarmed.t, 12.5);
  const manualHeading = shownSample({ ...SAMPLE, armed: true, auto_depth: true, auto_heading: false });
  assert.equal(manualHeading.depth_ref_m, 0.92);
  assert.equal(manualHeading.depth_err_m, -0.5);
  assert.equal(manualHeading.yaw_ref_deg, null);
  assert.equal(manualHeading.yaw_err_deg, null);
  assert.equal(shownSample(null), null);
});

test("pilot input says why it cannot act", () => {
  assert.deepEqual(inputHeld({ armed: true, auto_depth: false, auto_heading: true }),
    { surge: null, sway: null, heave: null, yaw: "yaw held by auto heading" });
  assert.deepEqual(inputHeld({ armed: true, auto_depth: true, auto_heading: false }),
    { surge: null, sway: null, heave: "heave held by auto depth", yaw: null });
  assert.deepEqual(inputHeld({ armed: false, auto_depth: false, auto_heading: false }),
    { surge: "disarmed", sway: "disarmed", heave: "disarmed", yaw: "disarmed" });
  assert.deepEqual(inputHeld({ armed: true, auto_depth: false, auto_heading: false }),
    { surge: null, sway: null, heave: null, yaw: null });
});
