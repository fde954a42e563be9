// @ts-check
// A number field that shows a value the station computed (a proposed or tuned gain) at the
// precision that matters, "13.35" rather than "13.351494520010325", which would not fit: the
// whole value is in its title, and in the field while it is being edited, so nothing is lost.
// Reading the field gives the whole value back unless the pilot typed another.

import { fmtSig } from "./format.js";

/**
 * Show `v` in `input` at `digits` significant digits (empty for null).
 * @param {HTMLInputElement} input
 * @param {number | null | undefined} v
 * @param {number} [digits]
 */
export function showNumber(input, v, digits = 4) {
  const known = typeof v === "number" && Number.isFinite(v);
  input.dataset.full = known ? String(v) : "";
  input.dataset.shown = known ? fmtSig(v, digits) : "";
  input.value = input.dataset.shown;
  input.title = known ? String(v) : "";
  if (input.dataset.compact) return;
  input.dataset.compact = "true";
  input.addEventListener("focus", () => { if (input.value === input.dataset.shown) input.value = input.dataset.full ?? ""; });
  input.addEventListener("blur", () => { if (input.value === input.dataset.full) input.value = input.dataset.shown ?? ""; });
}

/**
 * The field's number: the whole value shown by showNumber while it is as shown, else what was
 * typed (NaN when empty or not a number).
 * @param {HTMLInputElement} input
 */
export function fieldNumber(input) {
  const text = input.value.trim();
  if (text === "") return NaN;
  if (input.dataset.full && (text === input.dataset.shown || text === input.dataset.full)) return Number(input.dataset.full);
  return Number(text);
}
