// @ts-check
// Lease moves in the alarm panel's history, folded. A pilot whose dashboard reconnects, or a
// script that takes and releases control around each command, moves the control lease again and
// again; one history line per move buried the alarms and the failsafe events the history is for.
// Consecutive moves by the same pilot within LEASE_WINDOW_S of each other are one line that says
// how many there were and what the last one was; any other line in between, another pilot, or a
// pause longer than the window starts a new one. The rule (LeaseFolder) is pure, tested in
// web/tests/layout.test.js; foldLine writes its outcome into the panel's list.

import { el } from "./dom.js";

/** The longest pause between two moves of one line, s. */
export const LEASE_WINDOW_S = 60;

/** The station's event texts (gcs/server/station.py, _control_changed), as the panel writes an
 *  event: "control_taken: NAME (websocket|rest) holds control[ from OLD]" and
 *  "control_released: NAME no longer holds control". */
const TAKEN = /^control_taken: (.*) \((?:websocket|rest)\) holds control(?: from .*)?$/s;
const RELEASED = /^control_released: (.*) no longer holds control$/s;

/**
 * The pilot a history line's lease move is by (the one who took, or the one who let go), or
 * null when the line is not a lease move.
 * @param {string} text the line as the panel writes it ("code: message")
 * @returns {string | null}
 */
export function leaseMover(text) {
  const m = TAKEN.exec(text) ?? RELEASED.exec(text);
  return m ? m[1] : null;
}

/** @typedef {{mover: string, count: number, first: number, last: number}} LeaseRun */

/** Folds consecutive lease moves of one pilot into one history line. */
export class LeaseFolder {
  /** @param {number} [windowS] */
  constructor(windowS = LEASE_WINDOW_S) {
    this.windowS = windowS;
    /** @type {LeaseRun | null} the newest line's run of moves, if the newest line is one */
    this.run = null;
  }

  /**
   * A new history line: does it join the newest line? Returns the run it joined (with its new
   * count) or null when it is a line of its own (itself the start of a run when it is a move).
   * @param {string} text
   * @param {number} wall its wall time, s
   * @returns {LeaseRun | null}
   */
  add(text, wall) {
    const mover = leaseMover(text);
    const run = this.run;
    if (mover !== null && run && run.mover === mover && wall - run.last <= this.windowS) {
      run.count += 1;
      run.last = wall;
      return run;
    }
    this.run = mover === null ? null : { mover, count: 1, first: wall, last: wall };
    return null;
  }
}

/**
 * Make `item`, the line just put at the top of the history, the line of `run`: the run's line
 * so far (right below it) goes, and `item` says how many moves it stands for (data-count, "×N").
 * @param {HTMLElement} item
 * @param {LeaseRun} run
 */
export function foldLine(item, run) {
  item.nextElementSibling?.remove();
  item.dataset.count = String(run.count);
  item.title = `${run.count} lease moves by ${run.mover} in ${Math.round(run.last - run.first)} s; the last one shown`;
  item.append(" ", el("span", { class: "hist-count", text: `×${run.count}` }));
}
