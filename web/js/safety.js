// @ts-check
// What a pilot must be able to trust, whatever else the dashboard shows:
//   * DISARM is one action away while the live vehicle is armed: the status bar's button (never
//     inert, at every width), the Space key, gamepad button 1 (B / circle). No dialog: stopping
//     the thrusters is always safe. The status bar's ARMED pill is the live vehicle's, also
//     during replay; the replayed dive's own armed state has a pill of its own.
//   * the alarm panel (js/alarm_panel.js).
//
// Loaded by index.html after main.js; it only uses main.js's `window.gcs` handle.

import { api } from "./api.js";
import { auth } from "./auth.js";
import { $, toast } from "./dom.js";
import { AlarmPanel } from "./alarm_panel.js";

/** Gamepad button that disarms (standard mapping: B on Xbox pads, circle on PlayStation ones). */
export const DISARM_BUTTON = 1;
const PAD_POLL_MS = 50;

/** @param {EventTarget | null} target */
function typingIn(target) {
  if (!(target instanceof Element)) return false;
  if (/** @type {HTMLElement} */ (target).isContentEditable || target.tagName === "TEXTAREA") return true;
  // number fields take no spaces: Space disarms there too
  return target.tagName === "INPUT" && ["text", "password", "search", "email", "url"].includes(/** @type {HTMLInputElement} */ (target).type);
}

/** DISARM one action away (exported for the type of window.gcs.safety). */
export class DisarmAlways {
  /** @param {import("../types/globals").GcsHandle} gcs */
  constructor(gcs) {
    this.gcs = gcs;
    this.armed = false;
    this.button = $("disarm-button");
    this.replayPill = $("status-replay-armed");
    this.padPressed = false;
    this.disarms = 0; // how many disarm requests this page sent (a test hook)

    this.button.addEventListener("click", () => this.disarm("button"));
    window.addEventListener("keydown", (e) => {
      if (e.code !== "Space" || e.repeat || e.ctrlKey || e.metaKey || e.altKey || typingIn(e.target)) return;
      if (!this.armed) return;
      e.preventDefault();
      e.stopImmediatePropagation();
      this.disarm("Space");
    }, { capture: true });
    setInterval(() => this.pollPad(), PAD_POLL_MS);

    gcs.socket.on("status", (st) => { if (st && typeof st.armed === "boolean") this.setLive(st.armed); });
    // live samples say the live state; replayed ones only the recorded dive's
    gcs.store.onSample((s) => {
      if (s.replay) this.setReplay(!!s.armed);
      else this.setLive(!!s.armed);
    });
    document.addEventListener("replay-mode", () => this.syncReplay());
    setInterval(() => this.syncReplay(), 500);
  }

  /** @param {boolean} armed */
  setLive(armed) {
    this.armed = armed;
    this.button.hidden = !armed;
    document.body.classList.toggle("live-armed", armed);
    this.gcs.flight.setArmed(armed);
    const pill = $("status-armed");
    pill.dataset.armed = String(armed);
    pill.textContent = armed ? "ARMED" : "DISARMED";
  }

  /** @param {boolean} armed */
  setReplay(armed) {
    this.replayPill.dataset.armed = String(armed);
    this.replayPill.textContent = armed ? "REC ARMED" : "REC DISARMED";
  }

  syncReplay() {
    this.replayPill.hidden = !this.gcs.replay?.active;
  }

  pollPad() {
    const pads = navigator.getGamepads ? navigator.getGamepads() : [];
    let pressed = false;
    for (const gp of pads) if (gp && gp.connected && gp.buttons[DISARM_BUTTON]?.pressed) pressed = true;
    if (pressed && !this.padPressed && this.armed) this.disarm("gamepad");
    this.padPressed = pressed;
  }

  /** @param {string} how */
  async disarm(how) {
    this.disarms += 1;
    this.button.dataset.last = how;
    try {
      let st;
      try {
        st = await api.disarm();
      } catch (e) {
        // another pilot holds control: stopping the thrusters wins, so take it and disarm
        if (e.status !== 409 || document.body.dataset.role === "observer" || this.gcs.replay?.replayOnly) throw e;
        await api.takeControl(auth.name || "disarm");
        st = await api.disarm();
      }
      if (st && typeof st.armed === "boolean") this.setLive(st.armed);
      toast(`Disarmed (${how})`, "ok", 2500);
    } catch (e) {
      toast(`DISARM refused: ${e.message}`, "err", 8000);
    }
  }
}

function start() {
  if (!window.gcs?.store || !window.gcs?.socket || !window.gcs?.replay) {
    setTimeout(start, 50);
    return;
  }
  window.gcs.safety = new DisarmAlways(window.gcs);
  window.gcs.alarms = new AlarmPanel(window.gcs);
}

start();
