// What crosses the wire between the station and the dashboard, as the dashboard reads it.
//
// Generated from the station (do not edit, `npm run types`):
//   api.d.ts        the OpenAPI document (web/types/openapi.json): paths, and the request bodies
//                   as components["schemas"] (GainsIn, SetpointIn, TrajectoryIn, ...)
//   telemetry.d.ts  the telemetry sample's JSON Schema (web/types/telemetry.json)
//
// Hand-written here: the response bodies. The station's handlers return plain dicts, so its
// OpenAPI document gives every response as `{}` (unknown); these types name the fields the
// dashboard reads, as the station's Python builds them (the module named at each type). Fields
// the dashboard treats as possibly missing are optional. A request body is always the
// generated type.

import type { components } from "./api";
import type { components as telemetry } from "./telemetry";

type Schemas = components["schemas"];

// ---- request bodies (generated) ------------------------------------------------------------------

export type GainsIn = Schemas["GainsIn"];
export type SetpointIn = Schemas["SetpointIn"];
export type ModesIn = Schemas["ModesIn"];
export type TrajectoryIn = Schemas["TrajectoryIn"];
export type DisturbanceIn = Schemas["DisturbanceIn"];
export type ReplayIn = Schemas["ReplayIn"];
export type ReplayControlIn = Schemas["ReplayControlIn"];
export type SimulateIn = Schemas["SimulateIn"];
export type GuidedIn = Schemas["GuidedIn"];
export type GuidedActionIn = Schemas["GuidedActionIn"];
export type IdentificationIn = Schemas["IdentificationIn"];
export type ModelIn = Schemas["ModelIn"];
export type PresetBodyIn = Schemas["PresetBodyIn"];
export type VehicleModeIn = Schemas["VehicleModeIn"];
export type AckIn = Schemas["AckIn"];
export type TakeIn = Schemas["TakeIn"];

// ---- telemetry (generated) -----------------------------------------------------------------------

/** One control tick (gcs/shared/telemetry.py), as GET /telemetry and the websocket send it. */
export type Telemetry = telemetry["schemas"]["Telemetry"];

/** What a replayed sample adds (gcs/recording/replay.py, _show). */
export interface ReplayInfo {
  recording: string;
  time_s: number;
  duration_s: number;
  playing: boolean;
  speed: number;
  error: string | null;
  notice: string | null;
}

/** A sample as the dashboard receives it: live, or replayed (with `replay`). */
export type Sample = Telemetry & { replay?: ReplayInfo };

// ---- gains, set-point, modes, trajectory (gcs/server/api/app.py) ---------------------------------

/** One axis's gains as the station answers them (AxisGains.to_json, gcs/control/gains.py): the
 *  fields of the request body, all of them present; null d means infinity. */
export type AxisGains = Required<GainsIn>;
/** GET /gains, PUT /gains/{axis}, POST /gains/preset; a preset of GET /schema. */
export type GainSet = {
  depth: AxisGains;
  yaw: AxisGains;
};
/** GET /modes, PUT /modes, status.modes. */
export interface Modes {
  auto_depth: boolean;
  auto_heading: boolean;
}
/** GET /setpoint, PUT /setpoint. */
export interface Setpoint {
  depth_m: number;
  yaw_deg: number;
}
/** [t_s, value] rows of a trajectory axis. */
export type Waypoints = [number, number][];
/** GET /trajectory, POST /trajectory, DELETE /trajectory (Station.trajectory). */
export interface TrajectoryState {
  active: boolean;
  elapsed_s: number;
  duration_s: number;
  depth_m: Waypoints | null;
  yaw_deg: Waypoints | null;
  /** the vehicle time each axis's trajectory started at */
  started_t?: { depth_m?: number; yaw_deg?: number };
}
/** GET /sim/disturbance, POST /sim/disturbance (the simulator's environment). */
export interface Disturbance {
  buoyancy_n: number;
  damping_scale: { [axis: string]: number };
  current_mps: [number, number, number];
}

// ---- access (gcs/server/auth.py, gcs/server/station.py) ------------------------------------------

/** Who holds the control lease (Holder.to_json). */
export interface Holder {
  client_id: string | null;
  name: string | null;
  via: string | null;
  /** wall time (s since the epoch) */
  since: number | null;
  /** its websocket dropped: the lease waits for it a few seconds (gcs.server.auth.ControlLease) */
  away?: boolean;
}
/** GET /control, POST /control/take|release, a websocket `control` message. */
export interface ControlState {
  holder: Holder | null;
  you_hold: boolean;
}
export type Role = "pilot" | "observer";

