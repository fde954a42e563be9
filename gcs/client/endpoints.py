"""Every REST endpoint of API v1, written once for the sync and the async client.

Each method builds one request from the API's own request models (:mod:`gcs.server.api.bodies`,
:mod:`gcs.server.api.control`, :mod:`gcs.server.api.replay`, :mod:`gcs.mission.spec`), so a body the server
would refuse for its type is refused here before it is sent, and a field renamed on the server
breaks the client's tests rather than a user's script. The method returns ``self._call(...)``:
the sync client's ``_call`` performs the request and returns the decoded answer, the async
client's returns a coroutine for it. ``parse`` turns the JSON answer into what the method
promises (a :class:`gcs.shared.telemetry.TelemetrySample`, gains as :class:`GainsIn`...).
"""

from __future__ import annotations

import os
from pathlib import Path

from gcs.mission.spec import Mission
from gcs.server.api.bodies import (
    DisturbanceIn,
    GainsIn,
    GuidedActionIn,
    GuidedIn,
    IdentificationIn,
    ModelIn,
    ModesIn,
    PresetIn,
    SetpointIn,
    TrajectoryIn,
)
from gcs.server.api.control import TakeIn
from gcs.server.api.replay import ReplayControlIn, ReplayIn
from gcs.shared.telemetry import TelemetrySample

DEFAULT_URL = "http://127.0.0.1:8000"
API = "/api/v1"
#: How long :meth:`identify_recording` waits for its answer (wall seconds).
IDENTIFY_TIMEOUT_S = 120.0


def settings(url: str | None, token: str | None, *, token_option: str = "token=...") -> tuple[str, str]:
    """URL and token: the arguments, else ``GCS_URL`` and ``GCS_TOKEN``. ``token_option``: how
    the caller's user passes a token, named when there is none (a script's ``token=...``, a
    command line's ``--token TOKEN``)."""
    url = (url or os.environ.get("GCS_URL") or DEFAULT_URL).rstrip("/")
    token = token or os.environ.get("GCS_TOKEN")
    if not token:
        raise ValueError(f"no token: pass {token_option} or set GCS_TOKEN (gcs run prints the pilot token)")
    return url, token


def sample(data: dict) -> TelemetrySample:
    """A telemetry message's data as the station's own sample type (fields it does not know are
    ignored, so a newer station with more fields still works)."""
    from gcs.shared.telemetry import FIELDS

    d = {k: data[k] for k in FIELDS if k in data}
    d["thrust_n"] = tuple(d.get("thrust_n", ()))
    return TelemetrySample(**d)


def _gain_set(data: dict) -> dict[str, GainsIn]:
    return {axis: GainsIn.model_validate(g) for axis, g in data.items()}


def _body(model) -> dict:
    return model.model_dump(mode="json", exclude_none=True)


def mission_upload(mission) -> dict:
    """Keyword arguments of the request uploading ``mission``: a :class:`Mission`, a dict, or a
    path to a YAML/JSON file (sent as written, so the station reads the very file)."""
    if isinstance(mission, Mission):
        return {"json": mission.model_dump(mode="json", exclude_none=True)}
    if isinstance(mission, (str, Path)):
        p = Path(mission)
        kind = "application/json" if p.suffix == ".json" else "application/yaml"
        return {"content": p.read_bytes(), "headers": {"Content-Type": kind}}
    return {"json": mission}


def csv_rows(text: str) -> list[dict[str, float]]:
    """A dive's CSV as rows keyed by field name (the header's units dropped: ``t [s]`` -> ``t``)."""
    import csv
    import io

    reader = csv.reader(io.StringIO(text))
    header = [h.split(" [")[0] for h in next(reader)]
    return [{k: float(v) for k, v in zip(header, row, strict=True)} for row in reader]


