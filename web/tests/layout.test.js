// @ts-check
// The research workbench's pure parts: which tab opens it (js/workbench.js), numbers at the
// precision that matters (js/format.js fmtSig), the history's folding of lease moves
// (js/lease_history.js).
import { test } from "node:test";
import assert from "node:assert/strict";

import { fmtSig } from "../js/format.js";
import { LEASE_WINDOW_S, LeaseFolder, leaseMover } from "../js/lease_history.js";
import { layoutFor } from "../js/workbench.js";

test("the research tabs open the workbench, the flying tabs the three columns", () => {
  assert.deepEqual(["tuning", "model", "mission"].map(layoutFor), ["workbench", "workbench", "workbench"]);
  assert.deepEqual(["gains", "trajectory", "disturbance", "x-tuning"].map(layoutFor), ["flight", "flight", "flight", "flight"]);
});

test("gains at four significant digits, as wide as they need", () => {
  assert.equal(fmtSig(13.351494520010325), "13.35");
  assert.equal(fmtSig(0.22722612921647797), "0.2272");
  assert.equal(fmtSig(0.00011437481734488664), "0.0001144");
  assert.equal(fmtSig(20), "20");
  assert.equal(fmtSig(0.05), "0.05");
  assert.equal(fmtSig(123456.7), "123500");
  assert.equal(fmtSig(-0.000001, 2), "-0.000001");
  assert.equal(fmtSig(-0), "0");
  assert.equal(fmtSig(0.0998328, 3), "0.0998");
  assert.equal(fmtSig(null), "—");
  assert.equal(fmtSig(Number.NaN), "—");
});

test("a lease move's pilot is read from the station's event text", () => {
  assert.equal(leaseMover("control_taken: rig (rest) holds control"), "rig");
  assert.equal(leaseMover("control_taken: my laptop (websocket) holds control from rig"), "my laptop");
  assert.equal(leaseMover("control_released: rig no longer holds control"), "rig");
  assert.equal(leaseMover("control_taken: a (b) (rest) holds control"), "a (b)");
  assert.equal(leaseMover("link_lost raised: vehicle link lost"), null);
  assert.equal(leaseMover("control_takenx: rig (rest) holds control"), null);
});

test("consecutive moves of one pilot within the window are one line", () => {
  const f = new LeaseFolder();
  /** @type {(who: string, t: number) => import("../js/lease_history.js").LeaseRun | null} */
  const take = (who, t) => f.add(`control_taken: ${who} (rest) holds control`, t);
  /** @type {(who: string, t: number) => import("../js/lease_history.js").LeaseRun | null} */
  const release = (who, t) => f.add(`control_released: ${who} no longer holds control`, t);
  assert.equal(take("rig", 100), null); // the first move is a line of its own
  assert.equal(release("rig", 101)?.count, 2);
  assert.equal(take("rig", 102)?.count, 3);
  const run = release("rig", 102 + LEASE_WINDOW_S);
  assert.deepEqual(run, { mover: "rig", count: 4, first: 100, last: 162 });
  assert.equal(take("rig", 162 + LEASE_WINDOW_S + 0.5), null, "after a pause longer than the window: a new line");
  assert.equal(take("other", 225), null, "another pilot: a new line");
  assert.equal(release("other", 226)?.count, 2);
  assert.equal(f.add("link_lost raised: vehicle link lost", 227), null);
  assert.equal(release("other", 228), null, "a line of something else in between: a new line");
});
