// @ts-check
// The station websocket: telemetry, status, hello and control in; rate requests and pilot input
// out. Reconnects by itself with exponential backoff (0.5 s doubling to 10 s, with jitter).
//
// Access (auth.js): the URL carries the token and the pilot label (a browser cannot send
// headers on a websocket). The first message is the station's hello (client id, role, who holds
// control); `control` messages follow whenever the lease moves. A refused handshake cannot be
// told from a station that is down (the browser hides the HTTP status), so after a connect
// that never opened, GET /api/v1/status with the token says which it was: 401 → ask for a token
// and stop reconnecting, anything else → retry as usual.
//
// A websocket that drops (not closed by this page) is resumed: the reconnect presents the client
// secret of the hello it had (?resume=), and the station, which kept that dashboard's id, secret
// and control lease for a few seconds, gives them back, so a short drop costs the pilot nothing.
// Meanwhile REST calls still carry that secret. Every panel re-reads its state on the new hello.
//
// The station limits incoming messages; SendBudget keeps this page under MAX_MSGS_PER_S
// (pilot input at 20 Hz plus the odd rate request), dropping input beyond it (the next one
// follows 50 ms later) and spacing rate requests.

import { auth } from "./auth.js";

/** @typedef {import("../types/wire").Sample} Sample */
/** @typedef {import("../types/wire").Status} Status */
/** @typedef {import("../types/wire").HelloMessage} HelloMessage */
/** @typedef {import("../types/wire").ServerMessage} ServerMessage */
/** @typedef {import("../types/wire").OtherMessage} OtherMessage */
/** @typedef {import("../types/wire").ClientMessage} ClientMessage */
/** @typedef {"connecting" | "open" | "closed"} SocketState */
/** @typedef {{state: SocketState, attempt: number, retryAt: number, login: boolean}} StateEvent */
/**
 * What each kind of listener is given.
 * @typedef {{telemetry: Sample, status: Status, state: StateEvent, message: OtherMessage, hello: HelloMessage}} SocketEvents
 */

const MIN_DELAY_MS = 500;
const MAX_DELAY_MS = 10000;
export const MAX_MSGS_PER_S = 24;
const RATE_SPACING_MS = 250;

/** Sliding one-second window: at most `max` messages in any `windowMs`. Pure (clock passed in). */
export class SendBudget {
  /**
   * @param {number} [max]
   * @param {number} [windowMs]
   */
  constructor(max = MAX_MSGS_PER_S, windowMs = 1000) {
    this.max = max;
    this.windowMs = windowMs;
    /** @type {number[]} */
    this.sent = []; // times of the sends in the window, oldest first
  }

  /** @param {number} now */
  _trim(now) {
    while (this.sent.length && now - this.sent[0] >= this.windowMs) this.sent.shift();
  }

  /**
   * Room for one more message now? Records it if so.
   * @param {number} now
   */
  take(now) {
    this._trim(now);
    if (this.sent.length >= this.max) return false;
    this.sent.push(now);
    return true;
  }

  /**
   * Milliseconds until take() can succeed.
   * @param {number} now
   */
  waitMs(now) {
    this._trim(now);
    return this.sent.length < this.max ? 0 : this.windowMs - (now - this.sent[0]);
  }
}

export class StationSocket {
  /** @param {string} [path] */
  constructor(path = "/api/v1/ws") {
    const proto = location.protocol === "https:" ? "wss:" : "ws:";
    this.path = path;
    /** For display only: the real URL (with the token) is built at each connect. */
    this.url = `${proto}//${location.host}${path}`;
    /** @type {WebSocket | null} */
    this.ws = null;
    /** @type {SocketState} */
    this.state = "connecting"; // connecting | open | closed
    this.attempt = 0;
    this.retryAt = 0;
    /** @type {number | null} */
    this.rateHz = null;
    this.waitingForLogin = false;
    this.budget = new SendBudget();
    /** @type {{[K in keyof SocketEvents]: ((arg: SocketEvents[K]) => void)[]}} */
    this.handlers = { telemetry: [], status: [], state: [], message: [], hello: [] };
    /** @type {ReturnType<typeof setTimeout> | undefined} */
    this._timer = undefined;
    /** @type {ReturnType<typeof setTimeout> | 0} */
    this._rateTimer = 0;
    this._lastRateAt = -Infinity;
    /** @type {string | null} the secret to resume with at the next connect (a dropped socket) */
    this.resume = null;
  }

  /**
   * @template {keyof SocketEvents} K
   * @param {K} kind
   * @param {(arg: SocketEvents[K]) => void} fn
   */
  on(kind, fn) {
    this.handlers[kind].push(fn);
    return this;
  }

  /**
   * @template {keyof SocketEvents} K
   * @param {K} kind
   * @param {SocketEvents[K]} arg
   */
  _emit(kind, arg) {
    for (const fn of this.handlers[kind]) {
      try { fn(arg); } catch (e) { console.error(`socket ${kind} handler`, e); }
    }
  }

