// The station websocket: telemetry and status in, rate requests and pilot input out.
// Reconnects by itself with exponential backoff (0.5 s doubling to 10 s, with jitter).

const MIN_DELAY_MS = 500;
const MAX_DELAY_MS = 10000;

export class StationSocket {
  constructor(path = "/api/v1/ws") {
    const proto = location.protocol === "https:" ? "wss:" : "ws:";
    this.url = `${proto}//${location.host}${path}`;
    this.ws = null;
    this.state = "connecting"; // connecting | open | closed
    this.attempt = 0;
    this.retryAt = 0;
    this.rateHz = null;
    this.handlers = { telemetry: [], status: [], state: [], message: [] };
    this._timer = null;
  }

  on(kind, fn) {
    this.handlers[kind].push(fn);
    return this;
  }

  _emit(kind, arg) {
    for (const fn of this.handlers[kind]) {
      try { fn(arg); } catch (e) { console.error(`socket ${kind} handler`, e); }
    }
  }

  _setState(state) {
    this.state = state;
    this._emit("state", { state, attempt: this.attempt, retryAt: this.retryAt });
  }

  connect() {
    clearTimeout(this._timer);
    this._setState("connecting");
    let ws;
    try {
      ws = new WebSocket(this.url);
    } catch (e) {
      console.warn("websocket", e);
      this._scheduleReconnect();
      return;
    }
    this.ws = ws;
    ws.onopen = () => {
      this.attempt = 0;
      this._setState("open");
      if (this.rateHz !== null) this.send({ type: "rate", hz: this.rateHz });
    };
    ws.onmessage = (ev) => {
      let msg;
      try { msg = JSON.parse(ev.data); } catch { return; }
      if (msg.type === "telemetry") this._emit("telemetry", msg.data);
      else if (msg.type === "status") this._emit("status", msg.data);
      else this._emit("message", msg);
    };
    ws.onclose = () => {
      if (this.ws !== ws) return;
      this.ws = null;
      this._scheduleReconnect();
    };
    ws.onerror = () => { /* onclose follows */ };
  }

  _scheduleReconnect() {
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

  get isOpen() {
    return this.ws !== null && this.ws.readyState === WebSocket.OPEN;
  }

  /** Send a JSON message; returns false when the socket is not open. */
  send(obj) {
    if (!this.isOpen) return false;
    try {
      this.ws.send(JSON.stringify(obj));
      return true;
    } catch {
      return false;
    }
  }

  /** Ask the server for telemetry at most `hz` samples per second (remembered across reconnects). */
  setRate(hz) {
    this.rateHz = hz;
    this.send({ type: "rate", hz });
  }
}
