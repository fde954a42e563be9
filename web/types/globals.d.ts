// The page's globals: main.js's debug and test handle `window.gcs`, which the modules loaded after
// it (replay.js, tuning.js, safety.js, mission.js, model.js) find and add themselves to.

import type { TelemetryStore } from "../js/telemetry.js";
import type { StationSocket } from "../js/socket.js";
import type { Charts } from "../js/charts.js";
import type { GainsPanel } from "../js/gains.js";
import type { TrajectoryPanel } from "../js/trajectory.js";
import type { PilotInput } from "../js/pilot_input.js";
import type { DisturbancePanel } from "../js/disturbance.js";
import type { FlightControls } from "../js/flight.js";
import type { AuthState } from "../js/auth.js";
import type { AccessUi } from "../js/access.js";
import type { ReplayUi } from "../js/replay.js";
import type { TuningPanel } from "../js/tuning.js";
import type { DisarmAlways } from "../js/safety.js";
import type { AlarmPanel } from "../js/alarm_panel.js";
import type { ModelPanel } from "../js/model.js";
import type { DiveLog, LiveDisarm } from "../js/dives.js";
import type { Status } from "./wire";

export interface GcsHandle {
  store: TelemetryStore;
  socket: StationSocket;
  charts: Charts;
  gains: GainsPanel;
  trajectory: TrajectoryPanel;
  pilot: PilotInput;
  disturbance: DisturbancePanel;
  flight: FlightControls;
  auth: AuthState;
  access: AccessUi;
  readonly status: Status | null;
  // added by the modules loaded after main.js
  replay?: ReplayUi;
  tuning?: TuningPanel;
  safety?: DisarmAlways;
  alarms?: AlarmPanel;
  model?: ModelPanel;
}

declare global {
  interface Window {
    /** main.js's handle (absent on dives.html) */
    gcs: GcsHandle;
    /** dives.html's list and DISARM (test handles) */
    diveLog?: DiveLog;
    liveDisarm?: LiveDisarm;
    /** Web Audio under its old prefixed name (older Safari) */
    webkitAudioContext?: typeof AudioContext;
  }
}
