// @ts-check
// Dive log page: the recorded dives, each with its summary, a depth sparkline, its note,
// downloads (MCAP, CSV), replay (switches the station's dashboard to that dive) and delete.
// The list is polled every few seconds so a dive being recorded shows up and grows.
//
// One dive is selected (outlined, its note's editor open): the newest shown, unless the user
// chose another (dive_choice.js). Short dives (armed at the surface for a moment: the station's
// `short`, gcs/recording/summary.py) are folded away behind "show N short dives"; their files stay.
// Downloads go through a one-use ticket (GET .../ticket, then the browser's own download of
// /api/v1/downloads/...), so the token never appears in a URL (gcs/server/api/tickets.py).

import { request, withoutWebsocket } from "./api.js";
import { chooseDive, choiceOf } from "./dive_choice.js";
import { NoteView } from "./dive_note.js";
import { $, el, toast } from "./dom.js";
import { fmtQty } from "./format.js";

/** @typedef {import("../types/wire").DiveRow} DiveRow */
/** @typedef {import("../types/wire").DiveDetails} DiveDetails */
/** @typedef {import("../types/wire").DiveProfile} DiveProfile */
/** @typedef {import("../types/wire").Status} Status */
/** @typedef {import("../types/wire").DownloadTicket} DownloadTicket */
/** A card of the list: its article (kept), the part redrawn when the row changes, its note. */
/** @typedef {{node: HTMLElement, content: HTMLElement, note: NoteView, key: string, dive: DiveRow}} Card */

const POLL_MS = 3000;
const PROFILE_POINTS = 160;


/** @param {unknown} s seconds */
function duration(s) {
  if (typeof s !== "number" || !Number.isFinite(s)) return "—";
  const h = Math.floor(s / 3600);
  const m = Math.floor((s % 3600) / 60);
  const sec = s - h * 3600 - m * 60;
  return h ? `${h} h ${String(m).padStart(2, "0")} min` : m ? `${m} min ${sec.toFixed(0).padStart(2, "0")} s` : `${sec.toFixed(1)} s`;
}

/** @param {number} n */
function bytes(n) {
  if (!Number.isFinite(n)) return "—";
  if (n < 1024) return `${n} B`;
  if (n < 1024 ** 2) return `${(n / 1024).toFixed(1)} kB`;
  return `${(n / 1024 ** 2).toFixed(1)} MB`;
}

/** @param {string | null} iso */
function when(iso) {
  if (!iso) return "—";
  const d = new Date(iso);
  return Number.isNaN(d.getTime()) ? iso : d.toLocaleString();
}

/**
 * Depth profile as a sparkline: depth grows downwards, the max envelope shaded.
 * @param {HTMLCanvasElement} canvas
 * @param {Partial<DiveProfile> | null | undefined} prof
 */
function drawProfile(canvas, prof) {
  const dpr = window.devicePixelRatio || 1;
  const w = canvas.clientWidth || 220;
  const h = canvas.clientHeight || 56;
  canvas.width = Math.round(w * dpr);
  canvas.height = Math.round(h * dpr);
  const g = /** @type {CanvasRenderingContext2D} */ (canvas.getContext("2d"));
  g.setTransform(dpr, 0, 0, dpr, 0, 0);
  g.clearRect(0, 0, w, h);
  const t = prof?.time_s ?? [];
  const d = prof?.depth_m ?? [];
  const mx = prof?.max_depth_m ?? d;
  canvas.dataset.points = String(t.length);
  if (t.length < 2) {
    g.fillStyle = "#56677c";
    g.font = "11px system-ui";
    g.fillText(t.length ? "one sample" : "no samples", 6, h / 2 + 4);
    return;
  }
  const t0 = t[0], t1 = t[t.length - 1];
  const dMax = Math.max(0.1, ...mx);
  /** @param {number} v */
  const x = (v) => 2 + ((v - t0) / (t1 - t0 || 1)) * (w - 4);
  /** @param {number} v */
  const y = (v) => 3 + (Math.max(0, v) / dMax) * (h - 6);
  g.strokeStyle = "rgba(148,163,184,0.25)";
  g.beginPath(); g.moveTo(0, y(0)); g.lineTo(w, y(0)); g.stroke();
  g.fillStyle = "rgba(34,211,238,0.16)";
  g.beginPath();
  g.moveTo(x(t[0]), y(0));
  for (let i = 0; i < t.length; i++) g.lineTo(x(t[i]), y(mx[i]));
  g.lineTo(x(t[t.length - 1]), y(0));
  g.closePath(); g.fill();
  g.strokeStyle = "#22d3ee";
  g.lineWidth = 1.4;
  g.beginPath();
  for (let i = 0; i < t.length; i++) (i ? g.lineTo : g.moveTo).call(g, x(t[i]), y(d[i]));
  g.stroke();
  g.fillStyle = "#8193a8";
  g.font = "10px system-ui";
  g.fillText(`${dMax.toFixed(2)} m`, w - 44, h - 4);
}

