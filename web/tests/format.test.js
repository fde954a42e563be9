// @ts-check
// The dashboard's number formats (js/format.js).
import { test } from "node:test";
import assert from "node:assert/strict";

import { fmtHeading, fmtQty, fmtTimeTicks } from "../js/format.js";

test("one heading format, 000-359", () => {
  assert.equal(fmtHeading(45), "045°");
  assert.equal(fmtHeading(-0.0), "000°");
  assert.equal(fmtHeading(-0.4), "000°");
  assert.equal(fmtHeading(359.6), "000°");
  assert.equal(fmtHeading(360), "000°");
  assert.equal(fmtHeading(-90), "270°");
  assert.equal(fmtHeading(179.5), "180°");
  assert.equal(fmtHeading(-179.6), "180°");
  assert.equal(fmtHeading(NaN), "—");
});

test("quantities carry their unit and never show -0", () => {
  assert.equal(fmtQty(0.4249, 2, "m"), "0.42 m");
  assert.equal(fmtQty(-0.001, 2, "m"), "0.00 m");
  assert.equal(fmtQty(12.345, 1, "N·m"), "12.3 N·m");
  assert.equal(fmtQty(1.5, 1, "°"), "1.5°");
  assert.equal(fmtQty(undefined, 1, "m"), "—");
});

test("time ticks keep the half second when a tick needs it, on every tick", () => {
  assert.deepEqual(fmtTimeTicks([40, 45, 50]), ["40 s", "45 s", "50 s"]);
  assert.deepEqual(fmtTimeTicks([41, 41.5, 42]), ["41.0 s", "41.5 s", "42.0 s"]);
  assert.deepEqual(fmtTimeTicks([61.5, 62, 62.5]), ["1:01.5", "1:02.0", "1:02.5"]);
  assert.deepEqual(fmtTimeTicks([120, 150, 180]), ["2:00", "2:30", "3:00"]);
  assert.deepEqual(fmtTimeTicks([3599.5, 3600]), ["59:59.5", "1:00:00.0"]);
  assert.deepEqual(fmtTimeTicks([59.96, 60]), ["1:00.0", "1:00.0"]); // rounding up crosses the minute
});

import { describeJumps, firstWaypointJumps, JUMP_LIMITS } from "../js/trajectory.js";

test("a first waypoint at t = 0 far from the present state is a jump; later or near is not", () => {
  const tel = { depth_m: 0.42, yaw_deg: 45 };
  const jumps = firstWaypointJumps({ depth_m: [[0, 0.2], [5, 0.6]], yaw_deg: [[0, 0], [4, 90]] }, tel);
  assert.deepEqual(jumps, [{ field: "depth_m", from: 0.42, to: 0.2 }, { field: "yaw_deg", from: 45, to: 0 }]);
  assert.equal(describeJumps(jumps), "depth 0.42 m → 0.20 m, heading 045° → 000°");
  assert.deepEqual(firstWaypointJumps({ depth_m: [[5, 0.2]], yaw_deg: [[0.5, 0]] }, tel), []);
  assert.deepEqual(firstWaypointJumps({ depth_m: [[0, 0.42 + JUMP_LIMITS.depth_m - 1e-9]] }, tel), []);
  // headings compare the short way round: 358° is 4° from 002°
  assert.deepEqual(firstWaypointJumps({ yaw_deg: [[0, -2]] }, { depth_m: 0, yaw_deg: 2 }), []);
  assert.equal(firstWaypointJumps({ yaw_deg: [[0, -8]] }, { depth_m: 0, yaw_deg: 2 }).length, 1);
});
