// @ts-check
// Trajectory editor: [t, value] waypoints per axis, sent to the station which moves the
// reference through them by minimum-jerk segments; shows progress from GET /trajectory.
// Yaw waypoints are angles as typed (the station turns from one to the next the way they say:
// 0 then -45 turns left, 0 then 315 turns right the long way), so a yaw field keeps its value;
// beside it, and on the preview, each is written as the heading it points to (-45 → "315°").

import { api, ApiError } from "./api.js";
import { $, el, fitCanvas, parseNum, setAttr, setText, wrap180 } from "./dom.js";
import { fmtHeading, fmtQty } from "./format.js";
import { loadSchema, prettyUnit } from "./schema.js";

/** @typedef {import("../types/wire").Waypoints} Waypoints */
/** @typedef {import("../types/wire").TrajectoryState} TrajectoryState */
/** @typedef {import("../types/wire").SchemaDocument} SchemaDocument */
/** @typedef {import("../types/wire").Sample} Sample */
/** @typedef {"depth_m" | "yaw_deg"} AxisField */
/** @typedef {"depth" | "yaw"} AxisKey */
/** A trajectory as POST /trajectory takes it: the axes with waypoints. */
/** @typedef {{depth_m?: Waypoints, yaw_deg?: Waypoints}} TrajectoryBody */
/** @typedef {{field: AxisField, from: number, to: number}} Jump */
/** A waypoint row as typed (text). */
/** @typedef {{t: string, v: string}} Row */

/** A preset's waypoints are moved this much later, so the station starts the move from the
 *  present reference (a first waypoint later than now does) instead of stepping to it. */
export const PRESET_LEAD_S = 5;
/** A first waypoint at t = 0 further than this from the present state asks for confirmation. */
/** @type {Record<AxisField, number>} */
export const JUMP_LIMITS = { depth_m: 0.05, yaw_deg: 5 };

/** The steps a trajectory would make at t = 0: [{field, from, to}] for each axis whose first
 *  waypoint is at 0 s and further than JUMP_LIMITS from the present state ``tel``.
 * @param {TrajectoryBody} body
 * @param {Partial<Sample> | null | undefined} tel
 * @returns {Jump[]} */
export function firstWaypointJumps(body, tel) {
  /** @type {Jump[]} */
  const out = [];
  /** @type {[AxisField, number | null | undefined][]} */
  const present = [["depth_m", tel?.depth_m], ["yaw_deg", tel?.yaw_deg]];
  for (const [field, now] of present) {
    const first = body[field]?.[0];
    if (!first || first[0] !== 0 || typeof now !== "number" || !Number.isFinite(now)) continue;
    const d = field === "yaw_deg" ? Math.abs(wrap180(first[1] - now)) : Math.abs(first[1] - now);
    if (d > JUMP_LIMITS[field]) out.push({ field, from: now, to: first[1] });
  }
  return out;
}

/** "depth 0.42 m → 0.20 m, heading 045° → 000°"
 * @param {Jump[]} jumps */
export function describeJumps(jumps) {
  return jumps.map((j) => (j.field === "depth_m"
    ? `depth ${fmtQty(j.from, 2, "m")} → ${fmtQty(j.to, 2, "m")}`
    : `heading ${fmtHeading(j.from)} → ${fmtHeading(j.to)}`)).join(", ");
}

// The axes of POST /trajectory; their units come from the station's schema (trajectory.axes),
// and so does the paper's reference (trajectory.paper_reference).
/** @type {{key: AxisKey, field: AxisField, color: string}[]} */
const AXES = [
  { key: "depth", field: "depth_m", color: "#e8edf3" },
  { key: "yaw", field: "yaw_deg", color: "#a78bfa" },
];

/**
 * Minimum-jerk interpolation through waypoints (held before the first and after the last): the
 * position of gcs/control/reference.py's MinJerkTrajectory, tested against values it wrote
 * (web/tests/golden.json).
 * @param {Waypoints} pts
 * @param {number} t
 */