// ---- status (Station.status, gcs/server/station.py) ----------------------------------------------

export interface StatusLoop {
  ticks?: number;
  window_ticks?: number;
  rate_hz?: number;
  jitter_p50_ms?: number;
  jitter_p99_ms?: number;
  jitter_max_ms?: number;
  tick_p50_ms?: number;
  tick_p99_ms?: number;
  overruns?: number;
  missed_deadlines?: number;
}
/** An active alarm (gcs/shared/alarms.py, Alarm.to_json). */
export interface Alarm {
  code: string;
  severity: "critical" | "warning" | "info" | string;
  message: string;
}
/** status.link: every link has kind and ok; a MAVLink vehicle's link says more. */
export interface StatusLink {
  kind?: string;
  ok?: boolean;
  problem?: string;
  // MAVLink (gcs/link/mavlink)
  firmware?: string | null;
  frame?: string | null;
  mode?: string | null;
  vehicle_armed?: boolean;
  system_id?: number | null;
  url?: string;
  parser?: { errors?: number };
  other_systems?: { [id: string]: unknown };
  params?: { [name: string]: number | undefined };
  authority?: {
    pilot_gain?: number | null;
    gain_source?: string | null;
    thr_gain?: number | null;
    input_hold?: boolean;
    roll_pitch?: boolean;
  };
  holds?: { depth?: string; heading?: string };
}
/** GET /status, POST /arm (with `warnings`), POST /disarm, the websocket's `status` message. */
export interface Status {
  /** null while the control process is gone (nothing is known) */
  armed?: boolean | null;
  modes?: Modes;
  link?: StatusLink;
  t?: number;
  time_scale?: number;
  max_depth_m?: number;
  floor_depth_m?: number | null;
  /** the deepest depth target the station takes: its limit, and the floor less a margin */
  deepest_target_m?: number;
  simulated?: boolean;
  loop?: StatusLoop;
  control?: { holder: Holder | null };
  alarms?: Alarm[];
  alarm_panel?: PanelAlarm[];
  vehicle?: string;
  viser_port?: number | null;
  foxglove?: { port: number | null; problem: string | null } | null;
  mode?: "live" | "replay";
  replay?: ReplayState | null;
  mission?: MissionBrief | null;
  /** the dive recorder (gcs/recording) */
  recording?: { active?: unknown; ok?: boolean; error?: string | null; folder?: string };
  /** POST /arm only: what the pilot must know (the dive not recorded) */
  warnings?: string[];
}

// ---- the websocket /api/v1/ws (gcs/server/api/ws.py, gcs/server/station.py) ---------------------

/** One refusal of a 422 or a websocket error (gcs/server/api/errors.py, problem). */
export interface Problem {
  field?: string;
  value?: unknown;
  msg?: string;
  loc?: (string | number)[];
}
export interface HelloMessage {
  type: "hello";
  client_id: string;
  client_secret: string;
  role: Role;
  name: string;
  control: ControlState;
}
export type ControlMessage = { type: "control" } & ControlState;
export interface TelemetryMessage {
  type: "telemetry";
  mode?: "replay";
  data: Sample;
}
export interface StatusMessage {
  type: "status";
  data: Status;
}
export interface ErrorMessage {
  type: "error";
  detail: Problem[] | string;
}
/** A command another client's REST call made as this one, or refused (Station, command echo). */
export interface CommandMessage {
  type: "command";
  via: string;
  command: string | null;
  result: string;
  detail?: string;
}
export type ServerMessage = HelloMessage | ControlMessage | TelemetryMessage | StatusMessage | ErrorMessage | CommandMessage;
/** What the socket hands its `message` listeners: any message it does not route itself. */
export type OtherMessage = ErrorMessage | CommandMessage | TuningMessage;

/** What the dashboard sends: a telemetry rate request, or pilot input (gcs/server/api/ws.py). */
export type ClientMessage =
  | { type: "rate"; hz: number }
  | { type: "input"; surge: number; sway: number; heave: number; yaw: number };

// ---- GET /schema (gcs/server/api/schema.py, schema_document) -------------------------------------

/** One gain field of an axis: JSON Schema range keywords, the station's wording of the range,
 *  unit, description and default. */
