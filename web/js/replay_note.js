// @ts-check
// The replayed dive's note in the replay banner: read, and written by a pilot, while the dive
// is on show (the same note as on its card in the dive log: js/dive_note.js). The dive on show
// is the station's (status.replay.recording, about once a second), so a dashboard that opened
// in the middle of a replay shows the right note too.
//
// Loaded by index.html after replay.js, whose banner (#replay-banner) it adds itself to.
// Test hooks: replay-note and its parts (js/dive_note.js).

import { NoteView } from "./dive_note.js";

/** @typedef {import("../types/wire").Status} Status */

export class ReplayNote {
  /** @param {import("../types/globals").GcsHandle} gcs */
  constructor(gcs) {
    const link = document.createElement("link");
    link.rel = "stylesheet";
    link.href = "css/dive_note.css";
    document.head.append(link);
    this.note = new NoteView("replay-note");
    /** @type {string | null} */
    this.recording = null;
    const banner = document.getElementById("replay-banner");
    banner?.querySelector(".replay-error")?.before(this.note.root);
    gcs.socket.on("status", (st) => this.onStatus(st));
  }

  /** @param {Status | null | undefined} st */
  onStatus(st) {
    const rec = st?.mode === "replay" ? st.replay?.recording ?? null : null;
    if (rec === this.recording) return;
    this.recording = rec;
    this.note.root.hidden = rec === null;
    if (rec !== null) this.refresh(rec);
  }

  /** @param {string} rec */
  async refresh(rec) {
    this.note.show(rec, "");
    await this.note.load();
  }
}

export const replayNote = typeof window !== "undefined" && window.gcs ? new ReplayNote(window.gcs) : null;
