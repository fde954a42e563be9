// @ts-check
// One way to write each kind of number on the dashboard, with its unit: headings, vehicle time
// (chart ticks, alarms, events, the status bar) with the wall clock for tooltips, quantities.
// Pure functions (no DOM), tested with node --test (web/tests/format.test.js).

/** A heading as the pilot reads it: three digits, 000-359, and the degree sign ("045°").
 *  359.6° rounds to 000°, never to 360°; -0.0 is 000°.
 * @param {number | null | undefined} deg */
export function fmtHeading(deg) {
  if (deg === null || deg === undefined || !Number.isFinite(deg)) return "—";
  const w = ((Math.round(deg) % 360) + 360) % 360;
  return `${String(w).padStart(3, "0")}°`;
}

/** A number with its unit ("0.42 m"); "—" when unknown.
 * @param {number | null | undefined} x
 * @param {number} digits
 * @param {string} [unit] */
export function fmtQty(x, digits, unit) {
  if (x === null || x === undefined || !Number.isFinite(x)) return "—";
  const v = Math.abs(x) < 0.5 * 10 ** -digits ? 0 : x; // no "-0.00"
  return `${v.toFixed(digits)}${unit ? (unit === "°" ? "°" : ` ${unit}`) : ""}`;
}

/** A heading's value for a number field, normalised into [0, 360) at ``digits`` decimals
 *  (-45 → 315, 359.96 → 0 at one decimal): what a field shows after the station took it.
 * @param {number} deg
 * @param {number} [digits] */
export function headingValue(deg, digits = 0) {
  if (!Number.isFinite(deg)) return NaN;
  const k = 10 ** digits;
  const w = ((Math.round(deg * k) % (360 * k)) + 360 * k) % (360 * k);
  return w / k + 0; // + 0: never -0
}

/** Vehicle time as the charts write it: "42 s" under a minute, then "m:ss" and "h:mm:ss", with
 *  ``digits`` decimals (3725 → "1:02:05", 62.5 at one decimal → "1:02.5"); "—" when unknown.
 *  The one time base of the dashboard: alarms, events and the status bar use it too.
 * @param {number | null | undefined} t seconds of vehicle time
 * @param {number} [digits] */
export function fmtVehicleTime(t, digits = 0) {
  if (t === null || t === undefined || !Number.isFinite(t)) return "—";
  const neg = t < -1e-9 ? "-" : "";
  const r = Number(Math.abs(t).toFixed(digits));
  if (r < 60) return `${neg}${r.toFixed(digits)} s`;
  const h = Math.floor(r / 3600);
  const m = Math.floor((r % 3600) / 60);
  const ss = (r - h * 3600 - m * 60).toFixed(digits).padStart(digits ? digits + 3 : 2, "0");
  return h ? `${neg}${h}:${String(m).padStart(2, "0")}:${ss}` : `${neg}${m}:${ss}`;
}

/** The wall clock of a moment, "HH:MM:SS" in the browser's time zone: what a vehicle time's
 *  tooltip adds ("wall clock 14:03:07"); "—" when unknown.
 * @param {unknown} wall seconds since the epoch */
export function fmtWallClock(wall) {
  if (typeof wall !== "number" || !Number.isFinite(wall)) return "—";
  const d = new Date(wall * 1000);
  return [d.getHours(), d.getMinutes(), d.getSeconds()].map((x) => String(x).padStart(2, "0")).join(":");
}

/** True when some tick of the axis falls between whole seconds.
 * @param {(number | null)[]} splits */
function needsDecimal(splits) {
  return splits.some((v) => v !== null && Number.isFinite(v) && Math.abs(v - Math.round(v)) > 1e-6);
}

/** Vehicle-time tick labels of one chart axis (fmtVehicleTime), all with one decimal when any
 *  tick needs it ("1:02.5"), none otherwise.
 * @param {(number | null)[]} splits
 * @returns {string[]} */
export function fmtTimeTicks(splits) {
  const d = needsDecimal(splits) ? 1 : 0;
  return splits.map((v) => (v === null || !Number.isFinite(v) ? "" : fmtVehicleTime(v, d)));
}

/** A number at `digits` significant digits, as wide as it needs and no wider: a tuned gain
 *  13.351494520010325 is "13.35", 0.00011437481734488664 is "0.0001144", 20 is "20". Tables and
 *  fields show this; the whole value goes in the title (and in a field while it is edited).
 *  "—" when unknown.
 * @param {number | null | undefined} x
 * @param {number} [digits] */
export function fmtSig(x, digits = 4) {
  if (x === null || x === undefined || !Number.isFinite(x)) return "—";
  return String(Number(x.toPrecision(digits)) + 0); // + 0: never "-0"
}