/**
 * @param {string} label
 * @param {string} value
 * @param {string} [title]
 */
function stat(label, value, title) {
  return el("div", { class: "dive-stat", title, dataset: { stat: label } }, el("span", { class: "dive-stat-label", text: label }), el("span", { class: "mono dive-stat-value", text: value }));
}

/** Every card lists the same statistics in the same order, so the columns line up from card
 *  to card; the ones read from the dive's details show "—" until they arrive. */
/** @type {[string, string | null][]} */
const DETAIL_STATS = [
  ["Mean depth", null], ["RMSE depth", "while auto depth was on"], ["RMSE yaw", "while auto heading was on"],
  ["INT z", "sum of |τ_z| over the auto-depth samples (the paper's INT)"],
  ["INT ψ", "sum of |τ_ψ| over the auto-heading samples (the paper's INT)"], ["Alarms", null], ["Vehicle", null],
];

/**
 * @param {HTMLElement} node
 * @param {string} label
 * @param {string} value
 * @param {string} [title]
 */
function setStat(node, label, value, title) {
  const box = /** @type {HTMLElement | null} */ (node.querySelector(`.dive-stat[data-stat="${label}"]`));
  if (!box) return;
  /** @type {HTMLElement} */ (box.querySelector(".dive-stat-value")).textContent = value;
  if (title !== undefined) box.title = title;
}

/** The live vehicle's armed state and DISARM, on this page too: disarming must be one action
 *  away whatever the pilot is looking at. If a dashboard elsewhere holds control, DISARM takes
 *  control first (stopping the thrusters wins over the lease). */
export class LiveDisarm {
  constructor() {
    this.pill = $("status-armed");
    this.button = $("disarm-button");
    this.button.addEventListener("click", () => this.disarm());
    window.addEventListener("keydown", (e) => {
      if (e.code === "Space" && !e.repeat && this.armed && !(e.target instanceof HTMLInputElement)) {
        e.preventDefault();
        this.disarm();
      }
    });
    this.armed = false;
    this.poll();
    setInterval(() => this.poll(), 1000);
  }

  /** @param {boolean} armed */
  show(armed) {
    this.armed = armed;
    this.pill.dataset.armed = String(armed);
    this.pill.textContent = armed ? "ARMED" : "DISARMED";
    this.button.hidden = !armed;
  }

  async poll() {
    try { this.show(!!(/** @type {Status} */ (await request("GET", "/status"))).armed); } catch { /* the list says so */ }
  }

  async disarm() {
    try {
      try {
        this.show(!!(/** @type {Status} */ (await request("POST", "/disarm"))).armed);
      } catch (e) {
        if (e.status !== 409) throw e;
        await request("POST", "/control/take", { name: "dive log" });
        this.show(!!(/** @type {Status} */ (await request("POST", "/disarm"))).armed);
      }
      toast("Disarmed", "ok", 2500);
    } catch (e) {
      toast(`DISARM refused: ${e.message}`, "err", 8000);
    }
  }
}

/**
 * A dive's file through a one-use ticket: the browser downloads it itself (streamed to disk,
 * with its progress), and no URL carries the token.
 * @param {string} id
 * @param {"csv" | "mcap"} format
 */
