// @ts-check
// Access on the dashboard: the login overlay, the role badge, who holds control, take/release,
// and the command controls disabled for an observer or a pilot who does not hold control.
// The state itself lives in auth.js; this module only shows it and acts on it.
//
// Everything here is built in JS (status bar items, overlay, dialog, notice), so index.html
// only lists the ids. Command controls are disabled through a guard on their `disabled` and
// `title` properties: the other modules keep setting those as before (e.g. traj-cancel is
// disabled while no trajectory runs) and get their own state back once commands are allowed.

import { api, probeToken } from "./api.js";
import { auth, clockTime, describeHolder, errorFor, tokenFromInput, NAME_MAX } from "./auth.js";
import { $, el, toast } from "./dom.js";

/** Every control that sends a flight command (the station wants the control lease for those). */
export const COMMAND_IDS = [
  "arm-button", "auto-depth-toggle", "auto-heading-toggle",
  "setpoint-depth", "setpoint-depth-send", "setpoint-yaw", "setpoint-yaw-send",
  "gains-preset-case1", "gains-preset-case2", "gain-depth-apply", "gain-yaw-apply",
  "traj-send", "traj-cancel",
  "dist-apply", "dist-clear", "dist-preset-float", "dist-preset-sheet",
  "model-start", "model-revert", // the Model tab (js/model.js; its "Use for control" waits for a result)
  // the Tuning tab (js/tuning.js, js/guided.js): what flies or changes the gains
  "tuning-apply-confirm", "tuning-apply-preset",
  "guided-start", "guided-accept", "guided-undo", "guided-abort", "guided-finish",
];
/** Commands refused to observers only: DISARM (a pilot without control takes it to disarm),
 *  acknowledging alarms (no lease needed), the replay transport (no lease needed), tuning jobs
 *  and presets (the pilot role, no lease). */
export const OBSERVER_LOCKED_IDS = ["disarm-button", "alarm-ack-all", "alarm-sound", "replay-play", "replay-step-back",
  "replay-step", "replay-scrub", "replay-speed", "replay-exit", "model-identify",
  "tuning-start", "tuning-cancel", "tuning-save-preset"];
/** Click-to-command instruments (SVG: the tooltip goes on their parent). */
const COMMAND_SURFACES = ["depth-gauge", "compass"];

// ---- disabled/title guard -----------------------------------------------------------------------

/** A guarded control: an HTML element, or an SVG instrument. */
/** @typedef {HTMLElement | SVGElement} Lockable */
/** An accessor property of a DOM prototype (`disabled`, `title`). */
/** @typedef {{get: (this: Element) => unknown, set: (this: Element, v: unknown) => void}} Accessor */
/**
 * @typedef {{dis: Accessor | null, tit: Accessor | null, wantDisabled: boolean, wantTitle: string | null,
 *   reason: string | null}} Guard
 */

/** @type {WeakMap<Lockable, Guard>} */
const guards = new WeakMap();

/**
 * The setter (and getter) of `prop` on the node's prototype chain, or null without one.
 * @param {Element} node
 * @param {string} prop
 * @returns {Accessor | null}
 */
function protoProp(node, prop) {
  for (let p = Object.getPrototypeOf(node); p; p = Object.getPrototypeOf(p)) {
    const d = Object.getOwnPropertyDescriptor(p, prop);
    if (d && d.set) return /** @type {Accessor} */ (d);
  }
  return null;
}

/**
 * @param {Lockable} node
 * @returns {Guard}
 */
function guard(node) {
  let g = guards.get(node);
  if (g) return g;
  const dis = protoProp(node, "disabled");
  const tit = node instanceof HTMLElement ? protoProp(node, "title") : null;
  /** @type {Guard} */
  const made = { dis, tit, wantDisabled: dis ? /** @type {boolean} */ (dis.get.call(node)) : false, wantTitle: node.getAttribute("title"), reason: null };
  g = made;
  if (dis) {
    Object.defineProperty(node, "disabled", {
      configurable: true,
      get: () => dis.get.call(node),
      set: (v) => { made.wantDisabled = !!v; dis.set.call(node, made.wantDisabled || made.reason !== null); },
    });
  }
  if (tit) {
    Object.defineProperty(node, "title", {
      configurable: true,
      get: () => tit.get.call(node),
      set: (v) => { made.wantTitle = String(v); if (made.reason === null) tit.set.call(node, made.wantTitle); },
    });
  }
  guards.set(node, made);
  return made;
}

