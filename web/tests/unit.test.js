// @ts-check
// Unit tests of the dashboard's pure logic (no browser): `npm test` inside web/.

import { test } from "node:test";
import assert from "node:assert/strict";

import { readFileSync } from "node:fs";

import { satLaw } from "../js/saturation.js";
import { minJerkAt } from "../js/trajectory.js";
import { FIELDS, fromSlider, sliderScale, toSlider, validateGains } from "../js/gains.js";
import { checkValue, prettyUnit } from "../js/schema.js";
import { TelemetryStore } from "../js/telemetry.js";
import { applyDeadzone, KEYMAP } from "../js/pilot_input.js";
import { wrap180, wrap360 } from "../js/dom.js";

/** @typedef {import("../js/gains.js").Scale} Scale */
/** @typedef {import("../types/wire").Sample} Sample */

/** @type {(a: number | null, b: number, tol?: number) => void} */
const close = (a, b, tol = 1e-9) => assert.ok(a !== null && Math.abs(a - b) <= tol, `${a} != ${b}`);

// Values written by the station's Python (tests/write_golden.py; tests/test_golden.py keeps the
// file current): its saturation law, its minimum-jerk reference, and its schema document.
/**
 * What tests/write_golden.py writes.
 * @type {{
 *   saturation: {name: string, b: number, d: number | null, mu: number, h: number[], u: number[]}[],
 *   min_jerk: {name: string, points: [number, number][], t: number[], pos: number[]}[],
 *   gain_base: {[field: string]: number | null},
 *   gain_checks: {field: string, value: unknown, ok: boolean}[],
 *   schema: import("../types/wire").SchemaDocument,
 * }}
 */
const GOLDEN = JSON.parse(readFileSync(new URL("./golden.json", import.meta.url), "utf8"));
const SCHEMA = GOLDEN.schema;

/**
 * Agreement to 1e-9 relative (exact for an exact zero).
 * @param {number} actual
 * @param {number} expected
 * @param {string} what
 */
function agrees(actual, expected, what) {
  const tol = 1e-9 * Math.max(Math.abs(expected), Math.abs(actual));
  assert.ok(Math.abs(actual - expected) <= tol, `${what}: ${actual} != ${expected}`);
}

test("satLaw agrees with gcs.control.saturation.nl_term on every golden case", () => {
  assert.ok(GOLDEN.saturation.length >= 10);
  for (const c of GOLDEN.saturation) {
    assert.equal(c.h.length, c.u.length);
    c.h.forEach((h, i) => agrees(satLaw(h, c.b, c.d, c.mu), c.u[i], `${c.name} at h = ${h}`));
  }
});

test("minJerkAt agrees with gcs.control.reference.MinJerkTrajectory on every golden case", () => {
  assert.ok(GOLDEN.min_jerk.length >= 3);
  for (const c of GOLDEN.min_jerk) {
    c.t.forEach((t, i) => agrees(minJerkAt(c.points, t), c.pos[i], `${c.name} at t = ${t}`));
  }
});

test("the golden paper trajectories are the schema's paper reference", () => {
  const ref = SCHEMA.trajectory.paper_reference;
  for (const field of /** @type {const} */ (["depth_m", "yaw_deg"])) {
    const c = GOLDEN.min_jerk.find((k) => k.name === `paper ${field}`);
    assert.deepEqual(c?.points, ref[field]);
  }
});

test("validateGains refuses exactly what the station refuses, for every field", () => {
  const specs = SCHEMA.gains.axes.depth.fields;
  const fields = SCHEMA.gains.fields;
  assert.deepEqual(validateGains(GOLDEN.gain_base, specs, fields), {});
  assert.ok(GOLDEN.gain_checks.some((c) => c.ok) && GOLDEN.gain_checks.some((c) => !c.ok));
  for (const { field, value, ok } of GOLDEN.gain_checks) {
    const errs = validateGains({ ...GOLDEN.gain_base, [field]: value }, specs, fields);
    assert.equal(!errs[field], ok, `${field} = ${value}: station says ${ok ? "ok" : "refused"}, page ${errs[field] ?? "ok"}`);
    if (!ok && value !== null) assert.ok(errs[field].includes(/** @type {string} */ (specs[field].allowed)), errs[field]);
  }
});

test("validateGains: the station's wording, each bad field named; no spec, no range check", () => {
  const specs = SCHEMA.gains.axes.depth.fields;
  const bad = validateGains({ b_p: 0, d_p: -1, mu_p: 1.5, b_d: NaN, d_d: null, mu_d: -0.1 }, specs);
  assert.deepEqual(Object.keys(bad).sort(), ["b_d", "b_p", "d_p", "mu_d", "mu_p"]);
  assert.equal(bad.mu_p, `mu_p = 1.5 is outside the allowed range ${specs.mu_p.allowed}`);
  assert.deepEqual(validateGains({ b_p: -5, d_p: null, mu_p: 7, b_d: 1, d_d: 1, mu_d: 1 }, null), {});
  assert.match(validateGains({ ...GOLDEN.gain_base, b_p: NaN }, null).b_p, /must be a number/);
  assert.equal(checkValue("x", { type: "number", exclusiveMaximum: 2 }, 2), "x = 2 is outside the allowed range (-Infinity, 2)");
});

test("the editor's fields are gain fields of the schema, for both axes", () => {
  for (const axis of /** @type {const} */ (["depth", "yaw"])) {
    for (const f of FIELDS) assert.ok(SCHEMA.gains.axes[axis].fields[f], `${axis} ${f}`);
  }
});

