// @ts-check
// Replay mode of the dashboard: the REPLAY banner, its transport controls, and commands disabled.
//
// While the station replays a recorded dive (POST /api/v1/replay), the websocket carries the
// recorded samples, each with a `replay` object in its data ({recording, time_s, duration_s,
// playing, speed}); status messages say `mode: "replay"`. The instruments show those samples
// as they show live ones; the charts are told of the mode and the position (js/charts.js: dive
// time, the whole dive with a cursor at the position). This module:
//   * shows the banner (transport: play/pause, step, scrub bar, speed; back to live),
//   * makes the command panels inert (the station refuses commands with 409 anyway) and keeps
//     the pilot's keys from being sent; the alarm panel and the status bar's DISARM stay live
//     (disarm is the one command allowed during replay; js/safety.js),
//   * keeps live and recorded samples from mixing in the chart history: a sample of the other
//     mode is dropped; on a mode switch the history starts again from the station's (the live
//     history, or the dive before the position), and on a seek the window before the new
//     position is read from the dive (the whole-dive charts keep their data, their cursor moves).
//
// Loaded by index.html after main.js; it only uses main.js's `window.gcs` handle.
//
// Test hooks: replay-banner (data-playing), replay-title, replay-t, replay-live, replay-play,
// replay-step-back, replay-step, replay-scrub (range, seconds), replay-time, replay-speed
// (select), replay-exit, replay-error; body.replay-mode while replaying.

import { request } from "./api.js";
import { $, addStylesheet, el } from "./dom.js";

const SPEEDS = [0.25, 0.5, 1, 2, 4, 8, 16];
const SEEK_THROTTLE_MS = 150;
const EXIT_GRACE_MS = 1500; // ignore queued replay messages this long after going back to live
const INERT_SELECTORS = [".col-right .flight", ".col-right .tools", "#depth-gauge", "#compass"];
/** @typedef {import("../types/wire").ReplayState} ReplayState */
/** @typedef {import("../types/wire").ReplayAnswer} ReplayAnswer */
/** @typedef {import("../types/wire").ReplayControlIn} ReplayControlIn */
/** @typedef {import("../types/wire").Status} Status */
/** @typedef {import("../types/wire").Sample} Sample */
/** What the banner shows: the session's state as last heard, merged with each sample's. */
/** @typedef {Partial<ReplayState>} ReplayView */

const PILOT_KEYS = new Set(["KeyW", "KeyS", "KeyA", "KeyD", "KeyR", "KeyF", "KeyQ", "KeyE", "KeyZ", "KeyC"]);


/** @param {unknown} s seconds */
function clock(s) {
  if (typeof s !== "number" || !Number.isFinite(s)) return "—";
  const m = Math.floor(s / 60);
  return `${m}:${(s - m * 60).toFixed(1).padStart(4, "0")}`;
}

function buildBanner() {
  const speed = el("select", { id: "replay-speed", title: "Replay speed" },
    SPEEDS.map((v) => el("option", { value: String(v), text: `${v}×`, selected: v === 1 })));
  const banner = el("div", { id: "replay-banner", class: "replay-banner", role: "region", "aria-label": "Replay", hidden: true },
    el("div", { class: "replay-tag", text: "REPLAY" }),
    el("div", { class: "replay-info" },
      el("span", { id: "replay-title", class: "replay-title mono", text: "—" }),
      el("span", { class: "small" }, el("span", { id: "replay-t", class: "mono", text: "" }), " · ",
        el("span", { id: "replay-live", class: "replay-live", text: "" }))),
    el("div", { class: "replay-transport" },
      el("button", { class: "btn btn-sm", id: "replay-step-back", title: "Back one sample" }, "« 1"),
      el("button", { class: "btn btn-sm replay-play", id: "replay-play", title: "Play / pause" }, "Play"),
      el("button", { class: "btn btn-sm", id: "replay-step", title: "Forward one sample" }, "1 »"),
      el("input", { type: "range", id: "replay-scrub", class: "replay-scrub", min: "0", max: "0", step: "0.05", value: "0", "aria-label": "Position in the dive (s)" }),
      el("span", { id: "replay-time", class: "replay-time mono", text: "—" }),
      el("label", { class: "inline-select" }, "Speed", speed)),
    el("span", { id: "replay-error", class: "replay-error small", role: "alert" }),
    el("a", { class: "btn btn-sm btn-ghost", href: "dives.html", title: "All recorded dives" }, "Dive log"),
    el("button", { class: "btn btn-sm btn-primary", id: "replay-exit", title: "Back to the live vehicle" }, "Back to live"));
  const overlay = el("div", { class: "replay-cmd-overlay", "aria-hidden": "true" }, "Commands disabled during replay");
  return { banner, overlay };
}