export interface GainFieldSpec {
  type: "number" | ["number", "null"] | string | string[];
  minimum?: number;
  exclusiveMinimum?: number;
  maximum?: number;
  exclusiveMaximum?: number;
  allowed?: string;
  null_means?: "infinity";
  description?: string;
  required?: boolean;
  default?: number | null;
  term?: "p" | "d" | "i";
  unit?: string;
}
export interface GainTermSchema {
  h: string;
  h_unit: string;
  u_unit: string;
}
export interface GainAxisSchema {
  units: { error: string; rate: string; output: string };
  terms: { p: GainTermSchema; d: GainTermSchema };
  fields: { [field: string]: GainFieldSpec };
}
export interface SchemaDocument {
  schema_version: number;
  gains: {
    fields: string[];
    axes: { depth: GainAxisSchema; yaw: GainAxisSchema };
    presets: { [name: string]: GainSet };
  };
  trajectory: {
    time_unit: string;
    axes: { [field: string]: { unit: string; description: string } };
    paper_reference: { depth_m: Waypoints; yaw_deg: Waypoints };
  };
  telemetry: { fields: { [name: string]: { unit: string; type: string; description: string; length?: number } } };
  control_rate_hz: { minimum: number; maximum: number; default: number };
}

// ---- a MAVLink vehicle (gcs/server/api/vehicle.py, gcs/link/mavlink/link.py) ---------------------

/** POST /vehicle/authority: what was written and pressed to bring the pilot gain to 1. */
export interface AuthorityPlan {
  writes: { [param: string]: number };
  button: number | null;
  presses: number;
}

// ---- alarms and events (gcs/server/alarm_log.py, gcs/server/api/alarms.py, gcs/shared/bus.py) ---

/** An alarm on the panel (PanelEntry.to_json): status.alarm_panel, GET /alarms `panel`. */
export interface PanelAlarm {
  code: string;
  severity: string;
  message: string;
  /** wall time (s since the epoch) it was raised */
  since: number;
  /** vehicle time (s) it was raised */
  t: number;
  active: boolean;
  acknowledged: boolean;
  /** wall time and vehicle time it cleared */
  cleared_at: number | null;
  cleared_t: number | null;
  acknowledged_by: string | null;
  needs_ack: boolean;
}
/** An entry of the alarm history: raised, cleared or acknowledged. */
export interface AlarmHistoryEntry {
  id: number;
  kind: "alarm";
  what: string;
  code: string;
  severity: string;
  message: string;
  wall_time: number;
  /** vehicle time (s) */
  t: number;
  by?: string | null;
}
/** GET /alarms. */
export interface AlarmsAnswer {
  panel: PanelAlarm[];
  history: AlarmHistoryEntry[];
}
/** POST /alarms/ack. */
export interface AckAnswer {
  acknowledged: string[];
  panel: PanelAlarm[];
}
/** GET /events: a failsafe, link or station event (Event.to_json). */
export interface StationEvent {
  id: number;
  code: string;
  severity: string;
  message: string;
  t: number;
  station_time: number;
  wall_time: number;
}

// ---- replay (gcs/recording/replay.py, gcs/server/api/replay.py) ----------------------------------

/** A replay session (ReplaySession.state): status.replay, GET /replay `replay`. */
export interface ReplayState {
  recording: string;
  file?: string;
  playing: boolean;
  speed: number;
  time_s: number;
  duration_s: number;
  t?: number | null;
  seq?: number | null;
  samples?: number;
  ended?: boolean;
  replay_only?: boolean;
  speed_range?: [number, number];
  error: string | null;
  notice: string | null;
  damaged?: boolean;
}
/** GET /replay (with the sample shown), POST /replay, POST /replay/control. */
export type ReplayAnswer =
  | { mode: "live"; replay: null; sample?: null }
  | { mode: "replay"; replay: ReplayState; sample?: Telemetry | null };

// ---- missions (gcs/mission/runner.py, gcs/server/api/missions.py) --------------------------------