export function minJerkAt(pts, t) {
  if (!pts.length) return NaN;
  if (t <= pts[0][0]) return pts[0][1];
  for (let i = 1; i < pts.length; i++) {
    const [t0, v0] = pts[i - 1];
    const [t1, v1] = pts[i];
    if (t <= t1) {
      const T = t1 - t0;
      if (T <= 0) return v1;
      const x = (t - t0) / T;
      // s(x) = 10x³ − 15x⁴ + 6x⁵, evaluated in the station's order (it ends at rest at 1)
      return v0 + (v1 - v0) * (x * x * x * (10 + x * (-15 + 6 * x)));
    }
  }
  return pts[pts.length - 1][1];
}

export class TrajectoryPanel {
  constructor() {
    /** @type {Record<AxisKey, Row[]>} */
    this.rows = { depth: [], yaw: [] };
    /** @type {Record<AxisField, string>} */
    this.units = { depth_m: "", yaw_deg: "" }; // from the station's schema
    this.maxDepth = Infinity;
    this.timeScale = 1; // vehicle seconds per wall second (status.time_scale)
    /** @type {TrajectoryState | null} */
    this.active = null; // last GET /trajectory answer
    this.fetchedAt = 0;
    this._cursor = NaN; // the running trajectory's elapsed time on the preview
    this.error = $("traj-error");
    this.progress = /** @type {HTMLProgressElement} */ ($("traj-progress"));
    this.statusEl = $("traj-status");
    this.canvas = /** @type {HTMLCanvasElement} */ ($("traj-preview"));
    for (const ax of AXES) {
      $(`traj-${ax.key}-add`).addEventListener("click", () => this.addRow(ax.key));
    }
    $("traj-preset-paper").addEventListener("click", () => this.loadPaperReference());
    $("traj-clear-rows").addEventListener("click", () => {
      this.rows = { depth: [], yaw: [] };
      this.render();
    });
    $("traj-send").addEventListener("click", () => this.send());
    $("traj-cancel").addEventListener("click", () => this.cancel());
    new ResizeObserver(() => this.drawPreview()).observe(this.canvas);
    this.render();
  }

  /** @param {number} m */
  setMaxDepth(m) {
    if (Number.isFinite(m) && m > 0) this.maxDepth = m;
  }

  /**
   * Units of the axes from the station's schema.
   * @param {SchemaDocument | null | undefined} schema
   */
  applySchema(schema) {
    const axes = schema?.trajectory?.axes;
    if (!axes) return;
    for (const ax of AXES) this.units[ax.field] = prettyUnit(axes[ax.field]?.unit);
    this.drawPreview();
  }

  /** The rows of the paper's reference, as the station publishes it. */
  async loadPaperReference() {
    try {
      const schema = await loadSchema();
      this.applySchema(schema);
      this.loadPreset(schema.trajectory.paper_reference);
    } catch (e) {
      this.error.textContent = `paper reference unavailable: ${e.message}`;
    }
  }

  /**
   * A preset's rows, PRESET_LEAD_S later: the move starts from where the vehicle is.
   * @param {TrajectoryBody} p
   */
  loadPreset(p) {
    for (const ax of AXES) this.rows[ax.key] = (p[ax.field] ?? []).map(([t, v]) => ({ t: String(t + PRESET_LEAD_S), v: String(v) }));
    this.error.textContent = "";
    this.render();
  }

  /** @param {AxisKey} axis */
  addRow(axis) {
    const rows = this.rows[axis];
    const last = rows[rows.length - 1];
    const lt = last ? parseNum(last.t) : NaN;
    rows.push({ t: Number.isFinite(lt) ? String(lt + 5) : "0", v: last ? last.v : "0" });
    this.render();
    const i = rows.length - 1;
    /** @type {HTMLElement | null} */ (document.querySelector(`[data-testid="traj-${axis}-t-${i}"]`))?.focus();
  }

  /**
   * @param {AxisKey} axis
   * @param {number} i
   */
  removeRow(axis, i) {
    this.rows[axis].splice(i, 1);
    this.render();
  }

