// @ts-check
// Who this dashboard is to the station: the token, the pilot label, the websocket's client id,
// the role (pilot | observer) and the control lease. The one place that knows about tokens:
// api.js, socket.js, viewer.js and the access UI (access.js) all ask this module.
//
// The station prints login URLs `http://HOST:PORT/?token=TOKEN`. On load the token is moved from
// the address bar into sessionStorage (`gcs-token`, this tab only) and the URL is rewritten
// without it (history.replaceState), so it is neither shoulder-surfed nor bookmarked. The pilot
// label (`name` of the websocket URL, shown to other pilots as the control holder) is kept in
// localStorage (`gcs-name`).
//
// The top half of the file is pure (unit-tested in tests/auth.test.js); `AuthState` holds the
// live state and tells listeners when it changes; `auth` is the page's instance.

/** @typedef {import("../types/wire").Holder} Holder */
/** @typedef {import("../types/wire").ControlState} ControlState */
/** @typedef {import("../types/wire").Role} Role */
/** @typedef {import("../types/wire").HelloMessage} HelloMessage */
/** @typedef {import("../types/wire").Problem} Problem */
/** The storage calls this module makes (sessionStorage, localStorage, or a Map in memory). */
/** @typedef {Pick<Storage, "getItem" | "setItem" | "removeItem">} KeyStore */
/**
 * An event of AuthState (see the class).
 * @typedef {{type: "change"} | {type: "token"} | {type: "name"}
 *   | {type: "login", reason: string, kind: string | null}
 *   | {type: "conflict", detail: unknown}
 *   | {type: "control", transition: Transition, control: ControlState, prev: ControlState, source: string}} AuthEvent
 */
/** @typedef {"lost" | "released" | "gained" | null} Transition */
/** Why commands are disabled: the kind of block and the controls' tooltip. */
/** @typedef {{kind: "observer" | "control", reason: string}} Block */

export const TOKEN_KEY = "gcs-token";
export const NAME_KEY = "gcs-name";
/** No name chosen: the station names the dashboard by its role, a short id and its address
 * (`pilot-3f2a@192.168.1.20`, gcs/server/api/ws.py), and its hello tells this page. */
export const DEFAULT_NAME = "";
export const NAME_MAX = 32;
export const WS_PATH = "/api/v1/ws";

// ---- pure helpers -------------------------------------------------------------------------------

/**
 * Split the token out of a page URL: {token (or null), url without it (other params and hash kept)}.
 * @param {string} href
 * @returns {{token: string | null, url: string}}
 */
export function takeTokenFromUrl(href) {
  const u = new URL(href);
  const token = u.searchParams.get("token");
  if (token === null) return { token: null, url: href };
  u.searchParams.delete("token");
  return { token: token.trim() || null, url: u.toString() };
}

/**
 * What the user pasted in the login overlay: a bare token, or a whole login URL with ?token=.
 * @param {unknown} text
 * @returns {string | null}
 */
export function tokenFromInput(text) {
  const s = String(text ?? "").trim();
  if (!s) return null;
  if (/^https?:\/\//i.test(s) || s.startsWith("/") || s.startsWith("?")) {
    try {
      const t = new URL(s, "http://station.invalid/").searchParams.get("token");
      if (t && t.trim()) return t.trim();
    } catch { /* not a URL: the text itself */ }
  }
  return s;
}

/**
 * A pilot label fit to show others: printable, single-spaced, at most NAME_MAX characters.
 * @param {unknown} name
 */
export function cleanName(name) {
  const s = String(name ?? "")
    .replace(/\s+/g, " ")
    .replace(/[\u0000-\u001f\u007f-\u009f]/g, "")
    .trim();
  // NAME_MAX characters (code points, as the station counts them), never half an emoji
  return Array.from(s).slice(0, NAME_MAX).join("").trim() || DEFAULT_NAME;
}

/**
 * Headers for a REST call: the bearer token, the websocket's client secret once known (its
 * REST identity; the public client id would be refused), and the
 * pilot name (X-GCS-Name: the holder's label when a command takes a free lease) when it can be
 * sent as a header at all (printable ASCII; the websocket URL carries any name).
 * @param {string | null} token
 * @param {string | null} clientSecret
 * @param {string | null} [name]
 * @returns {Record<string, string>}
 */