  /** @param {SocketState} state */
  _setState(state) {
    this.state = state;
    this._emit("state", { state, attempt: this.attempt, retryAt: this.retryAt, login: this.waitingForLogin });
  }

  connect() {
    clearTimeout(this._timer);
    if (!auth.token || auth.loginNeeded) {
      this.pauseForLogin();
      return;
    }
    this.waitingForLogin = false;
    this._setState("connecting");
    let ws;
    try {
      const url = auth.wsUrl(location);
      ws = new WebSocket(this.resume ? `${url}&resume=${encodeURIComponent(this.resume)}` : url);
    } catch (e) {
      console.warn("websocket", e);
      this._scheduleReconnect();
      return;
    }
    this.ws = ws;
    let opened = false;
    ws.onopen = () => {
      opened = true;
      this.attempt = 0;
      this._lastRateAt = -Infinity;
      this._setState("open");
      if (this.rateHz !== null) this._sendRate();
    };
    ws.onmessage = (ev) => {
      if (this.ws !== ws) return;
      /** @type {ServerMessage} */
      let msg;
      try { msg = JSON.parse(ev.data); } catch { return; }
      if (msg.type === "telemetry") this._emit("telemetry", msg.data);
      else if (msg.type === "status") this._emit("status", msg.data);
      else if (msg.type === "hello") {
        this.resume = null;
        auth.onHello(msg);
        this._emit("hello", msg);
      } else if (msg.type === "control") auth.onControl(msg, "websocket");
      else this._emit("message", msg);
    };
    ws.onclose = () => {
      if (this.ws !== ws) return; // closed by this page: not resumed
      this.ws = null;
      if (opened && auth.clientSecret) this.resume = auth.clientSecret;
      auth.onDisconnect(this.resume !== null);
      if (opened) this._scheduleReconnect();
      else this._probeThenReconnect();
    };
    ws.onerror = () => { /* onclose follows */ };
  }

  /** Stop (and stop reconnecting) until a token is given: restart() resumes. */
  pauseForLogin() {
    clearTimeout(this._timer);
    this.resume = null;
    this.waitingForLogin = true;
    if (this.ws) {
      const ws = this.ws;
      this.ws = null;
      try { ws.close(); } catch { /* already closing */ }
      auth.onDisconnect();
    }
    this._setState("closed");
  }

  /** A connect that never opened: refused token, or no station? */
  async _probeThenReconnect() {
    try {
      const res = await auth.fetch("/api/v1/status", { cache: "no-store" });
      if (res.status === 401 || auth.loginNeeded) {
        this.pauseForLogin();
        return;
      }
    } catch {
      if (auth.loginNeeded) {
        this.pauseForLogin();
        return;
      }
      /* station down: retry */
    }
    this._scheduleReconnect();
  }

  _scheduleReconnect() {
    if (auth.loginNeeded) {
      this.pauseForLogin();
      return;
    }
    this.attempt += 1;
    const base = Math.min(MAX_DELAY_MS, MIN_DELAY_MS * 2 ** (this.attempt - 1));
    const delay = base * (0.8 + 0.4 * Math.random());
    this.retryAt = performance.now() + delay;
    this._setState("closed");
    this._timer = setTimeout(() => this.connect(), delay);
  }

  /** Reconnect now (e.g. after the user clicks the banner). */
  retryNow() {
    if (this.state === "open" || this.state === "connecting") return;
    this.connect();
  }

  /** Drop the connection and connect again at once (new token or pilot label). */
  restart() {
    clearTimeout(this._timer);
    this.resume = null;
    const ws = this.ws;
    this.ws = null;
    if (ws) {
      try { ws.close(); } catch { /* already closing */ }
      auth.onDisconnect();
    }
    this.attempt = 0;
    this.connect();
  }

  get isOpen() {
    return this.ws !== null && this.ws.readyState === WebSocket.OPEN;
  }

  /**
   * Send a JSON message; returns false when the socket is not open or the budget is spent.
   * @param {ClientMessage} obj
   */
  send(obj) {
    if (!this.isOpen) return false;
    if (!this.budget.take(performance.now())) return false;
    try {
      /** @type {WebSocket} */ (this.ws).send(JSON.stringify(obj));
      return true;
    } catch {
      return false;
    }
  }

  /**
   * Ask the server for telemetry at most `hz` samples per second (remembered across reconnects).
   * @param {number} hz
   */
  setRate(hz) {
    this.rateHz = hz;
    this._sendRate();
  }

  /** The latest requested rate, at most one request per RATE_SPACING_MS and within the budget. */
  _sendRate() {
    if (this._rateTimer || this.rateHz === null || !this.isOpen) return;
    const now = performance.now();
    const wait = Math.max(RATE_SPACING_MS - (now - this._lastRateAt), this.budget.waitMs(now));
    if (wait > 0) {
      this._rateTimer = setTimeout(() => { this._rateTimer = 0; this._sendRate(); }, wait);
      return;
    }
    if (this.send({ type: "rate", hz: this.rateHz })) this._lastRateAt = now;
  }
}