  render() {
    for (const ax of AXES) {
      const body = $(`traj-${ax.key}-rows`);
      body.replaceChildren();
      this.rows[ax.key].forEach((row, i) => {
        const tIn = el("input", { type: "number", step: "any", min: 0, class: "num", "data-testid": `traj-${ax.key}-t-${i}`, "aria-label": `${ax.key} waypoint ${i} time`, value: row.t });
        const vIn = el("input", { type: "number", step: "any", class: "num", "data-testid": `traj-${ax.key}-v-${i}`, "aria-label": `${ax.key} waypoint ${i} value`, value: row.v });
        const heading = ax.key === "yaw"
          ? el("span", { class: "traj-heading mono small muted", "data-testid": `traj-yaw-h-${i}`, title: "the heading it points to" })
          : null;
        const showHeading = () => { if (heading) setText(heading, fmtHeading(parseNum(row.v))); };
        showHeading();
        tIn.addEventListener("input", () => { row.t = tIn.value; this._validate(); this.drawPreview(); });
        vIn.addEventListener("input", () => { row.v = vIn.value; showHeading(); this._validate(); this.drawPreview(); });
        const rm = el("button", { class: "btn btn-icon btn-ghost btn-xs", type: "button", "data-testid": `traj-${ax.key}-remove-${i}`, title: "Remove row", text: "×" });
        rm.addEventListener("click", () => this.removeRow(ax.key, i));
        body.append(el("tr", {}, el("td", {}, tIn), el("td", {}, vIn, heading), el("td", {}, rm)));
      });
      if (!this.rows[ax.key].length) {
        body.append(el("tr", { class: "empty" }, el("td", { colspan: 3, class: "muted small", text: "no waypoints (axis left out)" })));
      }
    }
    this._validate();
    this.drawPreview();
  }

  /**
   * Parse and check the rows; marks bad cells; returns {body, errors}.
   * @returns {{body: TrajectoryBody, errors: string[]}}
   */
  _validate() {
    /** @type {string[]} */
    const errors = [];
    /** @type {TrajectoryBody} */
    const body = {};
    for (const ax of AXES) {
      /** @type {Waypoints} */
      const pts = [];
      const tbody = $(`traj-${ax.key}-rows`);
      let prevT = -Infinity;
      this.rows[ax.key].forEach((row, i) => {
        const t = parseNum(row.t);
        const v = parseNum(row.v);
        const tIn = tbody.querySelector(`[data-testid="traj-${ax.key}-t-${i}"]`);
        const vIn = tbody.querySelector(`[data-testid="traj-${ax.key}-v-${i}"]`);
        let tBad = false, vBad = false;
        if (!Number.isFinite(t) || t < 0) { tBad = true; errors.push(`${ax.key} row ${i + 1}: time must be a number ≥ 0`); }
        else if (t <= prevT) { tBad = true; errors.push(`${ax.key} row ${i + 1}: times must increase`); }
        if (!Number.isFinite(v)) { vBad = true; errors.push(`${ax.key} row ${i + 1}: value must be a number`); }
        else if (ax.key === "depth" && (v < 0 || v > this.maxDepth)) { vBad = true; errors.push(`depth row ${i + 1}: ${v} m is outside [0, ${this.maxDepth}] m`); }
        tIn?.classList.toggle("invalid", tBad);
        vIn?.classList.toggle("invalid", vBad);
        if (Number.isFinite(t)) prevT = Math.max(prevT, t);
        pts.push([t, v]);
      });
      if (pts.length) body[ax.field] = pts;
    }
    if (!body.depth_m && !body.yaw_deg) errors.push("add at least one waypoint");
    return { body, errors };
  }

  async send() {
    const { body, errors } = this._validate();
    if (errors.length) {
      this.error.textContent = errors.slice(0, 3).join("; ");
      return;
    }
    this.error.textContent = "";
    let tel = null;
    try { tel = await api.telemetry(); } catch { /* no state known: nothing to compare with */ }
    const jumps = firstWaypointJumps(body, tel);
    if (jumps.length && !(await this._confirmJump(jumps))) {
      this.error.textContent = "not sent: the first waypoint would jump";
      return;
    }
    try {
      const res = await api.sendTrajectory(body);
      if (res && typeof res === "object" && "active" in res) this._setActive(res);
      else await this.poll();
    } catch (e) {
      this.error.textContent = `not sent: ${e.message}`;
      if (e instanceof ApiError && e.status === 422) this._markServerErrors(e);
    }
  }