export function authHeaders(token, clientSecret, name) {
  /** @type {Record<string, string>} */
  const h = {};
  if (token) h.Authorization = `Bearer ${token}`;
  if (clientSecret) h["X-GCS-Client"] = clientSecret;
  if (name && /^[\x20-\x7e]+$/.test(name)) h["X-GCS-Name"] = name;
  return h;
}

/**
 * The websocket URL for a page location ({protocol, host}); a browser cannot send headers there.
 * @param {{protocol: string, host: string}} loc
 * @param {string | null} token
 * @param {string | null} name
 * @param {string} [path]
 */
export function wsUrlFor(loc, token, name, path = WS_PATH) {
  const proto = loc.protocol === "https:" ? "wss:" : "ws:";
  const q = new URLSearchParams();
  if (token) q.set("token", token);
  const n = cleanName(name);
  if (n) q.set("name", n); // none: the station's default
  return `${proto}//${loc.host}${path}?${q.toString()}`;
}

/**
 * A link that cannot send headers (downloads) with `token` appended to its query.
 * @template {string | null | undefined} U
 * @param {U} url
 * @param {string | null} token
 * @returns {U | string}
 */
export function withToken(url, token) {
  if (!token || url === null || url === undefined) return url;
  const [base, hash] = String(url).split("#", 2);
  const sep = base.includes("?") ? "&" : "?";
  return `${base}${sep}token=${encodeURIComponent(token)}${hash === undefined ? "" : `#${hash}`}`;
}

/**
 * Wall time (seconds since the epoch, as the station sends `since`) as local HH:MM:SS.
 * @param {unknown} since
 */
export function clockTime(since) {
  const t = Number(since);
  if (!Number.isFinite(t)) return "";
  const d = new Date(t * 1000);
  return [d.getHours(), d.getMinutes(), d.getSeconds()].map((v) => String(v).padStart(2, "0")).join(":");
}

/**
 * A holder as a short phrase: "alice (websocket) since 12:03:04".
 * @param {Partial<Holder> | null | undefined} holder
 */
export function describeHolder(holder) {
  if (!holder) return "nobody";
  const since = clockTime(holder.since);
  return `${holder.name || holder.client_id || "?"}${holder.via ? ` (${holder.via})` : ""}${since ? ` since ${since}` : ""}`;
}

/**
 * Normalise a control answer ({holder, you_hold}) or status.control ({holder}) for a client id.
 * @param {{holder?: Partial<Holder> | null, you_hold?: unknown} | null | undefined} ctrl
 * @param {string | null} clientId
 * @returns {ControlState}
 */
export function normalizeControl(ctrl, clientId) {
  const h = ctrl && typeof ctrl === "object" ? ctrl.holder : null;
  const holder = h && typeof h === "object"
    ? { client_id: h.client_id ?? null, name: h.name ?? null, via: h.via ?? null, since: h.since ?? null }
    : null;
  let youHold;
  if (ctrl && typeof ctrl.you_hold === "boolean") youHold = ctrl.you_hold;
  else youHold = !!(holder && clientId && holder.client_id === clientId);
  return { holder, you_hold: holder !== null && youHold };
}

/**
 * Why this dashboard may not command right now, or null when it may.
 * {kind: "observer" | "control", reason} — the reason is the controls' tooltip.
 * An unknown role (before the websocket's hello) does not block: the station decides.
 * Nobody holding the lease does not block either: a pilot's first command takes it.
 * @param {{role: Role | string | null, control: ControlState | null | undefined}} state
 * @returns {Block | null}
 */
export function commandBlock({ role, control }) {
  if (role === "observer") {
    return { kind: "observer", reason: "Observer: view only — this token sees everything and commands nothing" };
  }
  const holder = control?.holder ?? null;
  if (role === "pilot" && holder && !control?.you_hold) {
    return { kind: "control", reason: `Disabled: another pilot holds control (${describeHolder(holder)}) — use Take control` };
  }
  return null;
}

