// @ts-check
// The research workbench. The Tuning, Model and Mission tabs need room for their forms, tables
// and charts, which a third of the window does not give: opening one of them puts the tools
// across the window (body data-layout="workbench", css/layout.css) and folds the flight column
// into a strip that keeps what a pilot must still see and do, DISARM and the live vehicle's
// armed state, depth, heading and link. A flying tab (Gains, Trajectory, Disturbance) puts the
// three columns back. Which panel shows is each tab's own business (main.js, tuning.js,
// mission.js, model.js); this module only follows the tab clicked.

import { $, setText } from "./dom.js";
import { fmtHeading, fmtQty } from "./format.js";

/** @typedef {import("../types/wire").Sample} Sample */
/** @typedef {"flight" | "workbench"} Layout */

/** The tabs that open the workbench. */
export const RESEARCH_TABS = Object.freeze(["tuning", "model", "mission"]);

/**
 * The layout a tab opens.
 * @param {string} tab a tab's name ("tuning" for #tab-tuning)
 * @returns {Layout}
 */
export function layoutFor(tab) {
  return RESEARCH_TABS.includes(tab) ? "workbench" : "flight";
}

/**
 * Keep `copy` showing what `source` shows: its children and its data- attributes. The strip's
 * armed pill and link are the status bar's, written by whoever writes those (status_bar.js,
 * safety.js), so there is one place that decides what they say.
 * @param {HTMLElement} source
 * @param {HTMLElement} copy
 */
function mirror(source, copy) {
  const sync = () => {
    for (const [k, v] of Object.entries(source.dataset)) if (copy.dataset[k] !== v) copy.dataset[k] = v;
    if (copy.innerHTML !== source.innerHTML) copy.replaceChildren(...[...source.childNodes].map((n) => n.cloneNode(true)));
  };
  new MutationObserver(sync).observe(source, { attributes: true, childList: true, characterData: true, subtree: true });
  sync();
}

export class Workbench {
  /** @param {() => void} disarm what the strip's DISARM does (the status bar's DISARM) */
  constructor(disarm) {
    /** @type {Layout} */
    this.layout = "flight";
    this.depth = $("strip-depth");
    this.heading = $("strip-heading");
    for (const tab of document.querySelectorAll(".tools .tabs .tab")) {
      tab.addEventListener("click", () => this.show(tab.id.replace(/^tab-/, "")));
    }
    mirror($("status-armed"), $("strip-armed"));
    mirror($("status-link"), $("strip-link"));
    $("strip-disarm").addEventListener("click", disarm);
  }

  /** @param {string} tab the tab on show */
  show(tab) {
    const layout = layoutFor(tab);
    if (layout === this.layout) return;
    this.layout = layout;
    document.body.dataset.layout = layout;
  }

  /** The live vehicle's depth and heading; none while a replayed dive is on show (its samples
   *  are the recording's, and the live ones do not come then).
   * @param {Sample} s the newest sample */
  readouts(s) {
    const live = s.replay ? null : s;
    setText(this.depth, fmtQty(live?.depth_m, 2, "m"));
    setText(this.heading, fmtHeading(live?.yaw_deg));
  }
}