export async function download(id, format) {
  const t = /** @type {DownloadTicket} */ (await request("GET", `/recordings/${encodeURIComponent(id)}/ticket?format=${format}`));
  const a = el("a", { href: t.url, download: t.filename, hidden: true });
  document.body.append(a);
  a.click();
  a.remove();
}

export class DiveLog {
  constructor() {
    this.list = $("dives-list");
    /** @type {Map<string, Card>} */
    this.rows = new Map();
    this.msg = $("dives-message");
    /** @type {string | null} */
    this.pendingDelete = null;
    /** the dive the user chose (null: the newest shown) and the one selected */
    /** @type {string | null} */
    this.chosen = null;
    /** @type {string | null} */
    this.selected = null;
    this.showShort = false;
    this.shortToggle = $("dives-short-toggle");
    this.shortToggle.addEventListener("click", () => {
      this.showShort = !this.showShort;
      this.arrange();
    });
    $("dives-refresh").addEventListener("click", () => this.load());
    const dlg = /** @type {HTMLDialogElement} */ ($("delete-dialog"));
    dlg.addEventListener("close", () => {
      const id = this.pendingDelete;
      this.pendingDelete = null;
      if (dlg.returnValue === "confirm" && id) this.remove(id);
    });
    this.load();
    setInterval(() => { if (!document.hidden) this.load(); }, POLL_MS);
  }

  /**
   * @param {string} text
   * @param {string} [kind]
   */
  say(text, kind = "ok") {
    this.msg.textContent = text;
    this.msg.dataset.kind = kind;
  }

  async load() {
    /** @type {DiveRow[]} */
    let dives;
    try {
      const [list, status] = /** @type {[DiveRow[], Status | null]} */ (await Promise.all([request("GET", "/recordings"), request("GET", "/status").catch(() => null)]));
      dives = list;
      const rec = status?.recording;
      $("dives-folder").textContent = rec ? `${rec.folder}${rec.ok ? "" : ` — ${rec.error}`}` : "recording off";
      $("dives-folder").dataset.ok = String(!!rec?.ok);
    } catch (e) {
      this.say(`Could not load the dives: ${e.message}`, "err");
      return;
    }
    $("dives-count").textContent = `${dives.length} dive${dives.length === 1 ? "" : "s"}`;
    $("dives-count").dataset.count = String(dives.length);
    $("dives-empty").hidden = dives.length > 0;
    const seen = new Set();
    /** @type {HTMLElement | null} */
    let prev = null;
    for (const d of dives) {
      seen.add(d.id);
      const key = JSON.stringify([d.duration_s, d.size_bytes, d.active, d.recovered, d.complete, d.state, d.damage, d.missions]);
      let row = this.rows.get(d.id);
      if (!row) {
        row = this.card(d);
        this.rows.set(d.id, row);
        this.details(d, row.node);
      } else if (row.key !== key) {
        // the card stays (its note's editor may hold text being written); its content is redrawn
        const content = this.render(d);
        row.content.replaceWith(content);
        row.content = content;
        this.details(d, row.node);
      }
      row.key = key;
      row.dive = d;
      row.note.show(d.id, d.note?.text ?? "");
      // keep the server's order (newest first)
      if (prev ? prev.nextSibling !== row.node : this.list.firstChild !== row.node) {
        if (prev) prev.after(row.node); else this.list.prepend(row.node);
      }
      prev = row.node;
    }
    for (const [id, row] of this.rows) {
      if (!seen.has(id)) { row.node.remove(); this.rows.delete(id); }
    }
    this.arrange();
  }

  /**
   * A new card: the article, its content and its note.
   * @param {DiveRow} d
   * @returns {Card}
   */
  card(d) {
    const id = d.id;
    const note = new NoteView(`dive-note-${id}`, { onEdit: () => this.select(id, true) });
    const content = this.render(d);
    const node = el("article", { class: "card dive", "data-testid": `dive-${id}`, dataset: { selected: "false" } }, content, note.root);
    node.addEventListener("click", (e) => {
      // a click on the card (not on one of its controls) selects it
      if (!(e.target instanceof Element) || !e.target.closest("button, a, textarea, input, select")) this.select(id, true);
    });
    return { node, content, note, key: "", dive: d };
  }