/**
 * How the lease moved for this dashboard between two control states:
 * "lost" (we held it, someone else has it now), "released" (we held it, nobody has it),
 * "gained" (we hold it now, did not before) or null.
 * @param {ControlState | null | undefined} prev
 * @param {ControlState | null | undefined} next
 * @returns {Transition}
 */
export function controlTransition(prev, next) {
  const had = !!prev?.you_hold;
  const has = !!next?.you_hold;
  if (had && !has) return next?.holder ? "lost" : "released";
  if (!had && has) return "gained";
  return null;
}

/**
 * The `msg` of a websocket error frame about a given field ("control", "rate", ...), or null.
 * @param {{type?: string, detail?: unknown} | null | undefined} msg
 * @param {string} field
 */
export function errorFor(msg, field) {
  if (msg?.type !== "error" || !Array.isArray(msg.detail)) return null;
  const d = /** @type {(Problem | null)[]} */ (msg.detail).find((x) => x && x.field === field);
  return d ? String(d.msg ?? `${field} error`) : null;
}

/**
 * A 429 from the login throttle (too many wrong tokens from this address).
 * @param {number} status
 * @param {unknown} detail
 * @returns {detail is string}
 */
export function isLoginLockout(status, detail) {
  return status === 429 && typeof detail === "string" && /token/i.test(detail);
}

/**
 * A REST refusal because another pilot holds the control lease (409 with the lease message).
 * @param {number} status
 * @param {unknown} detail
 */
export function isLeaseConflict(status, detail) {
  return status === 409 && typeof detail === "string" && /control is held by/i.test(detail);
}

// ---- live state ---------------------------------------------------------------------------------

/** @returns {KeyStore} */
function memoryStorage() {
  /** @type {Map<string, string>} */
  const m = new Map();
  return { getItem: (k) => (m.has(k) ? /** @type {string} */ (m.get(k)) : null), setItem: (k, v) => m.set(k, String(v)), removeItem: (k) => m.delete(k) };
}

/**
 * @param {() => Storage} get
 * @returns {KeyStore}
 */
function safeStorage(get) {
  try {
    const s = get();
    if (s) return s;
  } catch { /* storage blocked (privacy mode, sandbox) */ }
  return memoryStorage();
}

/**
 * The dashboard's identity and access state. Events to `on(fn)`: fn({type, ...}) with type
 *   "change"  anything below changed (token, name, clientId, role, control)
 *   "control" the lease moved: {transition: "lost"|"released"|"gained"|null, control, prev, source}
 *   "login"   a token is needed: {reason} (no token, a 401, or a 429 lockout message)
 *   "token"   a new token was set (reconnect and reload)
 *   "name"    the pilot label changed (reconnect so others see it)
 *   "conflict" a command was refused because another pilot holds control: {detail}
 */
export class AuthState {
  /** @param {{session?: KeyStore, local?: KeyStore}} [stores] */
  constructor({ session, local } = {}) {
    this.session = session ?? memoryStorage();
    this.local = local ?? memoryStorage();
    /** @type {string | null} */
    this.token = this.session.getItem(TOKEN_KEY) || null;
    this.name = cleanName(this.local.getItem(NAME_KEY));
    /** @type {string | null} */
    this.clientId = null; // public: who this dashboard is, shown to others
    /** @type {string | null} */
    this.clientSecret = null; // this websocket's REST identity (X-GCS-Client), told to it alone
    /** @type {Role | null} */
    this.role = null; // "pilot" | "observer" | null (not told yet)
    /** @type {ControlState} */
    this.control = { holder: null, you_hold: false };
    this.controlKnown = false;
    /** @type {string | null} */
    this.loginReason = this.token ? null : "no token";
    /** @type {string | null} */
    this.loginKind = this.token ? null : "none"; // "none" | "refused" | "lockout" while a token is needed
    /** @type {((ev: AuthEvent) => void)[]} */
    this._listeners = [];
  }

  /**
   * @param {(ev: AuthEvent) => void} fn
   * @returns {() => void} to stop listening
   */
  on(fn) {
    this._listeners.push(fn);
    return () => { this._listeners = this._listeners.filter((f) => f !== fn); };
  }

