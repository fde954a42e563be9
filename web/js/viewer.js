// The embedded 3D view: a separate viser server on the station host at status.viser_port.
// The iframe is only pointed at it once the server answers (probed every few seconds), so a
// missing 3D server shows a clear placeholder instead of the browser's error page.

import { $ } from "./dom.js";

const PROBE_MIN_MS = 3000;
const PROBE_MAX_MS = 60000;

export class Viewer {
  constructor() {
    this.frame = $("viewer-frame");
    this.placeholder = $("viewer-placeholder");
    this.port = null;
    this.url = null;
    this.loaded = false;
    this._timer = 0;
    $("viewer-reload").addEventListener("click", () => {
      if (!this.url) return;
      this.loaded = false;
      this.delay = PROBE_MIN_MS;
      this._probe();
    });
  }

  setPort(port) {
    if (port === this.port) return;
    if (!Number.isInteger(port) || port <= 0) {
      this.port = port;
      this.url = null;
      clearTimeout(this._timer);
      this.frame.hidden = true;
      this.placeholder.hidden = false;
      this.placeholder.textContent = "The station reports no 3D view.";
      return;
    }
    this.port = port;
    const h = location.hostname || "localhost";
    const host = h.includes(":") && !h.startsWith("[") ? `[${h}]` : h;
    this.url = `http://${host}:${port}/`;
    $("viewer-open").href = this.url;
    $("viewer-url").textContent = `:${port}`;
    this.loaded = false;
    this.delay = PROBE_MIN_MS;
    this._probe();
  }

  async _probe() {
    clearTimeout(this._timer);
    const url = this.url;
    try {
      // An opaque (no-cors) answer is enough to know the server is up.
      await fetch(url, { mode: "no-cors", cache: "no-store" });
      if (url !== this.url) return;
      this.frame.hidden = false;
      this.placeholder.hidden = true;
      if (!this.loaded) {
        this.frame.src = url;
        this.loaded = true;
      }
    } catch {
      if (url !== this.url) return;
      this.loaded = false;
      this.frame.hidden = true;
      this.frame.removeAttribute("src");
      this.placeholder.hidden = false;
      this.placeholder.textContent = `3D view not reachable at ${url} — retrying in ${Math.round(this.delay / 1000)} s`;
      this._timer = setTimeout(() => this._probe(), this.delay);
      this.delay = Math.min(PROBE_MAX_MS, this.delay * 2);
    }
  }
}
