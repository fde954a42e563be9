// The embedded 3D view: a separate viser server on the station host at status.viser_port.
// The iframe is only pointed at it once the server answers (probed every few seconds), so a
// missing 3D server shows a clear placeholder instead of the browser's error page.

import { $ } from "./dom.js";

const PROBE_MIN_MS = 3000;
const PROBE_MAX_MS = 60000;
// Below about this width viser switches to its phone layout, whose control sheet covers the
// scene; the frame is laid out at least this wide and scaled down to fit instead.
const MIN_LAYOUT_PX = 800;

/** The scale and the frame's layout size that fill a box of w x h at >= MIN_LAYOUT_PX wide. */
export function frameFit(w, h, min = MIN_LAYOUT_PX) {
  const scale = w > 0 && w < min ? w / min : 1;
  return { scale, width: w / scale, height: h / scale };
}

export class Viewer {
  constructor() {
    this.frame = $("viewer-frame");
    this.placeholder = $("viewer-placeholder");
    new ResizeObserver(() => this._fit()).observe(this.frame.parentElement);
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

  _fit() {
    const box = this.frame.parentElement.getBoundingClientRect();
    const { scale, width, height } = frameFit(box.width, box.height);
    Object.assign(this.frame.style, {
      width: `${width}px`, height: `${height}px`,
      transform: scale === 1 ? "" : `scale(${scale})`, transformOrigin: "0 0",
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