  /** @param {AuthEvent} ev */
  _emit(ev) {
    for (const fn of this._listeners) {
      try { fn(ev); } catch (e) { console.error("auth listener", e); }
    }
  }

  get loginNeeded() {
    return this.loginReason !== null;
  }

  /**
   * Take a token found in the page URL (returns the cleaned URL to put in the address bar).
   * @param {string} href
   */
  adoptFromUrl(href) {
    const { token, url } = takeTokenFromUrl(href);
    if (token) this.setToken(token, { quiet: true });
    return url;
  }

  /**
   * @param {unknown} token
   * @param {{quiet?: boolean}} [opts]
   */
  setToken(token, { quiet = false } = {}) {
    const t = String(token ?? "").trim();
    if (!t) return;
    const changed = t !== this.token;
    this.token = t;
    this.session.setItem(TOKEN_KEY, t);
    this.loginReason = null;
    this.loginKind = null;
    if (changed) {
      this.role = null;
      this.clientId = null;
      this.clientSecret = null;
      this.controlKnown = false;
      this.control = { holder: null, you_hold: false };
    }
    if (!quiet) this._emit({ type: "token" });
    this._emit({ type: "change" });
  }

  /** Forget the token (sign out); the login overlay follows. */
  clearToken(reason = "signed out") {
    this.token = null;
    this.session.removeItem(TOKEN_KEY);
    this.role = null;
    this.clientId = null;
    this.clientSecret = null;
    this.controlKnown = false;
    this.control = { holder: null, you_hold: false };
    this.requireLogin(reason);
  }

  /**
   * @param {unknown} name
   * @param {{quiet?: boolean}} [opts]
   */
  setName(name, { quiet = false } = {}) {
    const n = cleanName(name);
    if (n === this.name) return; // the station's default, left as it was, is not kept as a choice
    this.local.setItem(NAME_KEY, n);
    this.name = n;
    if (!quiet) this._emit({ type: "name" });
    this._emit({ type: "change" });
  }

  /**
   * The station refused the token (401, kind "refused"), is locking this address out after too
   * many wrong tokens (429, kind "lockout"), or there is none.
   * @param {unknown} reason
   * @param {string} [kind]
   */
  requireLogin(reason, kind = "refused") {
    this.loginReason = String(reason || "the station asks for a token");
    this.loginKind = this.token ? kind : "none";
    this._emit({ type: "login", reason: this.loginReason, kind: this.loginKind });
    this._emit({ type: "change" });
  }

  headers() {
    return authHeaders(this.token, this.clientSecret, this.name);
  }

  /**
   * fetch() with the token and client id. While a token is needed nothing is sent (a wrong
   * token polled every few seconds would lock this address out): it throws instead. A 401, or
   * a 429 from the login throttle, asks for a token.
   * @param {string} url
   * @param {RequestInit} [init]
   * @returns {Promise<Response>}
   */
  async fetch(url, init = {}) {
    if (this.loginNeeded) {
      const e = /** @type {Error & {status?: number}} */ (new Error(`not signed in: ${this.loginReason}`));
      e.status = 401;
      throw e;
    }
    const res = await fetch(url, { ...init, headers: { ...this.headers(), ...(init.headers || {}) } });
    if (res.status === 401 || res.status === 429) {
      /** @type {unknown} */
      let detail = null;
      try { detail = (await res.clone().json())?.detail ?? null; } catch { /* not JSON */ }
      if (res.status === 401) this.requireLogin(typeof detail === "string" ? detail : "the station refused the token");
      else if (isLoginLockout(429, detail)) this.requireLogin(detail, "lockout");
    }
    return res;
  }

  /** @param {{protocol: string, host: string}} loc */
  wsUrl(loc) {
    // the chosen name only: with none, each connection gets the station's default for its role
    return wsUrlFor(loc, this.token, cleanName(this.local.getItem(NAME_KEY)));
  }

  /**
   * Same link with ?token= (the 3D view's frame, which cannot send headers; a dive's download
   * uses a one-use ticket instead, so the token stays out of its URL: dives.js).
   * @param {string} url
   * @returns {string}
   */
  link(url) {
    return withToken(url, this.token);
  }

