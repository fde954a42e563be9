// @ts-check
// What acts on the vehicle now, read from the station's own report (a telemetry sample, or the
// status's `armed` and `modes`), never from what the page last asked for. The station keeps
// the auto modes while disarmed (arming engages them, holding where the vehicle is), but a
// reference, its error and the loop's hold act only while it is armed with the axis's auto mode
// on; pilot input moves nothing while disarmed, nor on an axis an auto mode holds (the loop
// writes that axis's wrench: gcs/flight/core.py). One definition for the flight card, the
// instruments, the charts and the pilot-input indicator, so none of them shows stale state.

/** @typedef {import("../types/wire").Sample} Sample */
/** @typedef {"surge" | "sway" | "heave" | "yaw"} InputAxis */
/** A report of the station: a telemetry sample, or `{armed, ...status.modes}`. */
/** @typedef {{armed?: boolean | null, auto_depth?: boolean | null, auto_heading?: boolean | null}} Report */

/** Which loops act now. `armed: null` (the control process being replaced) is not armed.
 * @param {Report | null | undefined} r
 * @returns {{armed: boolean, depth: boolean, heading: boolean}} */
export function acting(r) {
  const armed = r?.armed === true;
  return { armed, depth: armed && r?.auto_depth === true, heading: armed && r?.auto_heading === true };
}

/** The sample fields that mean something only while their axis's loop acts. */
const LOOP_FIELDS = /** @type {const} */ ({
  depth: ["depth_ref_m", "depth_err_m", "depth_rate_ref_mps"],
  heading: ["yaw_ref_deg", "yaw_err_deg", "yaw_rate_ref_dps"],
});

/**
 * The sample as the dashboard shows it: the reference and error fields of an axis whose loop
 * does not act are null ("—" on the readouts, a gap on the charts, no target bug).
 * @template {Partial<Sample> | null | undefined} S
 * @param {S} s
 * @returns {S}
 */
export function shownSample(s) {
  if (!s) return s;
  const a = acting(s);
  if (a.depth && a.heading) return s;
  /** @type {Record<string, unknown>} */
  const out = { ...s };
  for (const axis of /** @type {const} */ (["depth", "heading"])) {
    if (!a[axis]) for (const f of LOOP_FIELDS[axis]) out[f] = null;
  }
  return /** @type {S} */ (out);
}

/**
 * Why pilot input on each axis does not act now, or null where it does.
 * @param {Report | null | undefined} r
 * @returns {Record<InputAxis, string | null>}
 */
export function inputHeld(r) {
  const a = acting(r);
  if (!a.armed) return { surge: "disarmed", sway: "disarmed", heave: "disarmed", yaw: "disarmed" };
  return {
    surge: null,
    sway: null,
    heave: a.depth ? "heave held by auto depth" : null,
    yaw: a.heading ? "yaw held by auto heading" : null,
  };
}
