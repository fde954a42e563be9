// REST client for the station's /api/v1 endpoints. Every call carries the token and the
// websocket's client id (auth.js); a 401 asks for a token (login overlay), a 409 about the
// control lease makes the access UI re-read who holds control.

import { auth, isLeaseConflict } from "./auth.js";

const BASE = "/api/v1";

/** Error carrying the HTTP status and the server's parsed `detail`. */
export class ApiError extends Error {
  constructor(status, detail, message) {
    super(message);
    this.status = status;
    this.detail = detail;
  }

  /** 422 details as {field: msg} (messages for the same field are joined). */
  fieldErrors() {
    const out = {};
    if (Array.isArray(this.detail)) {
      for (const d of this.detail) {
        const field = d.field ?? (Array.isArray(d.loc) ? d.loc[d.loc.length - 1] : "") ?? "";
        const msg = d.msg ?? JSON.stringify(d);
        out[field] = out[field] ? `${out[field]}; ${msg}` : msg;
      }
    }
    return out;
  }
}

function describe(status, detail) {
  if (typeof detail === "string") return detail;
  if (Array.isArray(detail)) return detail.map((d) => d.msg ?? JSON.stringify(d)).join("; ");
  if (detail && typeof detail === "object") return JSON.stringify(detail);
  return `HTTP ${status}`;
}

/**
 * One REST call: JSON in and out, the token and client id attached, errors as ApiError.
 * With `contentType`, `body` is text sent as it is (a mission file's YAML, for instance).
 */
export async function request(method, path, body, contentType) {
  const init = { method, headers: {} };
  if (body !== undefined) {
    init.headers["Content-Type"] = contentType ?? "application/json";
    init.body = contentType ? body : JSON.stringify(body);
  }
  // A command from a page that is still connecting waits (briefly) for its websocket's hello,
  // so that it goes out as this dashboard's, not as an anonymous script's.
  if (method !== "GET") await auth.whenIdentified();
  let res;
  try {
    res = await auth.fetch(BASE + path, init);
  } catch (e) {
    if (e.status === 401) throw new ApiError(401, e.message, e.message);
    throw new ApiError(0, null, `station unreachable (${e.message})`);
  }
  const text = await res.text();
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

export const api = {
  schema: () => request("GET", "/schema"),
  status: () => request("GET", "/status"),
  telemetry: () => request("GET", "/telemetry"),
  arm: () => request("POST", "/arm"),
  disarm: () => request("POST", "/disarm"),
  setModes: (modes) => request("PUT", "/modes", modes),
  gains: () => request("GET", "/gains"),
  setGains: (axis, g) => request("PUT", `/gains/${axis}`, g),
  applyPreset: (name) => request("POST", "/gains/preset", { name }),
  setSetpoint: (sp) => request("PUT", "/setpoint", sp),
  trajectory: () => request("GET", "/trajectory"),
  sendTrajectory: (tr) => request("POST", "/trajectory", tr),
  cancelTrajectory: () => request("DELETE", "/trajectory"),
  disturbance: () => request("GET", "/sim/disturbance"),
  setDisturbance: (d) => request("POST", "/sim/disturbance", d),
  control: () => request("GET", "/control"),
  takeControl: (name) => request("POST", "/control/take", { name }),
  releaseControl: () => request("POST", "/control/release"),
};

/**
 * Try a token without adopting it (the login overlay): resolves {ok: true} or
 * {ok: false, status, message}; 0 = the station did not answer.
 */
export async function probeToken(token) {
  let res;
  try {
    res = await fetch(`${BASE}/status`, { headers: { Authorization: `Bearer ${token}` }, cache: "no-store" });
  } catch (e) {
    return { ok: false, status: 0, message: `station unreachable (${e.message})` };
  }
  if (res.ok) return { ok: true, status: res.status };
  let detail = null;
  try { detail = (await res.json())?.detail ?? null; } catch { /* not JSON */ }
  return { ok: false, status: res.status, message: describe(res.status, detail) };
}