  /**
   * Resolves true once the websocket's hello has given this page its client id, or false after
   * `timeoutMs` (a page without a websocket still commands, as a script would).
   * @param {number} [timeoutMs]
   * @returns {Promise<boolean>}
   */
  whenIdentified(timeoutMs = 3000) {
    if (this.clientId || !this.token) return Promise.resolve(!!this.clientId);
    return new Promise((resolve) => {
      const timer = setTimeout(() => { off(); resolve(false); }, timeoutMs);
      const off = this.on(() => {
        if (!this.clientId) return;
        clearTimeout(timer);
        off();
        resolve(true);
      });
    });
  }

  /**
   * The websocket's first message.
   * @param {Partial<HelloMessage> | null | undefined} msg
   */
  onHello(msg) {
    this.clientId = typeof msg?.client_id === "string" ? msg.client_id : null;
    this.clientSecret = typeof msg?.client_secret === "string" ? msg.client_secret : null;
    if (msg?.role === "pilot" || msg?.role === "observer") this.role = msg.role;
    if (!cleanName(this.local.getItem(NAME_KEY)) && typeof msg?.name === "string") this.name = msg.name;
    this.loginReason = null;
    this.loginKind = null;
    this._setControl(msg?.control ?? { holder: null, you_hold: false }, "hello");
  }

  /**
   * A `control` message, a GET/POST /control answer, or status.control (holder only).
   * @param {{type?: string, holder?: Holder | null, you_hold?: boolean} | null | undefined} ctrl
   * @param {string} [source]
   */
  onControl(ctrl, source = "control") {
    if (!ctrl || typeof ctrl !== "object") return;
    this._setControl(ctrl, source);
  }

  /**
   * @param {{holder?: Holder | null, you_hold?: boolean}} ctrl
   * @param {string} source
   */
  _setControl(ctrl, source) {
    const prev = this.control;
    // status.control is the same for every client (its you_hold means nothing): derive ours
    const next = normalizeControl(source === "status" ? { holder: ctrl.holder } : ctrl, this.clientId);
    const same = prev.you_hold === next.you_hold
      && (prev.holder?.client_id ?? null) === (next.holder?.client_id ?? null)
      && (prev.holder?.name ?? null) === (next.holder?.name ?? null);
    this.control = next;
    const wasKnown = this.controlKnown;
    this.controlKnown = true;
    if (same && wasKnown) return;
    // Without a client id (websocket down) "you hold" cannot be told: no lost/gained news then.
    const transition = source === "status" && !this.clientId ? null : controlTransition(prev, next);
    this._emit({ type: "control", transition, control: next, prev, source });
    this._emit({ type: "change" });
  }

  /** The websocket closed: the client id (and with it the lease) is gone until the next hello. */
  onDisconnect(keep = false) {
    // a dropped websocket the station keeps for a while (resumable): REST calls made meanwhile
    // still act as this dashboard, holding its lease
    if (keep || this.clientId === null) return;
    this.clientId = null;
    this.clientSecret = null;
    this._emit({ type: "change" });
  }

  /**
   * A command was refused with the lease message: the access UI re-reads GET /control.
   * @param {unknown} detail
   */
  noteConflict(detail) {
    this._emit({ type: "conflict", detail });
  }

  /** Why commands are disabled ({kind, reason}), or null. */
  block() {
    return commandBlock({ role: this.role, control: this.control });
  }

  canCommand() {
    return this.block() === null;
  }
}

function createPageAuth() {
  if (typeof window === "undefined" || typeof location === "undefined") return new AuthState();
  const a = new AuthState({
    session: safeStorage(() => window.sessionStorage),
    local: safeStorage(() => window.localStorage),
  });
  const clean = a.adoptFromUrl(location.href);
  if (clean !== location.href) {
    try { history.replaceState(history.state, "", clean); } catch { /* keep going */ }
  }
  return a;
}

/** The page's auth state (created on first import: takes ?token= from the address bar). */
export const auth = createPageAuth();