/** A mission file as the station read it (its own JSON Schema: GET /missions/schema). */
export interface MissionSpec {
  name: string;
  description?: string | null;
  [key: string]: unknown;
}
/** One step of a mission run. */
export interface MissionStep {
  index: number;
  type: string;
  label: string;
  state: string;
}
/** The step flying (MissionRun.step_progress). */
export interface MissionStepProgress {
  index: number;
  type: string;
  label: string;
  elapsed_s: number;
  duration_s: number | null;
  progress: number | null;
  remaining_s: number | null;
  timeout_s: number | null;
  timeout_left_s: number | null;
  settled_s?: number;
}
/** A mission run (MissionRun.to_json): GET /missions `current`, POST /missions, pause/resume/abort. */
export interface MissionRun {
  id: string;
  name: string;
  description?: string | null;
  state: string;
  active: boolean;
  outcome: string | null;
  reason: string | null;
  started_by?: string | null;
  step_index: number;
  step: MissionStepProgress | null;
  steps_done: number;
  steps_total: number;
  progress: number;
  time_left_s: number | null;
  steps: MissionStep[];
  mission: MissionSpec;
}
/** A past or flying run in brief (MissionRun.brief): status.mission, GET /missions `history`. */
export interface MissionBrief {
  id: string;
  name: string;
  state: string;
  step_index: number;
  steps_total: number;
  reason: string | null;
}
/** GET /missions. */
export interface MissionsAnswer {
  current: MissionRun | null;
  history: MissionBrief[];
}
/** POST /missions/check. */
export interface MissionCheck {
  ok: true;
  mission: MissionSpec;
  steps: string[];
}

// ---- recorded dives (gcs/recording/library.py, gcs/recording/summary.py) -------------------------

/** A mission flown during a dive, as the dive remembers it. */
export interface DiveMission {
  name: string;
  outcome: string | null;
  reason?: string | null;
}
/** A row of GET /recordings (newest first). */
export interface DiveRow {
  id: string;
  /** ISO 8601 */
  start: string | null;
  duration_s: number | null;
  max_depth_m: number | null;
  size_bytes: number;
  recovered: boolean;
  active: boolean;
  complete: boolean;
  vehicle: string | null;
  state: string;
  damage: string[];
  readable: boolean;
  missions: DiveMission[];
  /** armed at the surface for a moment: under 10 s, never below 0.1 m (gcs/recording/summary.py) */
  short?: boolean;
  /** the researcher's note, or null (gcs/recording/dive_notes.py) */
  note?: { text: string; updated: string | null; by: string | null } | null;
}
/** GET/PUT /recordings/{id}/note. */
export interface DiveNote {
  id: string;
  /** empty: no note */
  text: string;
  /** ISO 8601 */
  updated: string | null;
  by: string | null;
  /** the longest note, in code points */
  max_chars: number;
  /** this token may write it (pilots) */
  editable: boolean;
}
/** GET /recordings/{id}/ticket: a one-use download without the token (gcs/server/api/tickets.py). */
export interface DownloadTicket {
  url: string;
  recording: string;
  format: "csv" | "mcap";
  filename: string;
  expires_in_s: number;
}
/** GET /recordings/{id}: the row and what the file says of the dive. */
export interface DiveDetails extends DiveRow {
  metadata?: { vehicle?: string; [key: string]: unknown } | null;
  recovery?: { report?: string; original?: string | null } | null;
  summary?: {
    mean_depth_m?: number | null;
    rmse?: { depth_m?: number | null; yaw_deg?: number | null };
    int?: { depth?: { samples: number } | null; yaw?: { samples: number } | null };
    alarms?: { code: string; message: string }[];
  } | null;
}
/** GET /recordings/{id}/profile: the decimated depth profile. */
export interface DiveProfile {
  time_s: number[];
  depth_m: number[];
  max_depth_m: number[];
}

// ---- the vehicle model (gcs/server/api/identification.py, gcs/identify/report.py) ---------------

/** One parameter of the model in use (GET /model). */
export interface ModelParameter {
  unit: string;
  symbol: string;
  /** the vehicle file's value */
  file: number | null;
  /** the value in use */
  value: number | null;
  ci95: number[];
  source: string;
}
/** GET /model, PUT /model, DELETE /model: the nominal model the controller uses. */
export interface ModelState {
  origin: string;
  vehicle: string;
  overlay: { source?: string; [key: string]: unknown } | null;
  parameters: { [axis: string]: { [param: string]: ModelParameter } };
}
/** An identified parameter of a report. */
export interface IdentifiedParameter {
  value: number;
  ci95: [number, number];
  unit: string;
  symbol: string;
  nominal: number | null;
  verdict: string;
  trusted: boolean;
}
/** POST /recordings/{id}/identify: the report of `gcs identify` on a dive. */
export interface IdentifyReport {
  file: string;
  vehicle: string | null;
  duration_s: number;
  axes: { [axis: string]: { parameters: { [param: string]: IdentifiedParameter }; verdict: string; [key: string]: unknown } };
  errors: { [axis: string]: string };
  /** what PUT /model takes to use it for control */
  overlay?: { [key: string]: unknown };
}
/** GET /identification: the manoeuvre as the station follows it (gcs/identify/watch.py). */
export interface ManoeuvreState {
  state: "none" | "flying" | "completed" | "aborted" | "disarmed" | "lost";
  flying: boolean;
  axes?: string[];
  source?: string;
  started_t?: number;
  duration_s?: number;
  elapsed_s?: number;
  ended_t?: number | null;
  ended_by?: string | null;
  message?: string;
}
/** POST /identification: the manoeuvre flying. */
export interface IdentificationAnswer {
  plan: { axes: string[]; duration_s: number; depth_m: number; [key: string]: unknown };
  trajectory: TrajectoryState;
}

