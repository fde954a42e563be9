// @ts-check
// Dashboard entry point: wires the station connection to the instruments, charts and tools.

import { api } from "./api.js";
import { auth, errorFor } from "./auth.js";
import { AccessUi } from "./access.js";
import { $, fmt, setText, toast as showToast } from "./dom.js";
import { fmtHeading } from "./format.js";
import { shownSample } from "./acting.js";
import { StationSocket } from "./socket.js";
import { TelemetryStore } from "./telemetry.js";
import { Charts } from "./charts.js";
import { AttitudeIndicator, Compass, DepthGauge } from "./gauges.js";
import { GainsPanel } from "./gains.js";
import { TrajectoryPanel } from "./trajectory.js";
import { loadSchema } from "./schema.js";
import { PilotInput } from "./pilot_input.js";
import { DisturbancePanel } from "./disturbance.js";
import { StatusBar } from "./status_bar.js";
import { FlightControls } from "./flight.js";
import { Viewer } from "./viewer.js";
import { MavlinkVehicle } from "./vehicle_mavlink.js";
import { Workbench } from "./workbench.js";

/** @typedef {import("../types/wire").Status} Status */
/** @typedef {import("../types/wire").Sample} Sample */

const STALE_MS = 1000;
const HIDDEN_RATE_HZ = 2;

const store = new TelemetryStore();
const socket = new StationSocket();
const statusBar = new StatusBar();
const mavlinkVehicle = new MavlinkVehicle();
const viewer = new Viewer();
const gains = new GainsPanel();
const trajectory = new TrajectoryPanel();
const disturbance = new DisturbancePanel();
const pilot = new PilotInput(socket);
const charts = new Charts(store);
/** @type {Status | null} */
let status = null;

const flight = new FlightControls((st) => applyStatus(st));
const depthGauge = new DepthGauge(/** @type {SVGSVGElement} */ (/** @type {unknown} */ ($("depth-gauge"))), (d) => flight.setSetpoint({ depth_m: d }));
const compass = new Compass(/** @type {SVGSVGElement} */ (/** @type {unknown} */ ($("compass"))), (h) => flight.setSetpoint({ yaw_deg: h }));
const attitude = new AttitudeIndicator(/** @type {SVGSVGElement} */ (/** @type {unknown} */ ($("attitude"))));
// Login overlay, role badge, control lease; disables the command controls when they may not be used.
const access = new AccessUi({ socket, pilot });
// The research tabs open across the window beside a strip with DISARM (js/workbench.js).
const workbench = new Workbench(() => { window.gcs.safety?.disarm("strip"); });

// Debug/test handle (read-only use): window.gcs.store, window.gcs.socket, ...
window.gcs = { store, socket, charts, gains, trajectory, pilot, disturbance, flight, auth, access, get status() { return status; } };

// ---- status -----------------------------------------------------------------------------------

/** @param {Status | null | undefined} st */
function applyStatus(st) {
  if (!st || typeof st !== "object") return;
  status = st;
  statusBar.render(st);
  mavlinkVehicle.render(st);
  flight.setArmed(!!st.armed);
  flight.setModes(st.modes);
  const maxD = Number(st.max_depth_m);
  if (maxD > 0) {
    depthGauge.setMaxDepth(maxD);
    trajectory.setMaxDepth(maxD);
    // the deepest target the station takes: its limit, and above a known floor
    const deepest = Number(st.deepest_target_m) > 0 ? Number(st.deepest_target_m) : maxD;
    flight.maxDepth = deepest;
    flight.floorDepth = Number(st.floor_depth_m) > 0 ? Number(st.floor_depth_m) : null;
    /** @type {HTMLInputElement} */ ($("setpoint-depth")).max = String(deepest);
  }
  depthGauge.setFloorDepth(Number(st.floor_depth_m));
  if (Number(st.time_scale) > 0) trajectory.timeScale = Number(st.time_scale);
  const sim = !!st.simulated;
  $("tab-disturbance").hidden = !sim;
  disturbance.setSimulated(sim);
  if (!sim && !$("panel-disturbance").hidden) selectTab("gains");
  viewer.setPort(st.viser_port === null || st.viser_port === undefined ? null : Number(st.viser_port));
  // status.control mirrors the lease; while the websocket is up its `control` messages are newer.
  if (st.control && socket.state !== "open") auth.onControl(st.control, "status");
  access.applyLock();
}

// ---- telemetry --------------------------------------------------------------------------------