/**
 * Disable `node` with `reason` as its tooltip, or (reason null) give back its own state.
 * @param {Lockable} node
 * @param {string | null} reason
 * @param {string} kind
 * @param {{titleOnly?: boolean}} [opts]
 */
function setLocked(node, reason, kind, { titleOnly = false } = {}) {
  const g = guard(node);
  if (g.reason === reason) return;
  g.reason = reason;
  if (reason !== null) {
    if (titleOnly) { /* tooltip only */ } else if (g.dis) g.dis.set.call(node, true);
    else node.setAttribute("aria-disabled", "true");
    if (g.tit) g.tit.set.call(node, reason);
    if (!titleOnly) node.dataset.locked = kind;
  } else {
    if (titleOnly) { /* tooltip only */ } else if (g.dis) g.dis.set.call(node, g.wantDisabled);
    else node.removeAttribute("aria-disabled");
    if (g.tit) {
      if (g.wantTitle === null) node.removeAttribute("title");
      else g.tit.set.call(node, g.wantTitle);
    }
    delete node.dataset.locked;
  }
}

// ---- the UI -------------------------------------------------------------------------------------

function buildStatusItems() {
  const badge = el("button", { class: "role-badge", id: "role-badge", type: "button", hidden: true, dataset: { role: "" } });
  $("status-sim")?.closest(".brand")?.after(badge);
  const holder = el("span", { class: "control-holder", id: "control-holder", dataset: { youHold: "false", known: "false" } },
    el("span", { class: "ch-dot" }), el("span", { class: "txt", text: "Control: —" }));
  const take = el("button", { class: "btn btn-sm btn-warn", id: "take-control", type: "button", hidden: true, title: "Take the control lease from the pilot who holds it" }, "Take control");
  const release = el("button", { class: "btn btn-sm btn-ghost", id: "release-control", type: "button", hidden: true, title: "Let go of the control lease so another pilot can fly" }, "Release");
  const group = el("div", { class: "sb-access", id: "status-access" }, holder, take, release);
  const anchor = $("dive-log-link") ?? $("help-button");
  if (anchor) anchor.before(group);
  else $("statusbar")?.append(group);
  return { badge, holder, take, release };
}

function buildLoginOverlay() {
  const token = el("input", { type: "password", id: "login-token", autocomplete: "off", spellcheck: "false", placeholder: "token or login URL", "aria-label": "Access token" });
  const name = el("input", { type: "text", id: "login-name", maxlength: NAME_MAX, autocomplete: "nickname", placeholder: "default: role-1a2b@address", "aria-label": "Your pilot name" });
  const overlay = el("div", { class: "overlay login-overlay", id: "login-overlay", role: "dialog", "aria-modal": "true", "aria-labelledby": "login-title", hidden: true },
    el("form", { class: "overlay-box login-box", id: "login-form", autocomplete: "off", novalidate: true },
      el("div", { class: "login-head" }, el("span", { class: "brand-mark" }), el("h2", { id: "login-title", text: "Sign in to the station" })),
      el("p", { class: "login-text", id: "login-text" }),
      el("label", { class: "login-field" }, el("span", { text: "Token" }), token),
      el("p", { class: "muted small login-hint", id: "login-token-hint", text: "gcs run prints a pilot login URL and an observer one; paste either, or just the token after ?token=." }),
      el("label", { class: "login-field" }, el("span", { text: "Your name" }), name),
      el("p", { class: "muted small login-hint", text: "Shown to the other pilots as the one holding control." }),
      el("div", { class: "form-error login-error", id: "login-error", role: "alert" }),
      el("div", { class: "dialog-actions" },
        el("button", { class: "btn btn-ghost", type: "button", id: "login-signout", hidden: true, title: "Forget the token in this tab" }, "Sign out"),
        el("span", { class: "spacer" }),
        el("button", { class: "btn btn-ghost", type: "button", id: "login-cancel", hidden: true }, "Cancel"),
        el("button", { class: "btn btn-primary", type: "submit", id: "login-submit" }, "Sign in"))));
  document.body.append(overlay);
  return { overlay, token, name };
}