// ---- tuning (gcs/tuning/jobs.py, tune.py, study.py, guided.py, guided_procedure.py) --------------

/** A job spec as the dashboard builds it (the fields of gcs.tuning's TuneSpec / StudySpec; the
 *  station validates it: POST /tuning/jobs). */
export interface JobSpec {
  kind: "tune" | "study";
  axes?: string[];
  law?: string;
  scenario?: unknown;
  uncertainty?: string;
  n_trials?: number;
  n_vehicles?: number;
  seed?: number;
  objectives?: string[];
  robust?: string;
  quantile?: number;
  gains?: string | GainSet;
}
/** Statistics of a metric over the vehicles of a study. */
export interface MetricStats {
  mean: number;
  p5: number;
  p50: number;
  p95: number;
  worst: number;
}
/** One evaluated candidate of a tune: its params ("depth.b_p": value) and objective values. */
export interface TuneTrial {
  trial: number;
  params: { [param: string]: number | null };
  values: number[];
  objective: number;
  feasible: boolean;
}
export interface TuneResult {
  kind: "tune";
  status: string;
  /** TuneSpec.to_json(): the axes tuned, the base gains the params apply to, the scenario */
  spec: { axes: ("depth" | "yaw")[]; base: GainSet; scenario: { name: string; [key: string]: unknown }; [key: string]: unknown };
  history: TuneTrial[];
  convergence: [number, number][];
  front: { trial: number; istse: number; int: number }[] | null;
  [key: string]: unknown;
}
export interface StudyResult {
  kind: "study";
  status: string;
  runs: number;
  metrics: { [axis: string]: { [metric: string]: MetricStats } };
  pass: { fraction: number | null; [key: string]: unknown } | null;
  [key: string]: unknown;
}
/** A tuning job (Job.to_json): GET /tuning/jobs (without result), GET /tuning/jobs/{id}, the
 *  websocket's {"type": "tuning", "job"}. */
export interface TuningJob {
  id: string | number;
  kind: "tune" | "study";
  state: string;
  done: number;
  total: number;
  fraction: number;
  best: { objective: number; gains?: GainSet; trial?: number } | null;
  eta_s: number | null;
  error: string | null;
  convergence: [number, number][] | null;
  spec: unknown;
  result?: TuneResult | StudyResult | null;
}
/** POST /tuning/simulate: per gain set flown, the metrics' means and the response envelope. */
export interface SimulateAnswer {
  [name: string]: {
    metrics: { [axis: string]: { [metric: string]: number } };
    envelope: { t: number[]; [axis: string]: { ref: number[]; p50: number[]; [key: string]: number[] } | number[] } | null;
  };
}
/** What a guided step's response showed (Oscillation). */
export interface Oscillation {
  amplitude: number;
  period_s: number | null;
  half_cycles: number;
  decay_per_cycle: number | null;
  sustained: boolean;
  died_down: boolean;
  threshold: number;
}
export interface GuidedStep {
  index: number;
  phase: string;
  field: string | null;
  value: number | null;
  gains: AxisGains;
  target: number;
  oscillation: Oscillation;
  istse: number;
  outcome: string;
}
export interface GuidedProposal {
  phase: string;
  field: string | null;
  value: number | null;
  gains: AxisGains;
  why: string;
}
/** A guided tuning session (GuidedSession.to_json): GET/POST /tuning/guided, the websocket. */
export interface GuidedSession {
  axis: "depth" | "yaw";
  state: string;
  message: string;
  steps: GuidedStep[];
  proposal: GuidedProposal | null;
  detection: { threshold: number; unit: string; sustained_decay: number; min_cycles: number; died_half_cycles: number };
  live: { t: number; duration_s: number; error: number; value: number } | null;
  [key: string]: unknown;
}
/** The websocket's tuning news. */
export interface TuningMessage {
  type: "tuning";
  job?: TuningJob;
  guided?: GuidedSession;
}