let instrumentsDirty = false;
/** @param {Sample} s */
function onSample(s) {
  if (!s.replay) { // a replayed sample's armed state is the recording's (js/safety.js shows it)
    flight.setArmed(!!s.armed);
    statusBar.setArmed(!!s.armed);
  }
  workbench.readouts(s);
  if (!instrumentsDirty) {
    instrumentsDirty = true;
    requestAnimationFrame(drawInstruments);
  }
}

function drawInstruments() {
  instrumentsDirty = false;
  // references and errors of an axis whose loop does not act are null (js/acting.js)
  const s = shownSample(store.latest);
  if (!s) return;
  // a field the vehicle did not measure is null: the instruments take NaN for "unknown"
  depthGauge.update(s.depth_m ?? NaN, s.depth_ref_m ?? NaN);
  compass.update(s.yaw_deg ?? NaN, s.yaw_ref_deg ?? NaN, s.yaw_rate_dps ?? NaN);
  attitude.update(s.roll_deg ?? NaN, s.pitch_deg ?? NaN);
  setText($("depth-readout"), `${fmt(s.depth_m, 3)} m`);
  setText($("heading-readout"), fmtHeading(s.yaw_deg));
  setText($("attitude-readout"), `roll ${fmt(s.roll_deg, 1)}°  pitch ${fmt(s.pitch_deg, 1)}°`);
  statusBar.setTime(s.t);
  flight.updateTargets(s);
  flight.setModes({ auto_depth: s.auto_depth, auto_heading: s.auto_heading });
  gains.updateLive(s);
  document.body.classList.toggle("saturated", !!s.saturated);
}

store.onSample(onSample);
socket.on("telemetry", (s) => store.push(s));
socket.on("status", applyStatus);
// After every (re)connect, once the hello has given this page its REST identity: every panel
// re-reads what it shows, so nothing missed while the socket was down stays on screen.
socket.on("hello", () => refreshAll());
const lastErrorToast = new Map();
socket.on("message", (m) => {
  if (m?.type !== "error") return;
  const text = Array.isArray(m.detail) ? m.detail.map((d) => d.msg ?? JSON.stringify(d)).join("; ") : String(m.detail ?? "error");
  console.warn("station:", text);
  // One toast per kind every few seconds: a refused input arrives 20 times a second.
  const kind = errorFor(m, "control") ? "control" : errorFor(m, "rate") ? "rate" : text;
  // An input that crossed the lease moving: the "control taken" toast already says it all.
  if (kind === "control" && !auth.canCommand()) return;
  const now = performance.now();
  if (now - (lastErrorToast.get(kind) ?? -Infinity) < 4000) return;
  lastErrorToast.set(kind, now);
  showToast(`Station: ${text}`, "err");
});

// A new token or pilot label: connect again under it (and reload everything for a new token).
auth.on((ev) => {
  if (ev.type === "token") {
    socket.restart();
    refreshAll();
  } else if (ev.type === "name") {
    socket.restart();
  } else if (ev.type === "login") {
    socket.pauseForLogin();
  }
});


// ---- connection state -------------------------------------------------------------------------

/** @type {ReturnType<typeof setInterval> | 0} */
let bannerTimer = 0;
socket.on("state", ({ state, attempt, retryAt, login }) => {
  const banner = $("ws-banner");
  document.body.classList.toggle("disconnected", state !== "open");
  clearInterval(bannerTimer);
  if (login) {
    // Not a lost connection: no token yet (the login overlay asks for one).
    banner.hidden = true;
    statusBar.renderSocket("closed", "waiting for an access token");
    return;
  }
  if (state === "open") {
    banner.hidden = true;
    statusBar.renderSocket("open", socket.url);
    return; // the panels re-read their state on the hello that follows (the REST identity is in it)
  }
  statusBar.renderSocket(state, `${socket.url} (attempt ${attempt})`);
  if (state === "closed") {
    banner.hidden = false;
    const tickBanner = () => {
      const secs = Math.max(0, (retryAt - performance.now()) / 1000);
      $("ws-banner-detail").textContent = `reconnecting in ${secs.toFixed(1)} s (attempt ${attempt})`;
    };
    tickBanner();
    bannerTimer = setInterval(tickBanner, 200);
  } else if (!banner.hidden) {
    $("ws-banner-detail").textContent = `reconnecting… (attempt ${attempt})`;
  }
});
$("ws-banner").addEventListener("click", () => socket.retryNow());

