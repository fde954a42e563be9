// @ts-check
// The dashboard's number formats (js/format.js).
import { test } from "node:test";
import assert from "node:assert/strict";

import { fmtHeading, fmtQty, fmtTimeTicks, fmtVehicleTime, fmtWallClock, headingValue } from "../js/format.js";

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
  // a trajectory's or a set-point's -45 is the heading 315; whole turns fold away
  assert.equal(fmtHeading(-45), "315°");
  assert.equal(fmtHeading(359.4), "359°");
  assert.equal(fmtHeading(-405), "315°");
  assert.equal(fmtHeading(720.2), "000°");
  // halves round up, as Math.round and the station's fmt_heading do: -179.5 -> -179 -> 181
  assert.equal(fmtHeading(-179.5), "181°");
  assert.equal(fmtHeading(null), "—");
});

test("a heading field shows the heading the station holds, in [0, 360)", () => {
  assert.equal(headingValue(-45), 315);
  assert.equal(headingValue(-45, 1), 315);
  assert.equal(headingValue(-0.04, 1), 0); // rounds to -0.0: never "-0"
  assert.ok(Object.is(headingValue(-0.04, 1), 0));
  assert.equal(headingValue(359.96, 1), 0); // 360.0 is 0.0
  assert.equal(headingValue(359.94, 1), 359.9);
  assert.equal(headingValue(-360.5, 1), 359.5);
  assert.equal(headingValue(90.25, 1), 90.3);
  assert.ok(Number.isNaN(headingValue(NaN)));
});

test("vehicle time as the charts write it: s, m:ss, h:mm:ss", () => {
  assert.equal(fmtVehicleTime(3725), "1:02:05"); // 1 h 2 min 5 s
  assert.equal(fmtVehicleTime(42), "42 s");
  assert.equal(fmtVehicleTime(59.6), "1:00"); // rounds up across the minute
  assert.equal(fmtVehicleTime(60), "1:00");
  assert.equal(fmtVehicleTime(605), "10:05");
  assert.equal(fmtVehicleTime(3599.4), "59:59");
  assert.equal(fmtVehicleTime(62.54, 1), "1:02.5");
  assert.equal(fmtVehicleTime(7.25, 1), "7.3 s"); // 7.25 is exact in binary: the half rounds up
  assert.equal(fmtVehicleTime(3725.04, 1), "1:02:05.0");
  assert.equal(fmtVehicleTime(0), "0 s");
  assert.equal(fmtVehicleTime(-3), "-3 s");
  assert.equal(fmtVehicleTime(null), "—");
  assert.equal(fmtVehicleTime(NaN), "—");
});

test("the wall clock of a moment is HH:MM:SS in the browser's zone", () => {
  const wall = new Date(2026, 0, 2, 3, 4, 5, 900).getTime() / 1000; // 03:04:05.9 local
  assert.equal(fmtWallClock(wall), "03:04:05"); // the clock's second, not rounded up
  assert.equal(fmtWallClock(new Date(2026, 5, 30, 23, 59, 59).getTime() / 1000), "23:59:59");
  assert.equal(fmtWallClock(undefined), "—");
  assert.equal(fmtWallClock(Number.NaN), "—");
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