/** The replay banner and mode (exported for the type of window.gcs.replay). */
export class ReplayUi {
  /** @param {import("../types/globals").GcsHandle} gcs */
  constructor(gcs) {
    this.gcs = gcs;
    this.active = false;
    this.replayOnly = false;
    /** @type {ReplayView | null} */
    this.state = null;
    this.dragging = false;
    /** @type {number | null} */
    this.lastTime = null;
    this.exitAt = -Infinity;
    /** @type {ReturnType<typeof setTimeout> | 0} */
    this._seekTimer = 0;
    /** @type {number | null} */
    this._seekPending = null;

    addStylesheet("css/replay.css");
    const { banner, overlay } = buildBanner();
    this.banner = banner;
    $("statusbar").after(banner);
    document.querySelector(".col-right .flight")?.prepend(overlay);

    this._filterStore(gcs.store);
    gcs.socket.on("status", (st) => this.onStatus(st));
    gcs.socket.on("state", ({ state }) => { if (state === "open") this.refresh(); });
    window.addEventListener("keydown", (e) => {
      // The station refuses pilot input during replay; do not even send it.
      if (this.active && PILOT_KEYS.has(e.code)) e.stopImmediatePropagation();
    }, { capture: true });

    $("replay-play").addEventListener("click", () => this.control(this.state?.playing ? { action: "pause" } : { action: "play" }));
    $("replay-step").addEventListener("click", () => this.control({ action: "step", n: 1 }));
    $("replay-step-back").addEventListener("click", () => this.control({ action: "step", n: -1 }));
    $("replay-speed").addEventListener("change", (e) => this.control({ action: "speed", speed: Number(/** @type {HTMLSelectElement} */ (e.target).value) }));
    $("replay-exit").addEventListener("click", () => this.exit());
    const scrub = /** @type {HTMLInputElement} */ ($("replay-scrub"));
    scrub.addEventListener("input", () => {
      this.dragging = true;
      this._showTime(Number(scrub.value));
      this._seekSoon(Number(scrub.value));
    });
    scrub.addEventListener("change", () => {
      this.dragging = false;
      this._seekSoon(Number(scrub.value), true);
    });
    this.refresh();
  }

  /**
   * Recorded samples only in replay, live ones only live; a jump in replay time starts afresh.
   * @param {import("./telemetry.js").TelemetryStore} store
   */
  _filterStore(store) {
    const push = store.push.bind(store);
    store.push = (s) => {
      if (!s || typeof s !== "object") return;
      const rp = s.replay && typeof s.replay === "object" ? s.replay : null;
      if (rp && !this.active) {
        if (performance.now() - this.exitAt < EXIT_GRACE_MS) return;
        this.enter({ ...rp });
      }
      if (!rp && this.active) return;
      if (rp) {
        const jumped = this.lastTime !== null && Math.abs(rp.time_s - this.lastTime) > 1.0;
        if (jumped) store.clear(); // a seek: the window before the new position comes from the dive
        this.lastTime = rp.time_s;
        this.onReplaySample(rp, s.t);
        push(s);
        if (jumped) this.gcs.charts.fillDiveWindow(rp.time_s);
        return;
      }
      push(s);
    };
  }

  async refresh() {
    try {
      const r = /** @type {ReplayAnswer} */ (await request("GET", "/replay"));
      if (r.mode === "replay") {
        this.enter(r.replay);
        if (r.sample) this.gcs.store.push({ ...r.sample, replay: { ...r.replay } });
      } else if (this.active) {
        this.leave();
      } else {
        this.gcs.charts.showLive(); // the station's history first: the charts are full at once
      }
    } catch { /* the status will tell */ }
  }

  /** @param {Status | null | undefined} st */
  onStatus(st) {
    if (!st) return;
    const recent = performance.now() - this.exitAt < EXIT_GRACE_MS;
    if (st.mode === "replay" && st.replay) {
      if (!this.active && !recent) this.refresh();
      else if (this.active) this._render({ ...this.state, ...st.replay });
    } else if (st.mode === "live" && this.active) {
      this.leave();
    }
    const live = $("replay-live");
    live.textContent = `live vehicle: ${st.armed ? "ARMED" : "disarmed"}${st.recording?.active ? " · recording" : ""}`;
    live.dataset.armed = String(!!st.armed);
  }