class Endpoints:
    """The REST API, one method per endpoint (mixed into :class:`gcs.client.Station` and
    :class:`gcs.client.AsyncStation`)."""

    def _call(self, method: str, path: str, *, json=None, params=None, parse=None, content=None,
              headers=None, text: bool = False):  # pragma: no cover - each client defines it
        raise NotImplementedError

    # --- station ---------------------------------------------------------------------------
    def health(self):
        return self._call("GET", "/health")

    def status(self, window_ticks: int | None = None):
        return self._call("GET", "/status", params={"window_ticks": window_ticks} if window_ticks else None)

    def schema(self):
        """Gain ranges and units, presets, the paper's reference, telemetry fields."""
        return self._call("GET", "/schema")

    def events(self, after: int = 0):
        return self._call("GET", "/events", params={"after": after})

    def latest(self):
        """The latest telemetry sample (REST); :meth:`telemetry` streams them."""
        return self._call("GET", "/telemetry", parse=sample)

    # --- control lease -----------------------------------------------------------------------
    def control(self):
        return self._call("GET", "/control")

    def take_control(self, name: str | None = None):
        return self._call("POST", "/control/take", json=_body(TakeIn(name=name)))

    def release_control(self):
        return self._call("POST", "/control/release")

    # --- flight ------------------------------------------------------------------------------
    def arm(self):
        return self._call("POST", "/arm")

    def disarm(self):
        return self._call("POST", "/disarm")

    def modes(self):
        return self._call("GET", "/modes", parse=ModesIn.model_validate)

    def set_modes(self, auto_depth: bool | None = None, auto_heading: bool | None = None):
        """Engaging a mode holds the present depth or heading."""
        return self._call("PUT", "/modes", json=_body(ModesIn(auto_depth=auto_depth, auto_heading=auto_heading)),
                          parse=ModesIn.model_validate)

    def setpoint(self):
        return self._call("GET", "/setpoint", parse=SetpointIn.model_validate)

    def set_setpoint(self, depth_m: float | None = None, yaw_deg: float | None = None):
        return self._call("PUT", "/setpoint", json=_body(SetpointIn(depth_m=depth_m, yaw_deg=yaw_deg)),
                          parse=SetpointIn.model_validate)

    def trajectory(self):
        """The trajectory in effect and its progress."""
        return self._call("GET", "/trajectory")

    def set_trajectory(self, depth_m=None, yaw_deg=None):
        """Waypoint rows ``[[t_s, value], ...]`` per axis, t from now (minimum-jerk segments)."""
        return self._call("POST", "/trajectory", json=_body(TrajectoryIn(depth_m=depth_m, yaw_deg=yaw_deg)))

    def cancel_trajectory(self):
        return self._call("DELETE", "/trajectory")

    def gains(self):
        """``{"depth": GainsIn, "yaw": GainsIn}``."""
        return self._call("GET", "/gains", parse=_gain_set)

    def set_gains(self, axis: str, gains: GainsIn | dict | None = None, **fields):
        """One axis's gains: a :class:`GainsIn`, a dict, or the fields as keywords."""
        g = gains if isinstance(gains, GainsIn) else GainsIn.model_validate({**(gains or {}), **fields})
        return self._call("PUT", f"/gains/{axis}", json=g.model_dump(mode="json"), parse=_gain_set)

    def presets(self):
        return self._call("GET", "/gains/presets")

    def apply_preset(self, name: str):
        return self._call("POST", "/gains/preset", json=_body(PresetIn(name=name)), parse=_gain_set)

    def disturbance(self):
        return self._call("GET", "/sim/disturbance")

    def set_disturbance(self, buoyancy_n: float = 0.0, damping_scale: dict | None = None,
                        current_mps=(0.0, 0.0, 0.0)):
        """The simulator's environment (409 on hardware)."""
        body = DisturbanceIn(buoyancy_n=buoyancy_n, damping_scale=damping_scale or {}, current_mps=list(current_mps))
        return self._call("POST", "/sim/disturbance", json=_body(body))

    # --- identification and the nominal model -------------------------------------------------
    def start_identification(self, axes=("heave", "yaw"), *, depth_m: float | None = None,
                             yaw_deg: float | None = None, depth_amplitude_m: float = 0.2,
                             yaw_amplitude_deg: float = 30.0, duration_s: float = 180.0, seed: int = 0):
        """Fly the identification manoeuvre around a working depth and heading (None: where the
        vehicle is); its plan and the trajectory it flies."""
        body = IdentificationIn(axes=list(axes), depth_m=depth_m, yaw_deg=yaw_deg,
                                depth_amplitude_m=depth_amplitude_m, yaw_amplitude_deg=yaw_amplitude_deg,
                                duration_s=duration_s, seed=seed)
        return self._call("POST", "/identification", json=_body(body))

    def identify_recording(self, rid: str, axes=None, *, timeout: float = IDENTIFY_TIMEOUT_S):
        """The identification report of a recorded dive (the model with its intervals).
        ``timeout``: the station fits the whole dive before it answers (seconds of least squares
        on a long dive, more on a busy machine), so this call waits longer than the others."""
        params = {"axes": ",".join(axes)} if axes else None
        return self._call("POST", f"/recordings/{rid}/identify", params=params, timeout=timeout)

    def model(self):
        """The nominal model in use: per axis and parameter, the file's value and the one used."""
        return self._call("GET", "/model")

    def set_model(self, overlay: dict):
        """Use an identified overlay (``identify_recording(...)["overlay"]``) as the nominal model."""
        return self._call("PUT", "/model", json=_body(ModelIn(overlay=overlay)))

    def reset_model(self):
        """Back to the vehicle file's model."""
        return self._call("DELETE", "/model")

    # --- guided tuning (the paper's Case 2 procedure on the live vehicle) ---------------------
    def start_guided(self, axis: str, **config):
        """Start the assistant on ``axis`` (setpoint, step, d_p, d_d, b_p_start, b_p_max, mu_d,
        observe_s, threshold: each defaulted by the station when left out)."""
        return self._call("POST", "/tuning/guided", json=_body(GuidedIn(axis=axis, **config)))

    def guided(self):
        """The session: state, experiments done, the next proposal."""
        return self._call("GET", "/tuning/guided")

    def guided_action(self, action: str, value: float | None = None):
        """accept (the proposal, or ``value`` for the gain it varies), undo, abort, finish."""
        return self._call("POST", "/tuning/guided/action", json=_body(GuidedActionIn(action=action, value=value)))

    # --- recordings and replay ---------------------------------------------------------------
    def recordings(self):
        """The dives, newest first."""
        return self._call("GET", "/recordings")

    def recording(self, rid: str):
        """One dive: metadata, summary (RMSE, INT, missions flown), channels."""
        return self._call("GET", f"/recordings/{rid}")

    def recording_csv(self, rid: str):
        """The dive's telemetry as CSV text."""
        return self._call("GET", f"/recordings/{rid}/csv", text=True)

    def recording_rows(self, rid: str):
        """The dive's telemetry as rows keyed by field name (parsed from the CSV)."""
        return self._call("GET", f"/recordings/{rid}/csv", text=True, parse=csv_rows)

    def recording_profile(self, rid: str, points: int = 200):
        return self._call("GET", f"/recordings/{rid}/profile", params={"points": points})

    def delete_recording(self, rid: str):
        return self._call("DELETE", f"/recordings/{rid}")

    def replay(self):
        return self._call("GET", "/replay")

    def start_replay(self, recording: str):
        return self._call("POST", "/replay", json=_body(ReplayIn(recording=recording)))

    def replay_control(self, action: str, *, time_s: float | None = None, n: int | None = None,
                       speed: float | None = None):
        """play, pause, seek (time_s), step (n), speed (speed)."""
        body = ReplayControlIn(action=action, time_s=time_s, n=n, speed=speed)
        return self._call("POST", "/replay/control", json=_body(body))

    def stop_replay(self):
        return self._call("DELETE", "/replay")

    # --- missions ----------------------------------------------------------------------------
    def mission_schema(self):
        return self._call("GET", "/missions/schema")

    def check_mission(self, mission):
        """Validate against this station without starting it (raises Refused naming step and field)."""
        return self._call("POST", "/missions/check", **mission_upload(mission))

    def start_mission(self, mission):
        """Upload and start a mission (a Mission, a dict, or a YAML/JSON file path); its state."""
        return self._call("POST", "/missions", **mission_upload(mission))

    def missions(self):
        return self._call("GET", "/missions")

    def mission(self, mid: str = "current"):
        return self._call("GET", f"/missions/{mid}")

    def pause_mission(self, mid: str = "current"):
        return self._call("POST", f"/missions/{mid}/pause")

    def resume_mission(self, mid: str = "current"):
        return self._call("POST", f"/missions/{mid}/resume")

    def abort_mission(self, mid: str = "current"):
        return self._call("POST", f"/missions/{mid}/abort")
