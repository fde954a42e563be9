// @ts-check
// One way to write each kind of number on the dashboard, with its unit: headings, chart time
// ticks, quantities. Pure functions (no DOM), tested with node --test (web/tests/format.test.js).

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

/** True when some tick of the axis falls between whole seconds.
 * @param {(number | null)[]} splits */
function needsDecimal(splits) {
  return splits.some((v) => v !== null && Number.isFinite(v) && Math.abs(v - Math.round(v)) > 1e-6);
}

/** Vehicle-time tick labels of one chart axis: "42 s" under a minute, then "m:ss" and
 *  "h:mm:ss"; all with one decimal when any tick needs it ("1:02.5"), none otherwise.
 * @param {(number | null)[]} splits
 * @returns {string[]} */
export function fmtTimeTicks(splits) {
  const d = needsDecimal(splits) ? 1 : 0;
  return splits.map((v) => {
    if (v === null || !Number.isFinite(v)) return "";
    const neg = v < -1e-9 ? "-" : "";
    const a = Math.abs(v);
    const r = Number(a.toFixed(d));
    if (r < 60) return `${neg}${r.toFixed(d)} s`;
    const h = Math.floor(r / 3600);
    const m = Math.floor((r % 3600) / 60);
    const sec = r - h * 3600 - m * 60;
    const ss = sec.toFixed(d).padStart(d ? 4 : 2, "0");
    return h ? `${neg}${h}:${String(m).padStart(2, "0")}:${ss}` : `${neg}${m}:${ss}`;
  });
}
