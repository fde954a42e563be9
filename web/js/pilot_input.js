// @ts-check
// Pilot input from the keyboard and the Gamepad API, sent over the websocket at 20 Hz while
// held (the station treats input older than 0.5 s as neutral).
// Nothing is sent while commands are blocked (observer token, or another pilot holds control:
// setBlocked); one message per tick at most, so never more than SEND_HZ messages a second.
// What is held is sent as it is (manual input pre-empts a mission even on an axis an auto mode
// holds), but the indicator and the bars show what acts, by the station's own report
// (js/acting.js): input held while disarmed, or on an axis its auto mode holds, says why
// ("yaw held by auto heading") and leaves that axis's bar at 0.

import { inputHeld } from "./acting.js";
import { $, setAttr, setText } from "./dom.js";

export const SEND_HZ = 20;
export const DEADZONE = 0.12;
const LIVE_MS = 200; // a send within this long counts as live
const STALE_MS = 500; // the station's own timeout

/** @typedef {"surge" | "sway" | "heave" | "yaw"} InputAxis */
/** @typedef {Record<InputAxis, number>} InputValues */

/**
 * Key code → [axis, direction]. e.code is layout-independent (WASD on AZERTY too).
 * @type {{[code: string]: [InputAxis, number]}}
 */
export const KEYMAP = {
  KeyW: ["surge", +1], KeyS: ["surge", -1],
  KeyA: ["yaw", -1], KeyD: ["yaw", +1],
  KeyR: ["heave", -1], KeyF: ["heave", +1], // z is down: R rises, F dives
  KeyQ: ["heave", -1], KeyE: ["heave", +1],
  KeyZ: ["sway", -1], KeyC: ["sway", +1],
};

/** @type {InputAxis[]} */
const AXES = ["surge", "sway", "heave", "yaw"];

/**
 * @param {number} v
 * @param {number} [dz]
 */
export function applyDeadzone(v, dz = DEADZONE) {
  if (!Number.isFinite(v) || Math.abs(v) <= dz) return 0;
  return (Math.sign(v) * (Math.abs(v) - dz)) / (1 - dz);
}

/** @param {number} v */
const clamp1 = (v) => Math.max(-1, Math.min(1, v));

/** @param {EventTarget | null} target */
function isTyping(target) {
  if (!target || !(target instanceof Element)) return false;
  if (/** @type {HTMLElement} */ (target).isContentEditable) return true;
  const tag = target.tagName;
  if (tag === "TEXTAREA" || tag === "SELECT") return true;
  if (tag === "INPUT") {
    const type = /** @type {HTMLInputElement} */ (target).type;
    return !["checkbox", "radio", "range", "button", "submit"].includes(type);
  }
  return false;
}

export class PilotInput {
  /** @param {import("./socket.js").StationSocket} socket */
  constructor(socket) {
    this.socket = socket;
    /** @type {Set<string>} */
    this.keys = new Set();
    this.scale = 0.5;
    /** @type {InputValues} */
    this.values = { surge: 0, sway: 0, heave: 0, yaw: 0 };
    this.active = false;
    this.lastSentOk = 0;
    this.neutralToSend = 0;
    /** @type {string | null} */
    this.gamepadName = null;
    this.state = "none";
    /** @type {string | null} */
    this.blocked = null; // why input is not sent (tooltip), or null
    /** @type {import("./acting.js").Report} the live station's armed state and modes */
    this.station = { armed: false, auto_depth: false, auto_heading: false };
    socket.on("telemetry", (/** @type {import("../types/wire").Sample} */ s) => {
      if (s && !s.replay) this.station = { armed: s.armed, auto_depth: s.auto_depth, auto_heading: s.auto_heading };
    });
    socket.on("status", (/** @type {import("../types/wire").Status} */ st) => {
      if (st && "armed" in st && st.modes) this.station = { armed: st.armed, ...st.modes };
    });
    this.indicator = $("input-indicator");
    this.source = $("input-source");
    /** @type {Record<InputAxis, HTMLElement>} */
    this.bars = /** @type {Record<InputAxis, HTMLElement>} */ (Object.fromEntries(AXES.map((a) => [a, $(`input-bar-${a}`)])));
    const scaleSel = /** @type {HTMLSelectElement} */ ($("input-scale"));
    this.scale = Number(scaleSel.value) || 0.5;
    scaleSel.addEventListener("change", () => { this.scale = Number(scaleSel.value) || 0.5; });

    window.addEventListener("keydown", (e) => {
      if (e.ctrlKey || e.metaKey || e.altKey || isTyping(e.target)) return;
      if (document.querySelector("dialog[open]")) return;
      if (KEYMAP[e.code]) {
        this.keys.add(e.code);
        e.preventDefault();
      }
    });
    window.addEventListener("keyup", (e) => {
      if (KEYMAP[e.code]) this.keys.delete(e.code);
    });
    // Never leave a key "held" when the page loses focus.
    window.addEventListener("blur", () => this.keys.clear());
    document.addEventListener("visibilitychange", () => { if (document.hidden) this.keys.clear(); });
    window.addEventListener("gamepadconnected", (e) => { this.gamepadName = e.gamepad.id; });
    window.addEventListener("gamepaddisconnected", () => { this.gamepadName = null; });

    this._timer = setInterval(() => this._tick(), 1000 / SEND_HZ);
  }