  /** Fold short dives away (or show them), and select the dive to select. */
  arrange() {
    let short = 0;
    for (const row of this.rows.values()) {
      const fold = row.dive.short === true && !this.showShort;
      if (row.dive.short === true) short++;
      row.node.hidden = fold;
    }
    const t = this.shortToggle;
    t.hidden = short === 0;
    t.dataset.count = String(short);
    t.setAttribute("aria-pressed", String(this.showShort));
    t.textContent = `${this.showShort ? "hide" : "show"} ${short} short dive${short === 1 ? "" : "s"}`;
    t.title = "Dives shorter than 10 s that never went deeper than 0.1 m (armed at the surface for a moment). Their files are kept.";
    this.select(chooseDive(this.shown(), this.chosen), false);
  }

  /** The dives on show, newest first. */
  shown() {
    return [...this.rows.values()].filter((r) => !r.node.hidden).map((r) => r.dive);
  }

  /**
   * Select a dive: outlined, its note's editor open. `explicit`: the user chose it.
   * @param {string | null} id
   * @param {boolean} explicit
   */
  select(id, explicit) {
    if (explicit && id !== null) this.chosen = choiceOf(this.shown(), id);
    if (id === this.selected) return;
    const old = this.selected === null ? undefined : this.rows.get(this.selected);
    if (old) {
      old.node.dataset.selected = "false";
      old.node.removeAttribute("aria-current");
      if (!old.note.dirty) old.note.close();
    }
    this.selected = id;
    const row = id === null ? undefined : this.rows.get(id);
    if (!row) return;
    row.node.dataset.selected = "true";
    row.node.setAttribute("aria-current", "true");
    if (!row.note.editing) row.note.open();
  }

  /** @param {DiveRow} d */
  render(d) {
    const id = d.id;
    // a damaged dive still replays and exports what reads; one with nothing readable does not
    const usable = (d.complete || d.readable === true) && !d.active;
    const damage = Array.isArray(d.damage) ? d.damage.join("; ") : "";
    const badges = [
      d.active && el("span", { class: "badge badge-rec", text: "RECORDING" }),
      d.recovered && el("span", { class: "badge badge-warn", "data-testid": `dive-recovered-${id}`, title: "Salvaged from a damaged or cut-short file (the original is kept in quarantine/)", text: "RECOVERED" }),
      d.state === "damaged" && el("span", { class: "badge badge-err", "data-testid": `dive-damaged-${id}`, title: damage, text: "DAMAGED" }),
      // the missions the station flew in this dive (gcs/mission), with how each ended
      ...(d.missions || []).map((m, i) => el("span", {
        class: `badge ${m.outcome === "completed" ? "" : "badge-warn"}`, "data-testid": `dive-mission-${id}-${i}`,
        title: m.reason ?? "", text: `MISSION ${m.name}: ${m.outcome ?? "flying"}`,
      })),
    ];
    const canvas = el("canvas", { class: "dive-profile", "data-testid": `dive-profile-${id}`, "data-points": "0" });
    const node = el("div", { class: "dive-content", dataset: { active: String(!!d.active), recovered: String(!!d.recovered), short: String(!!d.short) } },
      el("div", { class: "dive-head" },
        el("h3", { class: "mono", text: id }), ...badges,
        el("span", { class: "spacer" }),
        el("span", { class: "muted small", text: when(d.start) })),
      el("div", { class: "dive-body" },
        canvas,
        el("div", { class: "dive-stats" },
          stat("Duration", duration(d.duration_s)),
          stat("Max depth", fmtQty(d.max_depth_m, 2, "m")),
          ...DETAIL_STATS.map(([label, title]) => stat(label, "—", title ?? undefined)),
          stat("Size", bytes(d.size_bytes))),
        el("p", { class: "dive-damage small", "data-testid": `dive-damage-${id}`, hidden: !damage, text: damage ? `Damaged: ${damage}` : "" }),
        el("div", { class: "dive-actions" },
          el("button", { class: "btn btn-sm btn-primary", "data-testid": `dive-replay-${id}`, disabled: !usable, title: "Show this dive in the dashboard and the 3D view", onclick: () => this.replay(id) }, "Replay"),
          el("button", { class: "btn btn-sm", "data-testid": `dive-mcap-${id}`, disabled: !usable, title: "MCAP file (opens in Foxglove)", onclick: () => this.download(id, "mcap") }, "MCAP"),
          el("button", { class: "btn btn-sm", "data-testid": `dive-csv-${id}`, disabled: !usable, title: "Telemetry as CSV", onclick: () => this.download(id, "csv") }, "CSV"),
          el("button", { class: "btn btn-sm btn-danger", "data-testid": `dive-delete-${id}`, disabled: !!d.active, title: d.active ? "Disarm first: this dive is being recorded" : "Delete this dive", onclick: () => this.askDelete(id) }, "Delete"))));
    return node;
  }