test("sliders: linear over a bounded range, logarithmic otherwise, none without a spec", () => {
  const specs = SCHEMA.gains.axes.depth.fields;
  const mu = /** @type {Scale} */ (sliderScale("mu", specs.mu_p));
  assert.equal(mu.log, false);
  const [lo, hi] = [/** @type {number} */ (specs.mu_p.minimum), /** @type {number} */ (specs.mu_p.maximum)];
  assert.equal(fromSlider(mu, toSlider(mu, hi)), hi);
  assert.equal(fromSlider(mu, toSlider(mu, lo)), lo);
  close(fromSlider(mu, toSlider(mu, 0.37)), 0.37);
  const b = /** @type {Scale} */ (sliderScale("b", specs.b_p)); // [0.001, 10000]: seven decades, a log slider over 10^-3..10^3
  assert.equal(b.log, true);
  assert.equal(b.lo, -3);
  assert.equal(b.hi, 3);
  close(fromSlider(b, toSlider(b, 20)), 20, 0.5);
  const narrow = /** @type {Scale} */ (sliderScale("b", { type: "number", minimum: 1, maximum: 50 })); // under two decades
  assert.equal(narrow.log, false);
  assert.equal(sliderScale("b", undefined), null);
  assert.equal(toSlider(null, 3), "0");
});

test("units as the station writes them, shown with their symbols", () => {
  assert.equal(prettyUnit(SCHEMA.gains.axes.yaw.fields.b_p.unit), "N·m/rad^μ");
  assert.equal(prettyUnit(SCHEMA.gains.axes.depth.fields.b_d.unit), "N/(m/s)^μ");
  assert.equal(prettyUnit(SCHEMA.trajectory.axes.yaw_deg.unit), "°");
  assert.equal(prettyUnit("deg/s"), "°/s");
  assert.equal(prettyUnit(""), "");
});

/**
 * A sample with only the fields the store keeps.
 * @param {number} t
 * @param {object} [extra]
 * @returns {Sample}
 */
function sample(t, extra = {}) {
  return /** @type {Sample} */ ({ t, depth_m: t, depth_ref_m: 0, depth_err_m: 0, yaw_deg: 0, yaw_ref_deg: 0, yaw_err_deg: 0,
    tau_heave_n: 0, tau_yaw_nm: 0, thrust_n: [1, 2, 3, 4, 5, 6], ...extra });
}

test("TelemetryStore: bounded ring, window in time order", () => {
  const st = new TelemetryStore(100);
  for (let i = 0; i < 250; i++) st.push(sample(i * 0.05));
  assert.equal(st.size, 100);
  const [t, depth, th5] = st.window(-Infinity, ["depth_m", "thrust5"]);
  assert.equal(t.length, 100);
  close(t[0], 150 * 0.05);
  close(t[99], 249 * 0.05);
  assert.ok(t.every((v, i) => i === 0 || /** @type {number} */ (v) > /** @type {number} */ (t[i - 1])));
  assert.deepEqual(depth, t);
  assert.ok(th5.every((v) => v === 6));
});

test("TelemetryStore: window start, stride keeps the newest sample", () => {
  const st = new TelemetryStore(1000);
  for (let i = 0; i <= 100; i++) st.push(sample(i));
  const [t] = st.window(90, []);
  assert.deepEqual(t, [90, 91, 92, 93, 94, 95, 96, 97, 98, 99, 100]);
  const [ts] = st.window(0, [], 7);
  assert.equal(ts[ts.length - 1], 100);
  assert.ok(ts.length <= Math.ceil(101 / 7));
  assert.deepEqual(st.window(1000, [])[0], []);
});

test("TelemetryStore: duplicate t ignored, time going back restarts history", () => {
  const st = new TelemetryStore(50);
  st.push(sample(1));
  st.push(sample(1));
  assert.equal(st.size, 1);
  st.push(sample(2));
  st.push(sample(0.1));
  assert.equal(st.size, 1);
  close(st.lastT(), 0.1);
});

test("applyDeadzone: zero inside, rescaled to reach ±1", () => {
  assert.equal(applyDeadzone(0.1), 0);
  assert.equal(applyDeadzone(-0.12), 0);
  close(applyDeadzone(1), 1);
  close(applyDeadzone(-1), -1);
  assert.ok(applyDeadzone(0.5) > 0 && applyDeadzone(0.5) < 0.5);
  assert.equal(applyDeadzone(NaN), 0);
});

test("keyboard map covers the four axes both ways", () => {
  const seen = new Set(Object.values(KEYMAP).map(([a, d]) => `${a}${d}`));
  for (const a of ["surge", "sway", "heave", "yaw"]) for (const d of [1, -1]) assert.ok(seen.has(`${a}${d}`));
});

test("angle wrapping", () => {
  close(wrap360(-90), 270);
  close(wrap180(270), -90);
  close(wrap180(180), 180);
  close(wrap180(-180), 180);
});

test("the 3D frame is laid out wide enough for viser's desktop layout, then scaled to fit", async () => {
  const { frameFit } = await import("../js/viewer.js");
  assert.deepEqual(frameFit(400, 300), { scale: 0.5, width: 800, height: 600 });
  assert.deepEqual(frameFit(1000, 500), { scale: 1, width: 1000, height: 500 });
  assert.deepEqual(frameFit(0, 0), { scale: 1, width: 0, height: 0 });
});
