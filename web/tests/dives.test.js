// @ts-check
// The dive pickers' choice (js/dive_choice.js), the Model tab's offer (js/model.js) and a note's
// length as the station counts it (js/dive_note.js), without a browser.

import { test } from "node:test";
import assert from "node:assert/strict";

import { choiceOf, chooseDive } from "../js/dive_choice.js";
import { noteCount, noteLength } from "../js/dive_note.js";
import { identifiable } from "../js/model.js";

const ids = (/** @type {string[]} */ ...xs) => xs.map((id) => ({ id }));

test("a picker shows the newest dive until the user chooses another, and follows new dives", () => {
  assert.equal(chooseDive(ids("b", "a"), null), "b");
  assert.equal(chooseDive(ids("c", "b", "a"), null), "c", "a new dive is followed");
  assert.equal(chooseDive(ids("c", "b", "a"), "a"), "a", "an explicit choice is kept");
  assert.equal(chooseDive(ids("c", "b"), "a"), "c", "a chosen dive that is gone gives way to the newest");
  assert.equal(chooseDive([], "a"), null);
  assert.equal(choiceOf(ids("c", "b", "a"), "c"), null, "choosing the newest is following it");
  assert.equal(choiceOf(ids("c", "b", "a"), "b"), "b");
});

test("the Model tab offers complete dives that are not short, newest first", () => {
  const rows = [
    { id: "rec", complete: false, short: false },
    { id: "blip", complete: true, short: true },
    { id: "dive2", complete: true, short: false },
    { id: "damaged", complete: false, short: false },
    { id: "dive1", complete: true },
  ];
  assert.deepEqual(identifiable(/** @type {any} */ (rows)).map((d) => d.id), ["dive2", "dive1"]);
});

test("a note's length is counted in code points, as the station counts it", () => {
  assert.equal(noteLength("abc"), 3);
  assert.equal("🐟🐟".length, 4);
  assert.equal(noteLength("🐟🐟"), 2);
  assert.deepEqual(noteCount("🐟".repeat(2000), 2000), { text: "2000 / 2000", over: false });
  assert.deepEqual(noteCount("é".repeat(2003), 2000), { text: "2003 / 2000: 3 too many", over: true });
});
