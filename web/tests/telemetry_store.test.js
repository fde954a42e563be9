// @ts-check
// The charts' store (js/telemetry.js): chart time, the station's history put before the live
// samples, and a late REST sample that must not throw the history away.

import { test } from "node:test";
import assert from "node:assert/strict";

import { chartTime, TelemetryStore } from "../js/telemetry.js";

/** @typedef {import("../types/wire").Sample} Sample */

/**
 * A sample at vehicle time t (depth = t, to tell them apart), armed with both loops on.
 * @param {number} t
 * @param {object} [extra]
 * @returns {Sample}
 */
function sample(t, extra = {}) {
  return /** @type {Sample} */ ({ t, wall_time: 1000 + t, depth_m: t, depth_ref_m: 0.5, depth_err_m: t - 0.5, yaw_deg: 10,
    yaw_ref_deg: 10, yaw_err_deg: 0, tau_heave_n: 0, tau_yaw_nm: 0, thrust_n: [1, 2, 3, 4, 5, 6], armed: true,
    auto_depth: true, auto_heading: true, ...extra });
}

/** @param {number} from @param {number} to (inclusive, 20 Hz) */
const range = (from, to) => Array.from({ length: Math.round((to - from) * 20) + 1 }, (_, k) => Math.round((from + k * 0.05) * 100) / 100);

test("chartTime: vehicle time live, dive time in replay", () => {
  assert.equal(chartTime(sample(1675.2)), 1675.2);
  const replayed = sample(1675.2, { replay: { recording: "d", time_s: 70.5, duration_s: 100, playing: true, speed: 1 } });
  assert.equal(chartTime(replayed), 70.5);
  const st = new TelemetryStore(10);
  st.push(replayed);
  assert.equal(st.lastT(), 70.5);
  assert.equal(st.latest?.t, 1675.2); // the instruments still read the recorded sample
});

test("prepend: only what is older than the oldest held, in order, no listener told", () => {
  const st = new TelemetryStore(1000);
  let heard = 0;
  st.onSample(() => heard++);
  for (const t of range(10, 12)) st.push(sample(t));
  heard = 0;
  const added = st.prepend(range(0, 11).map((t) => sample(t)));
  assert.equal(added, 200); // 0 .. 9.95: the rows from 10 s on are held already
  assert.equal(heard, 0);
  const [t, depth] = st.window(-Infinity, ["depth_m"]);
  assert.deepEqual(t, range(0, 12));
  assert.deepEqual(depth, range(0, 12));
  assert.equal(st.prepend(range(0, 5).map((t) => sample(t))), 0); // nothing older: nothing added
});

test("prepend into a full ring keeps the newest", () => {
  const st = new TelemetryStore(50);
  for (const t of range(10, 11.45)) st.push(sample(t)); // 30 held
  assert.equal(st.prepend(range(0, 9.95).map((t) => sample(t))), 20);
  const [t] = st.window(-Infinity, []);
  assert.equal(t.length, 50);
  assert.deepEqual(t, range(9, 11.45));
});

test("a late REST sample is dropped; a station that started again starts a new history", () => {
  const st = new TelemetryStore(100);
  for (const t of range(100, 102)) st.push(sample(t));
  const latest = st.latest;
  st.push(sample(60)); // the answer of a REST call made at 60 s, read after the websocket's 102 s
  assert.equal(st.size, 41);
  assert.equal(st.latest, latest);
  st.push(sample(0.05, { wall_time: 2000 })); // later on the wall clock, earlier in vehicle time
  assert.equal(st.size, 1);
  assert.equal(st.lastT(), 0.05);
});
