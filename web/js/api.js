// @ts-check
// REST client for the station's /api/v1 endpoints. Every call carries the token and the
// websocket's client id (auth.js); a 401 asks for a token (login overlay), a 409 about the
// control lease makes the access UI re-read who holds control.

import { auth, isLeaseConflict } from "./auth.js";

/** @typedef {import("../types/wire").Problem} Problem */
/** @typedef {import("../types/wire").Status} Status */
/** @typedef {import("../types/wire").Sample} Sample */
/** @typedef {import("../types/wire").Modes} Modes */
/** @typedef {import("../types/wire").ModesIn} ModesIn */
/** @typedef {import("../types/wire").GainSet} GainSet */
/** @typedef {import("../types/wire").GainsIn} GainsIn */
/** @typedef {import("../types/wire").Setpoint} Setpoint */
/** @typedef {import("../types/wire").SetpointIn} SetpointIn */
/** @typedef {import("../types/wire").TrajectoryIn} TrajectoryIn */
/** @typedef {import("../types/wire").TrajectoryState} TrajectoryState */
/** @typedef {import("../types/wire").Disturbance} Disturbance */
/** @typedef {import("../types/wire").DisturbanceIn} DisturbanceIn */
/** @typedef {import("../types/wire").ControlState} ControlState */
/** @typedef {import("../types/wire").SchemaDocument} SchemaDocument */

const BASE = "/api/v1";

/** Whether this page opens a websocket whose hello a command waits for (not the dive log's). */
let helloExpected = true;

/** For a page without a websocket (dives.html): its commands go out at once, as a script's
 *  would, instead of waiting out whenIdentified's timeout for a hello that never comes. */
export function withoutWebsocket() {
  helloExpected = false;
}

/** Error carrying the HTTP status and the server's parsed `detail`. */
export class ApiError extends Error {
  /**
   * @param {number} status HTTP status (0: the station did not answer)
   * @param {unknown} detail the answer's `detail` (a string, or a list of problems for a 422)
   * @param {string} message
   */
  constructor(status, detail, message) {
    super(message);
    this.status = status;
    this.detail = detail;
  }

  /**
   * 422 details as {field: msg} (messages for the same field are joined).
   * @returns {{[field: string]: string}}
   */
  fieldErrors() {
    /** @type {{[field: string]: string}} */
    const out = {};
    if (Array.isArray(this.detail)) {
      for (const d of /** @type {Problem[]} */ (this.detail)) {
        const field = d.field ?? (Array.isArray(d.loc) ? d.loc[d.loc.length - 1] : "") ?? "";
        const msg = d.msg ?? JSON.stringify(d);
        out[field] = out[field] ? `${out[field]}; ${msg}` : msg;
      }
    }
    return out;
  }
}

/**
 * @param {number} status
 * @param {unknown} detail
 */
function describe(status, detail) {
  if (typeof detail === "string") return detail;
  if (Array.isArray(detail)) return detail.map((/** @type {Problem} */ d) => d.msg ?? JSON.stringify(d)).join("; ");
  if (detail && typeof detail === "object") return JSON.stringify(detail);
  return `HTTP ${status}`;
}

/**
 * One REST call: JSON in and out, the token and client id attached, errors as ApiError.
 * With `contentType`, `body` is text sent as it is (a mission file's YAML, for instance).
 * The answer is the parsed JSON (or the text, or null for an empty body): what it holds is
 * for the caller to say (types/wire.d.ts).
 * @param {string} method
 * @param {string} path under /api/v1
 * @param {unknown} [body]
 * @param {string} [contentType]
 * @returns {Promise<unknown>}
 */
