// @ts-check
// A confirmed value held against reports older than the command (js/echo.js).
import { test } from "node:test";
import assert from "node:assert/strict";

import { Echo, HOLD_MS } from "../js/echo.js";

test("a report older than the confirmed command does not undo it", () => {
  const e = new Echo();
  assert.equal(e.believe("auto_depth", false, 0), true); // nothing confirmed: reports are shown
  e.confirmed("auto_depth", true, 1000);
  assert.equal(e.believe("auto_depth", false, 1010), false); // a sample from before the command
  assert.equal(e.believe("auto_depth", false, 1000 + HOLD_MS - 1), false);
  assert.equal(e.believe("auto_heading", false, 1010), true); // another key is not held
});

test("once a report agrees, the next that disagrees is believed at once", () => {
  const e = new Echo();
  e.confirmed("auto_depth", true, 1000);
  assert.equal(e.believe("auto_depth", true, 1100), true); // the stream caught up
  assert.equal(e.believe("auto_depth", false, 1200), true); // someone else turned it off
});

test("after the hold, the station's word wins even if no report ever agreed", () => {
  const e = new Echo();
  e.confirmed("auto_depth", true, 1000);
  assert.equal(e.believe("auto_depth", false, 1000 + HOLD_MS), true);
  assert.equal(e.believe("auto_depth", false, 1000 + HOLD_MS + 1), true);
});