function buildTakeDialog() {
  const dlg = el("dialog", { class: "dialog", id: "take-dialog" },
    el("form", { method: "dialog" },
      el("h2", { id: "take-dialog-title", text: "Take control?" }),
      el("p", { id: "take-dialog-text" }),
      el("div", { class: "dialog-actions" },
        el("button", { class: "btn btn-ghost", value: "cancel", id: "take-cancel" }, "Cancel"),
        el("button", { class: "btn btn-warn", value: "confirm", id: "take-confirm" }, "Take control"))));
  document.body.append(dlg);
  return dlg;
}

function buildNotice() {
  const take = el("button", { class: "btn btn-sm btn-warn", type: "button", id: "access-notice-take", hidden: true }, "Take control");
  const notice = el("div", { class: "access-notice", id: "access-notice", role: "status", hidden: true },
    el("span", { class: "an-tag" }), el("span", { class: "an-text" }), take);
  document.querySelector(".col-right")?.prepend(notice);
  return notice;
}

export class AccessUi {
  /**
   * @param {object} o
   * @param {import("./socket.js").StationSocket} o.socket
   * @param {{setBlocked:(reason:string|null)=>void}} o.pilot
   */
  constructor({ socket, pilot }) {
    this.socket = socket;
    this.pilot = pilot;
    this.sessionMode = false; // overlay opened from the badge (dismissible) vs. a token is needed
    this._busy = false;
    this._releasing = false;

    const s = buildStatusItems();
    this.badge = s.badge;
    this.holderEl = s.holder;
    this.takeBtn = s.take;
    this.releaseBtn = s.release;
    const lo = buildLoginOverlay();
    this.overlay = lo.overlay;
    this.tokenIn = lo.token;
    this.nameIn = lo.name;
    this.takeDialog = buildTakeDialog();
    this.notice = buildNotice();

    this.badge.addEventListener("click", () => this.openSession());
    this.takeBtn.addEventListener("click", () => this.askTake());
    $("access-notice-take").addEventListener("click", () => this.askTake());
    this.releaseBtn.addEventListener("click", () => this.release());
    this.takeDialog.addEventListener("close", () => {
      if (this.takeDialog.returnValue === "confirm") this.take();
    });
    $("login-form").addEventListener("submit", (e) => {
      e.preventDefault();
      this.submitLogin();
    });
    $("login-cancel").addEventListener("click", () => this.closeOverlay());
    $("login-signout").addEventListener("click", () => {
      this.sessionMode = false;
      auth.clearToken("signed out: paste a token to sign in again");
    });
    this.overlay.addEventListener("keydown", (e) => {
      if (e.key === "Escape" && this.sessionMode) this.closeOverlay();
      e.stopPropagation(); // typing here never flies the vehicle or opens help
    });
    // Locked instruments (SVG): their clicks never reach the set-point handlers.
    window.addEventListener("click", (e) => {
      const hit = e.target instanceof Element ? /** @type {Lockable | null} */ (e.target.closest("[data-locked]")) : null;
      if (hit && COMMAND_SURFACES.includes(hit.id)) {
        e.stopPropagation();
        e.preventDefault();
        toast(hit.dataset.lockReason || "Commands are disabled", "err", 3000);
      }
    }, { capture: true });

    auth.on((ev) => this._onAuth(ev));
    socket.on("state", () => this.render());
    socket.on("hello", () => this.render());
    socket.on("message", (m) => this._onMessage(m));
    this.render();
    if (auth.loginNeeded) this.showLogin(auth.loginReason);
  }

  // ---- state → DOM ------------------------------------------------------------------------------

  /** @param {import("./auth.js").AuthEvent} ev */
  _onAuth(ev) {
    if (ev.type === "login") {
      this.showLogin(ev.reason);
    } else if (ev.type === "control") {
      this._controlToast(ev);
    } else if (ev.type === "conflict") {
      this.refreshControl();
    }
    if (ev.type === "change") this.render();
  }

  /** @param {{transition: import("./auth.js").Transition, control: import("../types/wire").ControlState, source: string}} ev */
  _controlToast({ transition, control, source }) {
    if (transition === "lost") {
      const h = control.holder;
      const at = clockTime(h?.since);
      toast(`Control taken by ${h?.name || "another pilot"}${h?.via ? ` (${h.via})` : ""}${at ? ` at ${at}` : ""}: your commands are disabled until you take control back.`, "err", 8000);
    } else if (transition === "released") {
      toast(this._releasing ? "Control released: another pilot may take it." : "You no longer hold control.", this._releasing ? "ok" : "err", 5000);
    } else if (transition === "gained" && source !== "hello") {
      toast("You have control.", "ok", 3000);
    }
  }

