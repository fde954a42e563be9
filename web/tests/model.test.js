// @ts-check
// The Model tab's pure logic (no browser): the rows it shows for a model state and a report.

import { test } from "node:test";
import assert from "node:assert/strict";

import { modelRows, sig } from "../js/model.js";

const STATE = {
  origin: "vehicle file",
  parameters: {
    heave: {
      inertia: { unit: "kg", symbol: "m - Z_w'", file: 66.7, value: 66.7, ci95: [], source: "vehicle file" },
      net_buoyancy: { unit: "N", symbol: "B - W", file: 9, value: 10.5, ci95: [10.4, 10.6], source: "identified" },
    },
    yaw: { inertia: { unit: "kg m^2", symbol: "I_z - N_r'", file: 1.04, value: 1.04, ci95: null, source: "vehicle file" } },
  },
};
const REPORT = {
  axes: { heave: { parameters: { inertia: { value: 70.12345, ci95: [68, 72], verdict: "well determined (+-2.9 %)", trusted: true } } } },
};

test("rows pair the station's model with a report's estimates", () => {
  const rows = modelRows(STATE, REPORT);
  assert.deepEqual(rows.map((r) => `${r.axis}.${r.name}`), ["heave.inertia", "heave.net_buoyancy", "yaw.inertia"]);
  assert.deepEqual([rows[0].file, rows[0].used, rows[0].identified, rows[0].ci95, rows[0].trusted], [66.7, 66.7, 70.12345, [68, 72], true]);
  // no estimate: the interval of the overlay in use is shown, nothing identified
  assert.deepEqual([rows[1].used, rows[1].identified, rows[1].ci95, rows[1].verdict], [10.5, null, [10.4, 10.6], ""]);
  assert.equal(rows[2].identified, null);
  assert.deepEqual(modelRows(null, null), []);
});

test("numbers are shown to four significant figures", () => {
  assert.equal(sig(70.12345), "70.12");
  assert.equal(sig(0.000123456), "0.0001235");
  assert.equal(sig(null), "—");
  assert.equal(sig(Number.NaN), "—");
});