  /** @param {ReplayView} state */
  enter(state) {
    if (!this.active) {
      this.active = true;
      this.lastTime = null;
      this.gcs.store.clear();
      document.body.classList.add("replay-mode");
      for (const sel of INERT_SELECTORS) document.querySelector(sel)?.setAttribute("inert", "");
      this.banner.hidden = false;
      this.gcs.charts.showReplay(state);
    }
    this._render(state);
  }

  leave() {
    this.active = false;
    this.state = null;
    this.lastTime = null;
    this.exitAt = performance.now();
    this.gcs.store.clear();
    document.body.classList.remove("replay-mode");
    for (const sel of INERT_SELECTORS) document.querySelector(sel)?.removeAttribute("inert");
    this.banner.hidden = true;
    this.gcs.charts.showLive();
  }

  /**
   * @param {import("../types/wire").ReplayInfo} rp
   * @param {unknown} t the sample's recorded vehicle time
   */
  onReplaySample(rp, t) {
    this._render({ ...this.state, ...rp });
    this.gcs.charts.setPosition(rp.time_s);
    if (typeof t === "number") $("replay-t").textContent = `recorded t ${t.toFixed(2)} s`;
  }

  /** @param {ReplayView | null | undefined} state */
  _render(state) {
    if (!state) return;
    this.state = state;
    this.replayOnly = !!state.replay_only || this.replayOnly;
    // another dive put on show; the position comes from the samples and the controls' answers
    // (a status may be older than the sample last shown)
    if (this.active) this.gcs.charts.showReplay({ recording: state.recording });
    $("replay-title").textContent = state.recording ?? "—";
    const play = $("replay-play");
    play.textContent = state.playing ? "Pause" : "Play";
    play.setAttribute("aria-pressed", String(!!state.playing));
    this.banner.dataset.playing = String(!!state.playing);
    const scrub = /** @type {HTMLInputElement} */ ($("replay-scrub"));
    if (Number.isFinite(state.duration_s)) scrub.max = String(state.duration_s);
    if (!this.dragging && Number.isFinite(state.time_s)) {
      scrub.value = String(state.time_s);
      this._showTime(/** @type {number} */ (state.time_s));
    }
    const sp = /** @type {HTMLSelectElement} */ ($("replay-speed"));
    if (Number.isFinite(state.speed) && Number(sp.value) !== state.speed) {
      if (![...sp.options].some((o) => Number(o.value) === state.speed)) sp.append(el("option", { value: String(state.speed), text: `${state.speed}×` }));
      sp.value = String(state.speed);
    }
    $("replay-exit").hidden = this.replayOnly;
    // the station's word on the dive: a failure that ended the replay, or damage skipped
    if (state.error) $("replay-error").textContent = `Replay stopped: ${state.error}`;
    else if (state.notice) $("replay-error").textContent = state.notice;
  }

  /** @param {number} t */
  _showTime(t) {
    $("replay-time").textContent = `${clock(t)} / ${clock(this.state?.duration_s)}`;
  }

  /**
   * @param {number} t seconds into the dive
   * @param {boolean} [now] at once (the scrub bar was let go), not after SEEK_THROTTLE_MS
   */
  _seekSoon(t, now = false) {
    this._seekPending = t;
    if (now) {
      clearTimeout(this._seekTimer);
      this._seekTimer = 0;
      this.control({ action: "seek", time_s: t });
      return;
    }
    if (this._seekTimer) return;
    this._seekTimer = setTimeout(() => {
      this._seekTimer = 0;
      this.control({ action: "seek", time_s: this._seekPending });
    }, SEEK_THROTTLE_MS);
  }

  /** @param {ReplayControlIn} body */
  async control(body) {
    const err = $("replay-error");
    try {
      const r = /** @type {ReplayAnswer | null} */ (await request("POST", "/replay/control", body));
      err.textContent = "";
      if (r?.replay) {
        this._render({ ...r.replay, playing: r.replay.playing });
        this.gcs.charts.setPosition(r.replay.time_s);
      }
    } catch (e) {
      err.textContent = e.message;
    }
  }

  async exit() {
    try {
      await request("DELETE", "/replay");
      this.leave();
    } catch (e) {
      $("replay-error").textContent = e.message;
    }
  }
}

function start() {
  if (!window.gcs?.store || !window.gcs?.socket) {
    setTimeout(start, 50);
    return;
  }
  window.gcs.replay = new ReplayUi(window.gcs);
}

start();