  /** @param {import("../types/wire").OtherMessage} m */
  _onMessage(m) {
    const ctl = errorFor(m, "control");
    if (ctl) this.refreshControl();
    // someone tried to act as this dashboard with its public id: the station refused and says so
    if (m?.type === "command" && m.command === null && m.result === "refused") toast(`Station: ${m.detail}`, "err");
  }

  render() {
    const role = auth.role;
    const open = this.socket.state === "open";
    const ctrl = auth.control;
    const known = open && auth.controlKnown;

    // role badge
    this.badge.hidden = role === null;
    this.badge.dataset.role = role ?? "";
    this.badge.textContent = role === "observer" ? "OBSERVER" : role === "pilot" ? "PILOT" : "";
    this.badge.title = role === "observer"
      ? `Observer "${auth.name}": you see everything and command nothing. Click to change the name or the token.`
      : `Pilot "${auth.name}". Click to change the name or the token.`;
    document.body.dataset.role = role ?? "";

    // control holder
    const you = known && ctrl.you_hold;
    const h = ctrl.holder;
    this.holderEl.dataset.youHold = String(!!you);
    this.holderEl.dataset.known = String(known);
    this.holderEl.dataset.held = String(!!h);
    /** @type {HTMLElement} */ (this.holderEl.querySelector(".txt")).textContent = !known ? "Control: —" : you ? "Control: you" : h ? `Control: ${h.name || h.client_id}` : "Control: nobody";
    this.holderEl.title = !known ? "Who holds the control lease (known once connected)"
      : you ? `You hold control (${describeHolder(h)}); other pilots' commands are refused`
        : h ? `${describeHolder(h)} holds control${role === "pilot" ? "; Take control to fly" : ""}`
          : `Nobody holds control${role === "pilot" ? ": your first command takes it" : ""}`;
    this.takeBtn.hidden = !(known && role === "pilot" && !you);
    this.releaseBtn.hidden = !(known && role === "pilot" && you);
    this.takeBtn.disabled = this._busy;
    this.releaseBtn.disabled = this._busy;

    this.applyLock();
  }

  /** Disable (or give back) every command control; also called with each status (late controls). */
  applyLock() {
    const block = auth.block();
    const reason = block?.reason ?? null;
    const kind = block?.kind ?? "";
    document.body.classList.toggle("cmd-locked", !!block);
    document.body.dataset.lock = kind;
    for (const id of COMMAND_IDS) {
      const node = $(id);
      if (node) setLocked(node, reason, kind);
    }
    for (const id of OBSERVER_LOCKED_IDS) {
      const node = $(id);
      if (node) setLocked(node, kind === "observer" ? reason : null, kind);
    }
    for (const id of COMMAND_SURFACES) {
      const node = $(id);
      if (!node) continue;
      setLocked(node, reason, kind);
      if (reason) node.dataset.lockReason = reason;
      else delete node.dataset.lockReason;
      if (node.parentElement) setLocked(node.parentElement, reason, kind, { titleOnly: true });
    }
    this.pilot.setBlocked(reason);

    const n = this.notice;
    n.hidden = !block;
    n.dataset.kind = kind;
    if (block) {
      const h = auth.control.holder;
      /** @type {HTMLElement} */ (n.querySelector(".an-tag")).textContent = kind === "observer" ? "OBSERVER" : "NO CONTROL";
      /** @type {HTMLElement} */ (n.querySelector(".an-text")).textContent = kind === "observer"
        ? "View only: this token sees everything and commands nothing."
        : `${describeHolder(h)} holds control. Your commands are disabled.`;
      $("access-notice-take").hidden = kind !== "control";
      /** @type {HTMLButtonElement} */ ($("access-notice-take")).disabled = this._busy;
    }
  }

  // ---- control lease ----------------------------------------------------------------------------

  async refreshControl() {
    if (auth.loginNeeded) return;
    try {
      auth.onControl(await api.control(), "rest");
    } catch { /* the websocket will tell */ }
  }

