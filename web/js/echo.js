// @ts-check
// A value the station has just confirmed, held against older reports still on their way.
//
// A command's REST answer can overtake telemetry and status messages the station sent before it
// applied the command: a sample taken one tick earlier, queued behind others on the websocket
// or decimated to a slow rate, still says the old value. Shown as it comes, it would flip a switch
// the pilot has just turned back for up to one telemetry period, and the pilot (or a test
// checking the switch) would see the command undone. So after a confirmed value, a report that
// disagrees is believed only once a report has agreed (the stream has caught up) or after
// HOLD_MS (someone else changed it meanwhile: the station's word wins again).

/** Longer than any report can lag behind a command's answer at the slowest telemetry rate (1 Hz). */
export const HOLD_MS = 1500;

export class Echo {
  constructor() {
    /** @type {Map<string, {value: unknown, until: number}>} */
    this.held = new Map();
  }

  /**
   * The station confirmed ``value`` for ``key`` (a command's answer).
   * @param {string} key
   * @param {unknown} value
   * @param {number} now ms
   */
  confirmed(key, value, now) {
    this.held.set(key, { value, until: now + HOLD_MS });
  }

  /**
   * Should a report of ``value`` for ``key`` be shown? False while it contradicts a value
   * confirmed less than HOLD_MS ago that no report has echoed yet.
   * @param {string} key
   * @param {unknown} value
   * @param {number} now ms
   */
  believe(key, value, now) {
    const h = this.held.get(key);
    if (!h) return true;
    if (value === h.value || now >= h.until) {
      this.held.delete(key);
      return true;
    }
    return false;
  }
}
