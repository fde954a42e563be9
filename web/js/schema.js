// @ts-check
// The station's definitions, read from GET /api/v1/schema (gcs/api/schema.py): gain fields with
// their ranges and units, the presets, the paper's reference trajectory, telemetry units. The
// dashboard keeps no copy of them; this module fetches the document once and interprets it.

import { api } from "./api.js";

/** @typedef {import("../types/wire").SchemaDocument} SchemaDocument */
/** @typedef {import("../types/wire").GainFieldSpec} GainFieldSpec */

/** @type {Promise<SchemaDocument> | null} */
let pending = null;

/**
 * The schema document (fetched once; a failed fetch is tried again on the next call).
 * @returns {Promise<SchemaDocument>}
 */
export function loadSchema() {
  if (!pending) {
    pending = api.schema().catch((e) => {
      pending = null;
      throw e;
    });
  }
  return pending;
}

/**
 * A unit as the station writes it ("N*m/rad^mu", "deg/s") for display ("N·m/rad^μ", "°/s").
 * @param {string | null | undefined} unit
 */
export function prettyUnit(unit) {
  if (!unit) return "";
  return String(unit).replace(/\*/g, "·").replace(/\^mu\b/g, "^μ").replace(/\bdeg\b/g, "°");
}

/**
 * Whether a field spec takes null (the schema's `"type": ["number", "null"]`: null is ∞).
 * @param {Partial<GainFieldSpec> | null | undefined} spec
 */
export function isNullable(spec) {
  const t = spec?.type;
  return Array.isArray(t) ? t.includes("null") : t === "null";
}

/**
 * Lower and upper bounds of a spec, as {lo, loIn, hi, hiIn} (±Infinity when unbounded).
 * @param {Partial<GainFieldSpec> | null | undefined} spec
 */
export function boundsOf(spec) {
  const b = { lo: -Infinity, loIn: false, hi: Infinity, hiIn: false };
  if (typeof spec?.minimum === "number") Object.assign(b, { lo: spec.minimum, loIn: true });
  if (typeof spec?.exclusiveMinimum === "number") Object.assign(b, { lo: spec.exclusiveMinimum, loIn: false });
  if (typeof spec?.maximum === "number") Object.assign(b, { hi: spec.maximum, hiIn: true });
  if (typeof spec?.exclusiveMaximum === "number") Object.assign(b, { hi: spec.exclusiveMaximum, hiIn: false });
  return b;
}

/**
 * Check one value against a field spec of the schema; "" when it is allowed, else a message
 * worded like the station's 422 ("mu_p = 1.5 is outside the allowed range [0, 1]").
 * @param {string} name
 * @param {Partial<GainFieldSpec>} spec
 * @param {unknown} v
 */
export function checkValue(name, spec, v) {
  const nullable = isNullable(spec);
  if (v === null) return nullable ? "" : `${name} must be a number`;
  if (typeof v !== "number" || !Number.isFinite(v)) return `${name} must be a number${nullable ? " (or ∞)" : ""}`;
  const { lo, loIn, hi, hiIn } = boundsOf(spec);
  const ok = (loIn ? v >= lo : v > lo) && (hiIn ? v <= hi : v < hi);
  return ok ? "" : `${name} = ${v} is outside the allowed range ${spec.allowed ?? `${loIn ? "[" : "("}${lo}, ${hi}${hiIn ? "]" : ")"}`}`;
}