  askTake() {
    const h = auth.control.holder;
    $("take-dialog-text").textContent = h
      ? `${describeHolder(h)} holds control. Taking over refuses their commands at once; they are told. Take control as "${auth.name}"?`
      : `Nobody holds control. Take it as "${auth.name}"?`;
    this.takeDialog.returnValue = "";
    this.takeDialog.showModal();
    $("take-cancel").focus();
  }

  async take() {
    this._busy = true;
    this.render();
    try {
      auth.onControl(await api.takeControl(auth.name), "take");
    } catch (e) {
      toast(`Could not take control: ${e.message}`, "err");
    } finally {
      this._busy = false;
      this.render();
    }
  }

  async release() {
    this._busy = true;
    this._releasing = true;
    this.render();
    try {
      auth.onControl(await api.releaseControl(), "release");
    } catch (e) {
      toast(`Could not release control: ${e.message}`, "err");
    } finally {
      this._busy = false;
      this._releasing = false;
      this.render();
    }
  }

  // ---- login overlay ----------------------------------------------------------------------------

  /** @param {unknown} reason */
  showLogin(reason) {
    this.sessionMode = false;
    const text = $("login-text");
    const r = String(reason || "");
    const kind = auth.loginKind;
    text.textContent = kind === "lockout"
      ? "The station is refusing this address for a while after too many wrong tokens. Wait, then sign in again (leave the token empty to retry the current one)."
      : kind === "refused"
        ? "The station did not accept the token of this tab. Paste a valid token to go on."
        : "This station needs an access token. Open the login URL that gcs run printed, or paste the token here.";
    $("login-error").textContent = kind !== "none" && r ? r : "";
    this._openOverlay();
  }

  /** From the role badge: change the pilot label or the token (dismissible). */
  openSession() {
    this.sessionMode = true;
    $("login-text").textContent = `Signed in as ${auth.role ?? "?"} "${auth.name}". Leave the token empty to keep the current one.`;
    $("login-error").textContent = "";
    this._openOverlay();
  }

  _openOverlay() {
    $("login-cancel").hidden = !this.sessionMode;
    $("login-signout").hidden = !this.sessionMode;
    $("login-title").textContent = this.sessionMode ? "Session" : "Sign in to the station";
    $("login-submit").textContent = this.sessionMode ? "Apply" : "Sign in";
    this.tokenIn.value = "";
    this.tokenIn.placeholder = auth.token ? "keep the current token" : "token or login URL";
    this.nameIn.value = auth.name;
    this.overlay.hidden = false;
    document.body.classList.add("login-open");
    setTimeout(() => (this.sessionMode ? this.nameIn : this.tokenIn).focus(), 0);
  }

  closeOverlay() {
    this.overlay.hidden = true;
    document.body.classList.remove("login-open");
  }

  async submitLogin() {
    const err = $("login-error");
    const submit = /** @type {HTMLButtonElement} */ ($("login-submit"));
    const typed = tokenFromInput(this.tokenIn.value);
    const token = typed ?? auth.token;
    if (!token) {
      err.textContent = "Paste the token (or the whole login URL) first.";
      this.tokenIn.focus();
      return;
    }
    const sameToken = token === auth.token && !auth.loginNeeded;
    submit.disabled = true;
    err.textContent = "";
    try {
      if (!sameToken) {
        const r = await probeToken(token);
        if (!r.ok) {
          err.textContent = r.status === 401 ? `The station refused this token (${r.message}).`
            : r.status === 429 ? r.message
              : r.status === 0 ? r.message : `The station answered ${r.status}: ${r.message}`;
          this.tokenIn.select();
          return;
        }
      }
      const nameChanged = this.nameIn.value.trim() !== "" && this.nameIn.value.trim() !== auth.name;
      if (sameToken) {
        auth.setName(this.nameIn.value); // reconnects under the new label when it changed
      } else {
        auth.setName(this.nameIn.value, { quiet: true });
        auth.setToken(token); // reconnects and reloads
      }
      this.closeOverlay();
      if (!sameToken) toast("Signed in.", "ok", 2500);
      else if (nameChanged) toast(`Now shown to other pilots as "${auth.name}".`, "ok", 3000);
    } finally {
      submit.disabled = false;
    }
  }
}
