// @ts-check
// The 3D view's page budget: a classic script the station puts first in viser's page
// (gcs/server/api/view3d_proxy.py), so it runs before viser's own code. Inside the dashboard's
// frame it does two things the dashboard asks for on the frame element (web/js/viewer.js):
//
// * data-scale: the frame is laid out at least 800 px wide (below that viser switches to its
//   phone layout) and scaled down into its card. The page's device pixel ratio is multiplied by
//   that scale, so viser draws as many pixels as the card shows, not the 800 px layout's several
//   times more.
// * data-fps: at most that many frames a second (the dashboard asks for it where the browser
//   draws WebGL in software). viser draws on every animation frame; each costs tens of
//   milliseconds of processor in software, taken from the same thread as the dashboard's own
//   telemetry (docs/dashboard.md has the figures).
//
// Opened on its own (the "Open" link) there is no frame element and the page is left as it is.
(function () {
  "use strict";
  /** @type {Element | null} */
  var el = null;
  try { el = window.frameElement; } catch (e) { el = null; } // another origin: not ours to tune
  if (!el) return;
  var frame = el;
  var base = window.devicePixelRatio || 1;
  Object.defineProperty(window, "devicePixelRatio", {
    configurable: true,
    get: function () {
      var s = parseFloat(frame.getAttribute("data-scale") || "1");
      return s > 0 && s <= 1 ? base * s : base;
    },
  });
  var fps = parseFloat(frame.getAttribute("data-fps") || "0");
  if (!(fps > 0)) return;
  var raf = window.requestAnimationFrame.bind(window);
  var minGapMs = 1000 / fps;
  var last = -Infinity, open = -1;
  // One decision per animation frame: every callback of an allowed frame runs in it, all others
  // wait for the next allowed one (a few ms of slack: frames arrive on the display's beat).
  /** @param {number} ts */
  function allowed(ts) {
    if (ts === open) return true;
    if (ts - last >= minGapMs - 4) { last = ts; open = ts; return true; }
    return false;
  }
  var caf = window.cancelAnimationFrame.bind(window);
  var nextId = 1, waiting = new Map(); // our request id -> the browser's, while it waits
  /** @param {FrameRequestCallback} cb */
  window.requestAnimationFrame = function (cb) {
    var id = nextId++;
    /** @param {number} ts */
    var tick = function (ts) {
      if (allowed(ts)) { waiting.delete(id); cb(ts); } else waiting.set(id, raf(tick));
    };
    waiting.set(id, raf(tick));
    return id;
  };
  /** @param {number} id */
  window.cancelAnimationFrame = function (id) {
    if (waiting.has(id)) { caf(waiting.get(id)); waiting.delete(id); }
  };
})();