setInterval(() => {
  // a paused replay sends no samples, and nothing is stale: say "paused"
  const rp = window.gcs.replay;
  const paused = !!rp?.active && !rp.state?.playing && socket.state === "open";
  const stale = !paused && (socket.state === "open" ? store.age() > STALE_MS : !!store.latest);
  statusBar.setStale(stale, paused);
  document.body.classList.toggle("stale", stale);
}, 250);

document.addEventListener("visibilitychange", () => {
  // Fewer samples while nobody is looking; the full rate once the tab is back.
  socket.setRate(document.hidden ? HIDDEN_RATE_HZ : Number(status?.loop?.rate_hz) || 20);
});

// ---- REST refreshes ---------------------------------------------------------------------------

async function refreshAll() {
  if (auth.loginNeeded) return;
  try { applyStatus(await api.status()); } catch { /* the websocket will tell us */ }
  if (auth.loginNeeded) return; // refused meanwhile: the panels would only show "not signed in"
  try { store.push(await api.telemetry()); } catch { /* none yet */ }
  gains.load(); // the station's schema (gain ranges, units, presets) first, then the gains
  loadSchema().then((schema) => trajectory.applySchema(schema), () => { /* the gains panel says why */ });
  trajectory.poll();
  if (status?.simulated) disturbance.load();
}

// Status by REST while the websocket is down (it pushes status ~1 Hz when up).
setInterval(async () => {
  if (socket.state === "open" || auth.loginNeeded) return;
  try {
    applyStatus(await api.status());
  } catch {
    statusBar.unreachable();
  }
}, 2000);

let trajPollBusy = false;
setInterval(async () => {
  if (trajPollBusy || document.hidden || auth.loginNeeded) return;
  const active = trajectory.active?.active;
  const now = performance.now();
  if (!active && now - (trajectory.fetchedAt || 0) < 2000) return;
  trajPollBusy = true;
  await trajectory.poll();
  trajPollBusy = false;
}, 500);
setInterval(() => trajectory.tick(), 100);
setInterval(() => { if (!document.hidden && !auth.loginNeeded) gains.poll(); }, 5000);

// ---- UI plumbing ------------------------------------------------------------------------------

/** @param {string} name */
function selectTab(name) {
  workbench.show(name);
  for (const t of ["gains", "trajectory", "disturbance"]) {
    $(`tab-${t}`).setAttribute("aria-selected", String(t === name));
    $(`panel-${t}`).hidden = t !== name;
  }
}
for (const t of ["gains", "trajectory", "disturbance"]) $(`tab-${t}`).addEventListener("click", () => selectTab(t));

$("chart-window").addEventListener("change", (e) => charts.setWindow(/** @type {HTMLSelectElement} */ (e.target).value));
charts.setWindow(/** @type {HTMLSelectElement} */ ($("chart-window")).value);
$("chart-pause").addEventListener("click", () => {
  const p = !charts.paused;
  charts.setPaused(p);
  $("chart-pause").setAttribute("aria-pressed", String(p));
  $("chart-pause").textContent = p ? "Resume" : "Pause";
});
$("depth-range").addEventListener("change", (e) => depthGauge.setRangeMode(/** @type {HTMLSelectElement} */ (e.target).value));

// The alarm history opens over what is below the panel (css/layout.css: the panel never grows):
// a press anywhere else closes it, so it does not stay over the tab bar.
document.addEventListener("pointerdown", (e) => {
  const box = /** @type {HTMLDetailsElement | null} */ (document.querySelector(".alarm-history-box[open]"));
  const over = box && getComputedStyle($("alarm-history")).position === "absolute"; // not in the workbench's strip
  if (over && !box.contains(/** @type {Node} */ (e.target))) box.open = false;
});

const help = $("help-overlay");
const toggleHelp = (show = help.hidden) => { help.hidden = !show; };
$("help-button").addEventListener("click", () => toggleHelp(true));
$("help-close").addEventListener("click", () => toggleHelp(false));
help.addEventListener("click", (e) => { if (e.target === help) toggleHelp(false); });
window.addEventListener("keydown", (e) => {
  // the window, the document or an element (an input has a type)
  const target = /** @type {Partial<HTMLInputElement> | null} */ (e.target);
  const tag = target?.tagName;
  const typing = tag === "INPUT" && !["checkbox", "radio", "range", "button"].includes(/** @type {string} */ (target?.type)) || tag === "TEXTAREA" || tag === "SELECT";
  if (e.key === "Escape" && !help.hidden) { toggleHelp(false); return; }
  if (typing || e.ctrlKey || e.metaKey || e.altKey) return;
  if (e.key === "h" || e.key === "H" || e.key === "?") toggleHelp();
});

socket.connect();
refreshAll();
