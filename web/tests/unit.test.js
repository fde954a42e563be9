// Unit tests of the dashboard's pure logic (no browser): `npm test` inside web/.

import { test } from "node:test";
import assert from "node:assert/strict";

import { satLaw } from "../js/saturation.js";
import { minJerkAt, PAPER_REFERENCE } from "../js/trajectory.js";
import { validateGains } from "../js/gains.js";
import { TelemetryStore } from "../js/telemetry.js";
import { applyDeadzone, KEYMAP } from "../js/pilot_input.js";
import { wrap180, wrap360 } from "../js/dom.js";

const close = (a, b, tol = 1e-9) => assert.ok(Math.abs(a - b) <= tol, `${a} != ${b}`);

test("satLaw: d = ∞ is the linear law b·h", () => {
  for (const h of [-2, -0.1, 0, 0.3, 5]) close(satLaw(h, 7, null, 0.3), 7 * h);
});

test("satLaw: linear inside |h| ≤ d, power law outside, continuous at d", () => {
  const b = 20, d = 0.05, mu = 0.1;
  close(satLaw(0.02, b, d, mu), b * d ** (mu - 1) * 0.02);
  close(satLaw(0.3, b, d, mu), b * 0.3 ** mu);
  close(satLaw(-0.3, b, d, mu), -b * 0.3 ** mu);
  close(satLaw(d, b, d, mu), satLaw(d * (1 + 1e-12), b, d, mu), 1e-6);
  close(satLaw(0, b, d, mu), 0);
});

test("satLaw: μ = 1 is linear whatever d", () => {
  for (const h of [-1, 0.01, 0.7]) close(satLaw(h, 3, 0.2, 1), 3 * h);
});

test("validateGains: accepts the paper-like values, names each bad field", () => {
  const ok = { b_p: 70, d_p: null, mu_p: 1, b_d: 5, d_d: 0.1, mu_d: 0 };
  assert.deepEqual(validateGains(ok), {});
  const bad = validateGains({ b_p: 0, d_p: -1, mu_p: 1.5, b_d: NaN, d_d: null, mu_d: -0.1 });
  assert.deepEqual(Object.keys(bad).sort(), ["b_d", "b_p", "d_p", "mu_d", "mu_p"]);
  assert.match(bad.mu_p, /mu_p = 1\.5 is outside the allowed range \[0, 1\]/);
});

test("minJerkAt: passes through waypoints, holds outside, midpoint halfway", () => {
  const pts = PAPER_REFERENCE.depth_m;
  for (const [t, v] of pts) close(minJerkAt(pts, t), v);
  close(minJerkAt(pts, -1), 0.2);
  close(minJerkAt(pts, 99), 0.7);
  close(minJerkAt(pts, 2.5), 0.4);
  close(minJerkAt(PAPER_REFERENCE.yaw_deg, 12), 22.5);
});

test("paper reference matches the brief", () => {
  assert.deepEqual(PAPER_REFERENCE.depth_m, [[0, 0.2], [5, 0.6], [12, 0.6], [17, 0.4], [22, 0.4], [26, 0.7], [30, 0.7]]);
  assert.deepEqual(PAPER_REFERENCE.yaw_deg, [[0, 0], [4, 90], [10, 90], [14, -45], [20, -45], [24, 30], [30, 30]]);
});

function sample(t, extra = {}) {
  return { t, depth_m: t, depth_ref_m: 0, depth_err_m: 0, yaw_deg: 0, yaw_ref_deg: 0, yaw_err_deg: 0,
    tau_heave_n: 0, tau_yaw_nm: 0, thrust_n: [1, 2, 3, 4, 5, 6], ...extra };
}

test("TelemetryStore: bounded ring, window in time order", () => {
  const st = new TelemetryStore(100);
  for (let i = 0; i < 250; i++) st.push(sample(i * 0.05));
  assert.equal(st.size, 100);
  const [t, depth, th5] = st.window(-Infinity, ["depth_m", "thrust5"]);
  assert.equal(t.length, 100);
  close(t[0], 150 * 0.05);
  close(t[99], 249 * 0.05);
  assert.ok(t.every((v, i) => i === 0 || v > t[i - 1]));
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
