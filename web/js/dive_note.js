// @ts-check
// A researcher's note on a dive: shown, and written by a pilot, wherever the dive is on show: on
// its card in the dive log (dives.js) and in the replay banner (replay_note.js).
//
// The station keeps the note beside the dive's file (GET/PUT /api/v1/recordings/{id}/note; the
// MCAP file is never touched). GET says whether this token may write it (`editable`: pilots
// write, observers read) and the longest note (`max_chars`, counted in code points as the
// station counts them; a textarea's maxlength would count UTF-16 units, so the counter does
// the counting and Save waits until the text fits).
//
// Test hooks, for a prefix P (dive-note-<id> on a dive card, replay-note in the banner):
// P (the section; data-state empty|shown|editing), P-text, P-edit, P-input, P-count
// (data-over="true" past the limit), P-save, P-cancel, P-status (data-state saving|saved|error|readonly).

import { request } from "./api.js";
import { el } from "./dom.js";

/** The station's limit until GET has said it (gcs/recording/dive_notes.py, MAX_CHARS). */
export const NOTE_MAX = 2000;

/** @typedef {import("../types/wire").DiveNote} DiveNote */

/**
 * Characters as the station counts them: code points (an emoji is one, not two UTF-16 units).
 * @param {string} text
 */
export function noteLength(text) {
  let n = 0;
  for (const _ of text) n++;
  return n;
}

/**
 * The counter under the editor, and whether the text is too long to save.
 * @param {string} text
 * @param {number} max
 * @returns {{text: string, over: boolean}}
 */
export function noteCount(text, max) {
  const n = noteLength(text);
  return { text: n > max ? `${n} / ${max}: ${n - max} too many` : `${n} / ${max}`, over: n > max };
}

/** One dive's note: the text, an editor for pilots, what the station said of the last save. */
export class NoteView {
  /**
   * @param {string} prefix the test ids' prefix
   * @param {{onEdit?: () => void}} [opts] onEdit: told when the user opens the editor or writes
   *   in it (the dive log takes it as choosing this dive)
   */
  constructor(prefix, opts = {}) {
    /** @type {string | null} */
    this.id = null;
    this.max = NOTE_MAX;
    this.onEdit = opts.onEdit ?? (() => {});
    /** the editor holds text the station has not stored */
    this.dirty = false;
    this.text = el("p", { class: "dive-note-text", "data-testid": `${prefix}-text` });
    this.editButton = el("button", { class: "btn btn-sm btn-ghost", type: "button", "data-testid": `${prefix}-edit`,
      title: "Write a note on this dive", onclick: () => { this.onEdit(); this.open(); } }, "Edit note");
    this.input = el("textarea", { class: "dive-note-input", rows: "3", "data-testid": `${prefix}-input`,
      "aria-label": "Note on this dive", placeholder: "What happened in this dive: conditions, payload, what to look at…" });
    this.count = el("span", { class: "muted small mono", "data-testid": `${prefix}-count` });
    this.save = el("button", { class: "btn btn-sm btn-primary", type: "button", "data-testid": `${prefix}-save`,
      onclick: () => this.store() }, "Save note");
    this.cancel = el("button", { class: "btn btn-sm btn-ghost", type: "button", "data-testid": `${prefix}-cancel`,
      onclick: () => this.close() }, "Cancel");
    this.status = el("span", { class: "form-msg small", "data-testid": `${prefix}-status`, role: "status" });
    this.editor = el("div", { class: "dive-note-editor", hidden: true }, this.input,
      el("div", { class: "dive-note-actions" }, this.count, el("span", { class: "spacer" }), this.cancel, this.save));
    this.root = el("section", { class: "dive-note", "data-testid": prefix, dataset: { state: "empty" } },
      el("div", { class: "dive-note-head" }, el("span", { class: "dive-note-label", text: "Note" }), this.text,
        el("span", { class: "spacer" }), this.status, this.editButton),
      this.editor);
    this.input.addEventListener("input", () => {
      this.dirty = true;
      this.onEdit();
      this._count();
    });
    this._show("");
  }

  get editing() {
    return !this.editor.hidden;
  }

  /**
   * Show dive `id`'s note as the dive list has it (an editor with unsaved text is left alone).
   * @param {string} id
   * @param {string} text
   */
  show(id, text) {
    if (id !== this.id) {
      this.id = id;
      this.dirty = false;
      this.close();
    }
    if (!this.dirty) this._show(text);
  }

  /**
   * Read the station's note and show it; says whether this token may write it (the Edit
   * button is hidden for observers). Null when it could not be read (the status says why) or
   * another dive is shown meanwhile.
   * @returns {Promise<DiveNote | null>}
   */
  async load() {
    const id = this.id;
    if (!id) return null;
    try {
      const n = /** @type {DiveNote} */ (await request("GET", `/recordings/${encodeURIComponent(id)}/note`));
      if (id !== this.id) return null;
      this.max = n.max_chars;
      this.editButton.hidden = !n.editable;
      if (!this.dirty) this._show(n.text);
      return n;
    } catch (e) {
      this._say(e.message, "error");
      return null;
    }
  }

  /** Open the editor with the station's note (fresh: another page may have written it). */
  async open() {
    const n = await this.load();
    if (!n) return;
    if (!n.editable) {
      this._say("observers read notes; a pilot's token writes them", "readonly");
      return;
    }
    if (!this.dirty) this.input.value = n.text;
    this.editor.hidden = false;
    this.root.dataset.state = "editing";
    this._count();
  }

  close() {
    this.editor.hidden = true;
    this.dirty = false;
    this.root.dataset.state = this.text.dataset.empty === "true" ? "empty" : "shown";
  }

  /** PUT the editor's text; the station's answer is what is shown. */
  async store() {
    const id = this.id;
    if (!id) return;
    this._say("saving…", "saving");
    try {
      const n = /** @type {DiveNote} */ (await request("PUT", `/recordings/${encodeURIComponent(id)}/note`, { text: this.input.value }));
      if (id !== this.id) return;
      this.dirty = false;
      this._show(n.text);
      this.close();
      this._say(n.text ? `saved ${new Date().toLocaleTimeString()}` : "note removed", "saved");
    } catch (e) {
      this._say(e.message, "error");
    }
  }

  /** @param {string} text */
  _show(text) {
    this.text.textContent = text || "none";
    this.text.dataset.empty = String(!text);
    this.text.title = text;
    if (!this.editing) this.root.dataset.state = text ? "shown" : "empty";
  }

  _count() {
    const c = noteCount(this.input.value, this.max);
    this.count.textContent = c.text;
    this.count.dataset.over = String(c.over);
    /** @type {HTMLButtonElement} */ (this.save).disabled = c.over;
  }

  /**
   * @param {string} text
   * @param {string} state
   */
  _say(text, state) {
    this.status.textContent = text;
    this.status.dataset.state = state;
  }
}
