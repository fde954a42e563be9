// @ts-check
// The embedded 3D view: viser's page, served by the station itself at /view3d/ and its
// websocket relayed there to viser (which listens on the station's loopback address only), behind
// the same token as the rest of the dashboard. An iframe cannot send headers, so its address
// carries the token, as download links do (auth.link). status.viser_port only says whether the
// station has a 3D view (null: --no-view).
// The iframe is only pointed at it once the page answers (probed every few seconds), so a
// missing 3D view shows a clear placeholder instead of the browser's error page.
//
// The view never starves the page. It draws only the pixels its card shows, and where the
// browser draws WebGL in software (SwiftShader, llvmpipe: no GPU, or the GPU disabled) at most
// SOFTWARE_FPS frames a second: the frame element's data-scale and data-fps, which
// web/js/view3d_frame.js applies inside viser's page (docs/dashboard.md has the figures). There it
// also starts paused and runs only after "Show 3D view", a choice the browser remembers. Wherever
// it runs, it is unloaded while its card is out of sight (another tab of the page, scrolled away,
// a hidden browser tab) and loaded again when it is back.

import { auth } from "./auth.js";
import { $ } from "./dom.js";

export const VIEW_PATH = "/view3d/";
const PROBE_MIN_MS = 3000;
const PROBE_MAX_MS = 60000;
// Below about this width viser switches to its phone layout, whose control sheet covers the
// scene; the frame is laid out at least this wide and scaled down to fit instead.
const MIN_LAYOUT_PX = 800;
/** How long the card may be out of sight before the view is unloaded (a scroll past is not). */
const UNLOAD_AFTER_MS = 2000;
const OPT_IN_KEY = "gcs.view3d.software";
// The frames a second the view may draw where the browser draws 3D in software
// (web/js/view3d_frame.js keeps to it inside the frame): measured on 2 cores, viser's page at the
// card's size took 1.75 cores drawing as fast as it could (about 19 a second) and 1.50 at 10.
export const SOFTWARE_FPS = 10;
// The frame's pixels follow its scale only from its load: a card that grows or shrinks by more
// than this (full screen and back) reloads the view at its new size.
const RELOAD_SCALE_CHANGE = 0.25;
const SOFTWARE_RENDERERS = /swiftshader|llvmpipe|softpipe|software|basic render/i;

/**
 * The WebGL renderer's name, "" where the browser hides it, null where there is no WebGL.
 * @param {HTMLCanvasElement} canvas
 */
export function webglRenderer(canvas) {
  const gl = /** @type {WebGLRenderingContext | null} */ (canvas.getContext("webgl"));
  if (!gl) return null;
  const info = gl.getExtension("WEBGL_debug_renderer_info");
  const name = info ? String(gl.getParameter(info.UNMASKED_RENDERER_WEBGL)) : "";
  gl.getExtension("WEBGL_lose_context")?.loseContext(); // one context fewer for the view itself
  return name;
}

/**
 * Does this renderer draw in software (or is there no WebGL at all)?
 * @param {string | null} renderer
 */