export async function request(method, path, body, contentType) {
  /** @type {Record<string, string>} */
  const headers = {};
  /** @type {RequestInit & {headers: Record<string, string>}} */
  const init = { method, headers };
  if (body !== undefined) {
    init.headers["Content-Type"] = contentType ?? "application/json";
    init.body = contentType ? /** @type {string} */ (body) : JSON.stringify(body);
  }
  // A command from a page that is still connecting waits (briefly) for its websocket's hello,
  // so that it goes out as this dashboard's, not as an anonymous script's.
  if (method !== "GET" && helloExpected) await auth.whenIdentified();
  let res;
  try {
    res = await auth.fetch(BASE + path, init);
  } catch (err) {
    const e = /** @type {Error & {status?: number}} */ (err);
    if (e.status === 401) throw new ApiError(401, e.message, e.message);
    throw new ApiError(0, null, `station unreachable (${e.message})`);
  }
  const text = await res.text();
  /** @type {unknown} */
  let data = null;
  if (text) {
    try { data = JSON.parse(text); } catch { data = text; }
  }
  if (!res.ok) {
    const detail = data && typeof data === "object" && "detail" in data ? data.detail : data;
    if (isLeaseConflict(res.status, detail)) auth.noteConflict(detail);
    throw new ApiError(res.status, detail, describe(res.status, detail));
  }
  return data;
}

/**
 * @template T
 * @param {Promise<unknown>} p
 * @returns {Promise<T>}
 */
const as = (p) => /** @type {Promise<T>} */ (p);

/** The REST calls of the dashboard's main page, each with the answer's type (types/wire.d.ts). */
export const api = {
  /** @returns {Promise<SchemaDocument>} */
  schema: () => as(request("GET", "/schema")),
  /** @returns {Promise<Status>} */
  status: () => as(request("GET", "/status")),
  /** @returns {Promise<Sample>} */
  telemetry: () => as(request("GET", "/telemetry")),
  /** @returns {Promise<Status>} */
  arm: () => as(request("POST", "/arm")),
  /** @returns {Promise<Status>} */
  disarm: () => as(request("POST", "/disarm")),
  /** @type {(modes: ModesIn) => Promise<Modes>} */
  setModes: (modes) => as(request("PUT", "/modes", modes)),
  /** @returns {Promise<GainSet>} */
  gains: () => as(request("GET", "/gains")),
  /** @type {(axis: string, g: GainsIn) => Promise<GainSet>} */
  setGains: (axis, g) => as(request("PUT", `/gains/${axis}`, g)),
  /** @type {(name: string) => Promise<GainSet>} */
  applyPreset: (name) => as(request("POST", "/gains/preset", { name })),
  /** @type {(sp: SetpointIn) => Promise<Setpoint>} */
  setSetpoint: (sp) => as(request("PUT", "/setpoint", sp)),
  /** @returns {Promise<TrajectoryState>} */
  trajectory: () => as(request("GET", "/trajectory")),
  /** @type {(tr: TrajectoryIn) => Promise<TrajectoryState>} */
  sendTrajectory: (tr) => as(request("POST", "/trajectory", tr)),
  /** @returns {Promise<TrajectoryState>} */
  cancelTrajectory: () => as(request("DELETE", "/trajectory")),
  /** @returns {Promise<Disturbance>} */
  disturbance: () => as(request("GET", "/sim/disturbance")),
  /** @type {(d: DisturbanceIn) => Promise<Disturbance>} */
  setDisturbance: (d) => as(request("POST", "/sim/disturbance", d)),
  /** @returns {Promise<ControlState>} */
  control: () => as(request("GET", "/control")),
  /** @type {(name: string) => Promise<ControlState>} */
  takeControl: (name) => as(request("POST", "/control/take", { name })),
  /** @returns {Promise<ControlState>} */
  releaseControl: () => as(request("POST", "/control/release")),
};

/**
 * Try a token without adopting it (the login overlay): resolves {ok: true} or
 * {ok: false, status, message}; 0 = the station did not answer.
 * @param {string} token
 * @returns {Promise<{ok: true, status: number} | {ok: false, status: number, message: string}>}
 */
export async function probeToken(token) {
  let res;
  try {
    res = await fetch(`${BASE}/status`, { headers: { Authorization: `Bearer ${token}` }, cache: "no-store" });
  } catch (e) {
    return { ok: false, status: 0, message: `station unreachable (${/** @type {Error} */ (e).message})` };
  }
  if (res.ok) return { ok: true, status: res.status };
  let detail = null;
  try { detail = (await res.json())?.detail ?? null; } catch { /* not JSON */ }
  return { ok: false, status: res.status, message: describe(res.status, detail) };
}