  /**
   * Ask before a step at t = 0, showing it; resolves true to send anyway.
   * @param {Jump[]} jumps
   * @returns {Promise<boolean>}
   */
  _confirmJump(jumps) {
    const dlg = /** @type {HTMLDialogElement} */ ($("traj-jump-dialog"));
    $("traj-jump-text").textContent = `At t = 0 the reference jumps: ${describeJumps(jumps)}.`;
    dlg.returnValue = "";
    dlg.showModal();
    $("traj-jump-cancel").focus();
    return new Promise((resolve) => dlg.addEventListener("close", () => resolve(dlg.returnValue === "confirm"), { once: true }));
  }

  /**
   * Highlight the cells named by 422 fields such as "depth_m[1][1]" (row 1, value).
   * @param {ApiError} e
   */
  _markServerErrors(e) {
    for (const field of Object.keys(e.fieldErrors())) {
      const m = /^(depth_m|yaw_deg)(?:\[(\d+)\])?(?:\[(\d)\])?/.exec(field);
      if (!m) continue;
      const axis = m[1] === "depth_m" ? "depth" : "yaw";
      const rows = m[2] === undefined ? this.rows[axis].map((_, i) => i) : [Number(m[2])];
      const cols = m[3] === undefined ? ["t", "v"] : [m[3] === "0" ? "t" : "v"];
      for (const i of rows) for (const c of cols) document.querySelector(`[data-testid="traj-${axis}-${c}-${i}"]`)?.classList.add("invalid");
    }
  }

  async cancel() {
    try {
      const res = await api.cancelTrajectory();
      if (res && typeof res === "object" && "active" in res) this._setActive(res);
      else await this.poll();
    } catch (e) {
      this.error.textContent = `cancel failed: ${e.message}`;
    }
  }

  async poll() {
    try {
      this._setActive(await api.trajectory());
    } catch { /* keep the last answer */ }
  }

  /** @param {TrajectoryState} tr */
  _setActive(tr) {
    this.active = tr;
    this.fetchedAt = performance.now();
    const active = !!tr?.active;
    const dur = Number(tr?.duration_s) || 0;
    const el_ = Number(tr?.elapsed_s) || 0;
    this.progress.max = dur > 0 ? dur : 1;
    this.progress.value = active ? Math.min(el_, dur) : 0;
    this.statusEl.dataset.active = String(active);
    this.statusEl.textContent = active ? `running ${el_.toFixed(1)} / ${dur.toFixed(1)} s` : "idle — reference held";
    /** @type {HTMLButtonElement} */ ($("traj-cancel")).disabled = !active;
    this._cursor = active ? el_ : NaN;
    this.drawPreview();
  }

  /** Local interpolation of progress between polls, for a smooth bar. */
  tick() {
    const tr = this.active;
    if (!tr?.active) return;
    const wallS = (performance.now() - this.fetchedAt) / 1000;
    const el_ = Math.min((Number(tr.elapsed_s) || 0) + wallS * this.timeScale, Number(tr.duration_s) || 0);
    this.progress.value = el_;
    this.statusEl.textContent = `running ${el_.toFixed(1)} / ${(Number(tr.duration_s) || 0).toFixed(1)} s`;
    this._cursor = el_;
    this.drawPreview();
  }