export function softwareRendering(renderer) {
  return renderer === null || SOFTWARE_RENDERERS.test(renderer);
}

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
    /** @type {number | null | undefined} undefined until the first status */
    this.port = undefined;
    /** @type {string | null} */
    this.url = null;
    this.loaded = false;
    this.delay = PROBE_MIN_MS;
    /** @type {ReturnType<typeof setTimeout> | 0} */
    this._timer = 0;
    this.renderer = webglRenderer(document.createElement("canvas"));
    this.software = softwareRendering(this.renderer);
    /** Shown now: not paused for software rendering and its card in sight. */
    this.optedIn = !this.software || localStorage.getItem(OPT_IN_KEY) === "on";
    this.inSight = true;
    /** @type {ReturnType<typeof setTimeout> | 0} */
    this._unloadTimer = 0;
    this.body = box;
    this.body.dataset.renderer = this.renderer ?? "none";
    if (this.software) this.frame.dataset.fps = String(SOFTWARE_FPS);
    /** The scale the frame was loaded at (its page draws at that many pixels per layout pixel). */
    this.loadedScale = 1;
    this.startButton = /** @type {HTMLButtonElement} */ ($("viewer-start"));
    this.startButton.addEventListener("click", () => this.optIn(true));
    $("viewer-pause").addEventListener("click", () => this.optIn(false));
    // the card is small beside the charts: the view on the whole screen, its frame refitted
    $("viewer-fullscreen").addEventListener("click", () => {
      if (document.fullscreenElement === box) document.exitFullscreen();
      else box.requestFullscreen().catch(() => { /* refused (no user gesture, iframe policy) */ });
    });
    new IntersectionObserver((entries) => {
      for (const e of entries) this._sight(e.isIntersecting && !document.hidden);
    }).observe(box);
    document.addEventListener("visibilitychange", () => this._sight(!document.hidden && this._boxShown()));
    // a new token (signed in again, or as someone else) is the frame's new address
    auth.on((ev) => { if (ev.type === "token" && this.url) this._point(); });
    $("viewer-reload").addEventListener("click", () => {
      if (!this.url || this.pausedBecause() !== null) return;
      this.loaded = false;
      this.delay = PROBE_MIN_MS;
      this._probe();
    });
  }

  _boxShown() {
    const r = this.body.getBoundingClientRect();
    return r.width > 0 && r.height > 0 && r.bottom > 0 && r.top < innerHeight;
  }

  /**
   * Run the view (true) or pause it (false); remembered where the browser renders in software.
   * @param {boolean} on
   */
  optIn(on) {
    this.optedIn = on;
    if (this.software) localStorage.setItem(OPT_IN_KEY, on ? "on" : "off");
    this._update();
  }

  /** @param {boolean} visible */
  _sight(visible) {
    clearTimeout(this._unloadTimer);
    if (visible) {
      this.inSight = true;
      this._update();
    } else if (this.inSight) {
      this._unloadTimer = setTimeout(() => { this.inSight = false; this._update(); }, UNLOAD_AFTER_MS);
    }
  }

  /** Why the view is not running now, or null when it should run. */
  pausedBecause() {
    if (!this.optedIn) {
      return `3D view paused: this browser draws 3D in software (${this.renderer || "no WebGL"}), ` +
        "which would slow the whole dashboard.";
    }
    if (!this.inSight) return "3D view paused while out of sight.";
    return null;
  }

  /** Point the frame at the view, or unload it, as the station, the choice and the sight say. */
  _update() {
    if (!this.url) return;
    const why = this.pausedBecause();
    this.body.dataset.paused = why === null ? "false" : "true";
    this.startButton.hidden = this.optedIn;
    $("viewer-pause").hidden = !this.optedIn || !this.software;
    if (why !== null) {
      clearTimeout(this._timer);
      this.loaded = false;
      this.frame.hidden = true;
      this.frame.removeAttribute("src");
      this.placeholder.hidden = false;
      this.placeholder.textContent = why;
      return;
    }
    if (!this.loaded) {
      this.delay = PROBE_MIN_MS;
      this._probe();
    }
  }

  _fit() {
    const box = /** @type {HTMLElement} */ (this.frame.parentElement).getBoundingClientRect();
    const { scale, width, height } = frameFit(box.width, box.height);
    Object.assign(this.frame.style, {
      width: `${width}px`, height: `${height}px`,
      transform: scale === 1 ? "" : `scale(${scale})`, transformOrigin: "0 0",
    });
    this.frame.dataset.scale = String(scale);
    if (this.loaded && this.frame.src && Math.abs(scale - this.loadedScale) > RELOAD_SCALE_CHANGE * this.loadedScale) {
      this.loadedScale = scale;
      this.frame.src = /** @type {string} */ (this.url);
    }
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
      this.startButton.hidden = true;
      $("viewer-pause").hidden = true;
      this.placeholder.textContent = "This station runs without a 3D view (started with --no-view).";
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
    this._update();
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
    if (url !== this.url || this.pausedBecause() !== null) return;
    if (why === null) {
      this.frame.hidden = false;
      this.placeholder.hidden = true;
      if (!this.loaded) {
        this.loadedScale = Number(this.frame.dataset.scale) || 1;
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