  /**
   * @param {DiveRow} d
   * @param {HTMLElement} node its card (render)
   */
  async details(d, node) {
    const enc = encodeURIComponent(d.id);
    try {
      const [info, prof] = /** @type {[DiveDetails, DiveProfile]} */ (await Promise.all([request("GET", `/recordings/${enc}`), request("GET", `/recordings/${enc}/profile?points=${PROFILE_POINTS}`)]));
      drawProfile(/** @type {HTMLCanvasElement} */ (node.querySelector("canvas")), prof);
      const recovery = info.recovery;
      const report = recovery?.report;
      if (recovery && report) {
        const p = /** @type {HTMLElement} */ (node.querySelector(".dive-damage"));
        p.hidden = false;
        p.textContent = `Recovered: ${report} (original kept as ${recovery.original ?? "?"})`;
      }
      const s = info.summary;
      if (!s) return;
      const rm = s.rmse ?? {};
      const int = s.int ?? {};
      const alarms = s.alarms ?? [];
      setStat(node, "Mean depth", fmtQty(s.mean_depth_m, 2, "m"));
      setStat(node, "RMSE depth", rm.depth_m == null ? "—" : fmtQty(rm.depth_m, 3, "m"));
      setStat(node, "RMSE yaw", rm.yaw_deg == null ? "—" : fmtQty(rm.yaw_deg, 2, "°"));
      setStat(node, "INT z", int.depth ? fmtQty(int.depth.samples, 0, "N") : "—");
      setStat(node, "INT ψ", int.yaw ? fmtQty(int.yaw.samples, 1, "N·m") : "—");
      setStat(node, "Alarms", String(alarms.length), alarms.map((a) => `${a.code}: ${a.message}`).join("\n") || "none");
      setStat(node, "Vehicle", info.metadata?.vehicle ?? d.vehicle ?? "—");
    } catch (e) {
      setStat(node, "Vehicle", "—", e.message);
    }
  }

  /**
   * @param {string} id
   * @param {"csv" | "mcap"} format
   */
  async download(id, format) {
    try {
      await download(id, format);
    } catch (e) {
      this.say(`Download of ${id}.${format} refused: ${e.message}`, "err");
    }
  }

  /** @param {string} id */
  async replay(id) {
    try {
      await request("POST", "/replay", { recording: id });
      location.href = "/";
    } catch (e) {
      this.say(`Replay of ${id} refused: ${e.message}`, "err");
    }
  }

  /** @param {string} id */
  askDelete(id) {
    this.pendingDelete = id;
    $("delete-dialog-text").textContent = `${id} will be removed from ${($("dives-folder").textContent ?? "").split(" — ")[0]} for good.`;
    const dlg = /** @type {HTMLDialogElement} */ ($("delete-dialog"));
    dlg.returnValue = "";
    dlg.showModal();
  }

  /** @param {string} id */
  async remove(id) {
    try {
      await request("DELETE", `/recordings/${encodeURIComponent(id)}`);
      this.say(`Deleted ${id}.`);
      await this.load();
    } catch (e) {
      this.say(`Could not delete ${id}: ${e.message}`, "err");
    }
  }
}

withoutWebsocket(); // this page has none: DISARM, replay, delete and notes go out at once
window.diveLog = new DiveLog();
window.liveDisarm = new LiveDisarm();