  drawPreview() {
    const c = this.canvas;
    if (!c.isConnected || c.clientWidth === 0) return;
    const { ctx, w, h } = fitCanvas(c);
    ctx.clearRect(0, 0, w, h);
    const { body } = this._parseLoose();
    const act = this.active?.active ? this.active : null;
    /** @type {{ax: typeof AXES[number], mine: Waypoints, running: Waypoints}[]} */
    const sets = [];
    for (const ax of AXES) {
      const mine = body[ax.field] || [];
      const running = act ? (act[ax.field] || []) : [];
      sets.push({ ax, mine, running });
    }
    const allT = sets.flatMap((s) => [...s.mine, ...s.running].map((p) => p[0]));
    const tMax = Math.max(10, ...allT) * 1.02;
    const padL = 34, padR = 34, padT = 10, padB = 16;
    const pw = w - padL - padR, ph = h - padT - padB;
    /** @param {number} t */
    const X = (t) => padL + (t / tMax) * pw;
    ctx.font = "10px system-ui, sans-serif";
    ctx.strokeStyle = "rgba(148,163,184,0.12)";
    ctx.fillStyle = "#8b9bb0";
    ctx.textAlign = "center";
    ctx.textBaseline = "top";
    const step = tMax > 60 ? 20 : tMax > 30 ? 10 : 5;
    for (let t = 0; t <= tMax; t += step) {
      const x = Math.round(X(t)) + 0.5;
      ctx.beginPath(); ctx.moveTo(x, padT); ctx.lineTo(x, padT + ph); ctx.stroke();
      ctx.fillText(`${t}s`, x, padT + ph + 3);
    }
    sets.forEach(({ ax, mine, running }, k) => {
      const vals = [...mine, ...running].map((p) => p[1]).filter(Number.isFinite);
      if (!vals.length) { setAttr(c, `data-labels-${ax.key}`, ""); return; }
      let lo = Math.min(...vals), hi = Math.max(...vals);
      if (hi - lo < 1e-6) { lo -= 1; hi += 1; }
      const pad = (hi - lo) * 0.1;
      lo -= pad; hi += pad;
      const invert = ax.key === "depth";
      /** @param {number} v */
      const Y = (v) => padT + (invert ? (v - lo) / (hi - lo) : (hi - v) / (hi - lo)) * ph;
      ctx.fillStyle = ax.color;
      ctx.textAlign = k === 0 ? "right" : "left";
      ctx.textBaseline = "middle";
      const xLab = k === 0 ? padL - 4 : padL + pw + 4;
      const vMin = Math.min(...vals), vMax = Math.max(...vals);
      // depths as plain numbers under their unit; yaw values as the headings they point to
      /** @param {number} v */
      const label = (v) => (ax.key === "depth" ? `${+v.toFixed(2)}` : fmtHeading(v));
      const labels = vMax - vMin > 1e-9 ? [label(vMax), label(vMin)] : [label(vMax)];
      ctx.fillText(labels[0], xLab, Y(vMax));
      if (labels.length > 1) ctx.fillText(labels[1], xLab, Y(vMin));
      if (ax.key === "depth") ctx.fillText(this.units[ax.field], xLab, padT + ph / 2);
      setAttr(c, `data-labels-${ax.key}`, labels.join(" "));
      /**
       * @param {Waypoints} pts
       * @param {number} alpha
       * @param {number[]} dash
       */
      const draw = (pts, alpha, dash) => {
        if (!pts.length) return;
        ctx.globalAlpha = alpha;
        ctx.strokeStyle = ax.color;
        ctx.lineWidth = 1.6;
        ctx.setLineDash(dash);
        ctx.beginPath();
        const n = Math.round(pw);
        for (let i = 0; i <= n; i++) {
          const t = (tMax * i) / n;
          const y = Y(minJerkAt(pts, t));
          if (i === 0) ctx.moveTo(X(t), y); else ctx.lineTo(X(t), y);
        }
        ctx.stroke();
        ctx.setLineDash([]);
        for (const [t, v] of pts) {
          ctx.beginPath();
          ctx.arc(X(t), Y(v), 2.2, 0, Math.PI * 2);
          ctx.fillStyle = ax.color;
          ctx.fill();
        }
        ctx.globalAlpha = 1;
      };
      if (running.length) draw(running, 0.35, [4, 3]);
      draw(mine, 1, []);
    });
    if (act && Number.isFinite(this._cursor)) {
      const x = Math.round(X(this._cursor)) + 0.5;
      ctx.strokeStyle = "#22d3ee";
      ctx.lineWidth = 1;
      ctx.beginPath(); ctx.moveTo(x, padT); ctx.lineTo(x, padT + ph); ctx.stroke();
    }
  }

  /** @returns {{body: TrajectoryBody}} */
  _parseLoose() {
    /** @type {TrajectoryBody} */
    const body = {};
    for (const ax of AXES) {
      const pts = this.rows[ax.key]
        .map((r) => /** @type {[number, number]} */ ([parseNum(r.t), parseNum(r.v)]))
        .filter(([t, v]) => Number.isFinite(t) && Number.isFinite(v))
        .sort((a, b) => a[0] - b[0]);
      if (pts.length) body[ax.field] = pts;
    }
    return { body };
  }
}
