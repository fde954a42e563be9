// @ts-check
// The embedded 3D view: viser's page, served by the station itself at /view3d/ and its
// websocket relayed there to viser (which listens on the station's loopback address only), behind
// the same token as the rest of the dashboard. An iframe cannot send headers, so its address
// carries the token, as download links do (auth.link). status.viser_port only says whether the
// station has a 3D view (null: --no-view).
// The iframe is only pointed at it once the page answers (probed every few seconds), so a
// missing 3D view shows a clear placeholder instead of the browser's error page.

import { auth } from "./auth.js";
import { $ } from "./dom.js";

export const VIEW_PATH = "/view3d/";
const PROBE_MIN_MS = 3000;
const PROBE_MAX_MS = 60000;
// Below about this width viser switches to its phone layout, whose control sheet covers the
// scene; the frame is laid out at least this wide and scaled down to fit instead.
const MIN_LAYOUT_PX = 800;

/** The scale and the frame's layout size that fill a box of w x h at >= MIN_LAYOUT_PX wide. */
/**
 * @param {number} w
 * @param {number} h
 * @param {number} [min]
 */
export function frameFit(w, h, min = MIN_LAYOUT_PX) {
  const scale = w > 0 && w < min ? w / min : 1;
  return { scale, width: w / scale, height: h / scale };
}

export class Viewer {
  constructor() {
    this.frame = /** @type {HTMLIFrameElement} */ ($("viewer-frame"));
    this.placeholder = $("viewer-placeholder");
    // the frame sits in its box in index.html
    const box = /** @type {HTMLElement} */ (this.frame.parentElement);
    new ResizeObserver(() => this._fit()).observe(box);
    /** @type {number | null} */
    this.port = null;
    /** @type {string | null} */
    this.url = null;
    this.loaded = false;
    this.delay = PROBE_MIN_MS;
    /** @type {ReturnType<typeof setTimeout> | 0} */
    this._timer = 0;
    // a new token (signed in again, or as someone else) is the frame's new address
    auth.on((ev) => { if (ev.type === "token" && this.url) this._point(); });
    $("viewer-reload").addEventListener("click", () => {
      if (!this.url) return;
      this.loaded = false;
      this.delay = PROBE_MIN_MS;
      this._probe();
    });
  }

  _fit() {
    const box = /** @type {HTMLElement} */ (this.frame.parentElement).getBoundingClientRect();
    const { scale, width, height } = frameFit(box.width, box.height);
    Object.assign(this.frame.style, {
      width: `${width}px`, height: `${height}px`,
      transform: scale === 1 ? "" : `scale(${scale})`, transformOrigin: "0 0",
    });
  }

  /** @param {number | null} port */
  setPort(port) {
    if (port === this.port) return;
    if (port === null || !Number.isInteger(port) || port <= 0) {
      this.port = port;
      this.url = null;
      clearTimeout(this._timer);
      this.frame.hidden = true;
      this.placeholder.hidden = false;
      this.placeholder.textContent = "The station reports no 3D view.";
      return;
    }
    this.port = port;
    this._point();
  }

  _point() {
    this.url = auth.link(VIEW_PATH);
    /** @type {HTMLAnchorElement} */ ($("viewer-open")).href = this.url;
    $("viewer-url").textContent = VIEW_PATH;
    this.loaded = false;
    this.delay = PROBE_MIN_MS;
    this._probe();
  }

  async _probe() {
    clearTimeout(this._timer);
    const url = /** @type {string} */ (this.url); // set before every probe
    /** @type {string | null} */
    let why = null;
    try {
      // same origin: the answer says whether the view is up and takes this token
      const res = await fetch(url, { cache: "no-store" });
      if (res.status === 401 || res.status === 429) why = "the station refused the token";
      else if (res.status === 404) why = "the station has no 3D view";
      else if (!res.ok) why = `HTTP ${res.status}`;
    } catch {
      why = "not reachable";
    }
    if (url !== this.url) return;
    if (why === null) {
      this.frame.hidden = false;
      this.placeholder.hidden = true;
      if (!this.loaded) {
        this.frame.src = url;
        this.loaded = true;
      }
    } else {
      this.loaded = false;
      this.frame.hidden = true;
      this.frame.removeAttribute("src");
      this.placeholder.hidden = false;
      this.placeholder.textContent = `3D view at ${VIEW_PATH}: ${why} — retrying in ${Math.round(this.delay / 1000)} s`;
      this._timer = setTimeout(() => this._probe(), this.delay);
      this.delay = Math.min(PROBE_MAX_MS, this.delay * 2);
    }
  }
}