  /** @returns {InputValues | null} */
  _readGamepad() {
    const pads = navigator.getGamepads ? navigator.getGamepads() : [];
    for (const gp of pads) {
      if (!gp || !gp.connected || gp.axes.length < 4) continue;
      this.gamepadName = gp.id;
      const a = gp.axes;
      return {
        surge: -applyDeadzone(a[1]),
        sway: applyDeadzone(a[0]),
        heave: -applyDeadzone(a[3]),
        yaw: applyDeadzone(a[2]),
      };
    }
    return null;
  }

  /**
   * Stop (reason: tooltip text) or resume sending input.
   * @param {string | null} reason
   */
  setBlocked(reason) {
    this.blocked = reason || null;
    if (this.blocked) this.neutralToSend = 0;
  }

  _tick() {
    /** @type {InputValues} */
    const v = { surge: 0, sway: 0, heave: 0, yaw: 0 };
    for (const code of this.keys) {
      const [axis, dir] = KEYMAP[code];
      v[axis] += dir * this.scale;
    }
    const kbActive = this.keys.size > 0;
    const pad = this._readGamepad();
    let padActive = false;
    if (pad) {
      for (const a of AXES) {
        if (pad[a] !== 0) padActive = true;
        v[a] += pad[a];
      }
    }
    for (const a of AXES) v[a] = clamp1(v[a]);
    const wasActive = this.active;
    const now = performance.now();
    if (this.blocked) {
      // Held keys are not sent (the station would refuse them): show zeros, the values sent.
      this.active = false;
      this.values = { surge: 0, sway: 0, heave: 0, yaw: 0 };
      this._render("none", kbActive, padActive, now);
      return;
    }
    this.active = kbActive || padActive;
    this.values = v;
    if (this.active) {
      if (this.socket.send({ type: "input", ...v })) this.lastSentOk = now;
      this.neutralToSend = 3;
    } else if (wasActive || this.neutralToSend > 0) {
      // Stop at once rather than waiting for the station's 0.5 s timeout.
      if (this.socket.send({ type: "input", surge: 0, sway: 0, heave: 0, yaw: 0 })) this.neutralToSend -= 1;
      else this.neutralToSend = 0;
    }
    let state = "none";
    if (this.active) state = now - this.lastSentOk <= LIVE_MS ? "live" : "stale";
    this._render(state, kbActive, padActive, now);
  }

  /** What of the input held acts: the values with the held axes at 0, and why each active
   *  axis that cannot act does not (the axes held all: state "held"). */
  _acting() {
    const why = inputHeld(this.station);
    /** @type {InputValues} */
    const acts = { surge: 0, sway: 0, heave: 0, yaw: 0 };
    /** @type {string[]} */
    const held = [];
    let moving = false;
    for (const a of AXES) {
      if (this.values[a] === 0) continue;
      const w = why[a];
      if (w === null) { acts[a] = this.values[a]; moving = true; } else if (!held.includes(w)) held.push(w);
    }
    return { acts, held, allHeld: held.length > 0 && !moving, why };
  }

  /**
   * @param {string} state none | live | stale
   * @param {boolean} kbActive
   * @param {boolean} padActive
   * @param {number} now
   */
  _render(state, kbActive, padActive, now) {
    const { acts, held, allHeld, why } = this._acting();
    if (state !== "none" && allHeld) state = "held";
    this.state = state;
    const ind = this.indicator;
    const heldText = held.includes("disarmed") ? "DISARMED: INPUT NOT APPLIED" : held.join(" · ").toUpperCase();
    const text = this.blocked ? "INPUT OFF" : state === "held" ? heldText
      : `INPUT ${state.toUpperCase()}${held.length ? ` · ${held.map((w) => `${w.split(" ")[0].toUpperCase()} HELD`).join(" · ")}` : ""}`;
    setAttr(ind, "data-state", state);
    setText(ind, text);
    setAttr(ind, "data-blocked", String(!!this.blocked));
    setAttr(ind, "data-why", held.join("; "));
    const ageMs = now - this.lastSentOk;
    const heldNote = held.length ? ` Not acting: ${held.join("; ")}.` : "";
    setAttr(ind, "title", this.blocked ? `Keyboard and gamepad input is not sent. ${this.blocked}`
      : state === "held" ? `Held, but nothing it commands acts: ${held.join("; ")}.`
      : state === "stale"
        ? `Held but not reaching the station (last sent ${this.lastSentOk ? (ageMs / 1000).toFixed(1) + " s ago" : "never"}; after ${STALE_MS / 1000} s it is neutral).${heldNote}`
        : state === "live" ? `Pilot input is being sent at 20 Hz.${heldNote}` : "No key or stick held");
    const src = [];
    if (kbActive) src.push("keyboard");
    if (padActive) src.push("gamepad");
    setText(this.source, this.blocked ? (src.length ? `${src.join(" + ")} (not sent)` : "not sent")
      : src.length ? src.join(" + ") : this.gamepadName ? "gamepad ready" : "no gamepad");
    setAttr(this.source, "title", this.gamepadName || "Press a gamepad button to connect one");
    for (const a of AXES) {
      const x = acts[a];
      const bar = this.bars[a];
      setAttr(bar, "data-held", why[a] ?? "");
      const left = x < 0 ? 50 + x * 50 : 50;
      const value = x.toFixed(2);
      if (bar.dataset.value === value) continue;
      bar.style.left = `${left}%`;
      bar.style.width = `${Math.abs(x) * 50}%`;
      bar.dataset.value = value;
    }
  }
}
