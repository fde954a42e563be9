"""The mission file: a name and a list of steps, in YAML or JSON, checked whole before anything moves.

A mission is data, not code, so that the station can run it on its own (it survives the script
or the browser that uploaded it) and refuse it before the first step if any step is wrong. The
models below are the one definition of the format: the API validates uploads with them, serves
their JSON Schema (``GET /api/v1/missions/schema``), `gcs mission check` runs the same checks
offline, and the client sends them.

Checking has two layers. The types (pydantic) say which fields a step has; then every value is
given to the validator the station itself applies to the matching command, on a scratch
:class:`gcs.flight.core.StationCore` of the vehicle (depth within the maximum depth, headings and
trajectory rows as ``POST /api/v1/trajectory`` checks them, gains through
:class:`gcs.control.gains.AxisGains`, presets, the simulator's environment), so the limits are
never restated here. Each refusal names the step and the field (``steps[2].depth_m``), the
value and the allowed range, in the API's one 422 shape.

Two steps hand the vehicle to a procedure of the station for a while: ``identify`` flies the
identification manoeuvre (:mod:`gcs.identify.manoeuvre`; ``identify_stop`` ends one started
with ``wait: false``), and ``guided_tuning`` runs the paper's Case 2 assistant
(:mod:`gcs.tuning.guided`) on one axis, accepting each proposal as proposed.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from gcs.server.api.bodies import STRICT, DisturbanceIn, GainsIn, GuidedIn, IdentificationIn, PresetIn, TrajectoryIn
from gcs.server.api.json_limits import MAX_NUMBER_CHARS, JsonRefused, refuse_unusable
from gcs.server.api.json_limits import check as check_json
from gcs.shared.units import fmt_heading
from sim.errors import RangeError

#: What a step's timeout, or the end of the mission, does to the vehicle.
ACTIONS = ("hold", "surface", "disarm")
Action = Literal["hold", "surface", "disarm"]
MAX_STEPS = 1000
#: The longest time a step may name (a hold, a move, a timeout, a settling window), in vehicle
#: seconds: a day, the bound of a trajectory's times too. Finite and bounded, so the mission's
#: time left (a sum over its steps) is always a number an answer can carry.
MAX_STEP_S = 86_400.0


class _Step(BaseModel):
    model_config = STRICT

    label: str | None = Field(None, max_length=80, description="shown in the progress, e.g. 'descend'")
    timeout_s: float | None = Field(None, gt=0, le=MAX_STEP_S, description="vehicle seconds the step may take (pauses "
                                                            "not counted); then on_timeout ends the mission")
    on_timeout: Action = Field("hold", description="hold the present depth and heading, surface (the "
                                                   "failsafe's surfacing), or disarm")


class GotoStep(_Step):
    """Go to a depth and/or a heading: a set-point (done at once) or, with ``duration_s``, a
    minimum-jerk move from the present reference (done when the move ends)."""

    type: Literal["goto"]
    depth_m: float | None = Field(None, description="target depth, m")
    yaw_deg: float | None = Field(None, description="target heading, deg")
    duration_s: float | None = Field(None, gt=0, le=MAX_STEP_S, description="move time; omitted: a set-point")


class TrajectoryStep(_Step, TrajectoryIn):
    """Waypoint rows as ``POST /api/v1/trajectory`` takes them; done when the last row is reached."""

    type: Literal["trajectory"]


class HoldStep(_Step):
    """Keep the present references for a time."""

    type: Literal["hold"]
    duration_s: float = Field(gt=0, le=MAX_STEP_S, description="vehicle seconds")


class WaitSettledStep(_Step):
    """Wait until the depth and heading errors stay within their tolerances for ``for_s``."""

    type: Literal["wait_settled"]
    depth_tol_m: float | None = Field(0.02, gt=0, le=1000.0, description="|depth error| bound, m (null: not checked)")
    yaw_tol_deg: float | None = Field(2.0, gt=0, le=360.0, description="|heading error| bound, deg (null: not checked)")
    for_s: float = Field(2.0, ge=0, le=MAX_STEP_S, description="how long both must hold, vehicle seconds")


class GainsStep(_Step):
    """New gains for one axis or both (``PUT /api/v1/gains/{axis}``)."""

    type: Literal["gains"]
    depth: GainsIn | None = None
    yaw: GainsIn | None = None


class PresetStep(_Step, PresetIn):
    """A gain preset (``POST /api/v1/gains/preset``)."""

    type: Literal["preset"]


class DisturbanceStep(_Step, DisturbanceIn):
    """The simulator's environment (``POST /api/v1/sim/disturbance``); refused on hardware."""

    type: Literal["disturbance"]


class IdentifyStep(_Step, IdentificationIn):
    """The identification manoeuvre (``POST /api/v1/identification``). With ``wait`` (the
    default) the step lasts the manoeuvre; a pause stops it (a hold) and the resume flies it
    again from its start, since an excitation cut in two is not the one planned. Without
    ``wait`` the mission goes on while it flies: a later ``identify_stop`` (or any step that
    moves the references) ends it."""

    type: Literal["identify"]
    wait: bool = Field(True, description="the step lasts the manoeuvre (false: start it and go on)")


class IdentifyStopStep(_Step):
    """End the identification manoeuvre (or any move) where it is: the references stop there."""

    type: Literal["identify_stop"]


class GuidedTuningStep(_Step, GuidedIn):
    """The Case 2 assistant on one axis, every proposal accepted as proposed, until it proposes
    to keep its gains (done) or ``max_experiments`` have been run (then the gains of the last
    safe experiment are kept). ``keep: false`` puts back the gains in force before the step. A
    pause waits for the experiment in progress to end; an abort, a timeout or a pre-emption
    stops the session and puts back the gains in force before it."""

    type: Literal["guided_tuning"]
    keep: bool = Field(True, description="keep the tuned gains (false: restore those before the step)")
    max_experiments: int = Field(40, ge=1, le=200, description="experiments at most")


Step = Annotated[GotoStep | TrajectoryStep | HoldStep | WaitSettledStep | GainsStep | PresetStep
                 | DisturbanceStep | IdentifyStep | IdentifyStopStep | GuidedTuningStep,
                 Field(discriminator="type")]
STEP_TYPES = ("goto", "trajectory", "hold", "wait_settled", "gains", "preset", "disturbance", "identify",
              "identify_stop", "guided_tuning")


class Mission(BaseModel):
    """A mission file."""

    model_config = ConfigDict(**STRICT, title="l2rov mission")

    name: str = Field(min_length=1, max_length=80)
    description: str = Field("", max_length=2000)
    arm: bool = Field(False, description="arm the vehicle at the start (else it must already be armed)")
    finish: Action = Field("hold", description="what the vehicle does after the last step")
    steps: list[Step] = Field(min_length=1, max_length=MAX_STEPS)


def json_schema() -> dict:
    """The JSON Schema of a mission file (served by the API)."""
    return Mission.model_json_schema()


# --- reading ---------------------------------------------------------------------------------


class MissionInvalid(Exception):
    """Every problem of a mission file: ``problems`` in the API's 422 item shape."""

    def __init__(self, problems: list[dict]):
        self.problems = problems
        super().__init__("; ".join(p["msg"] for p in problems))


def _problem(field: str, value, msg: str) -> dict:
    from gcs.server.api.errors import problem

    return problem(field, value, msg)


@functools.cache
def _loader():
    """Safe YAML for mission files, built once: no aliases (a few bytes of anchors can expand to
    a structure far too large to check, and a mission file has no need of them) and number
    literals of at most :data:`gcs.server.api.json_limits.MAX_NUMBER_CHARS` characters, as in JSON
    bodies (PyYAML turns a 5,000-digit integer into a ValueError its callers do not expect)."""
    import yaml

    class Loader(yaml.SafeLoader):
        def compose_node(self, parent, index):
            if self.check_event(yaml.AliasEvent):
                raise yaml.composer.ComposerError(None, None, "aliases (*name) are not allowed in a mission file",
                                                  self.peek_event().start_mark)
            return super().compose_node(parent, index)

    def bounded(construct):
        def number(loader, node):
            text = loader.construct_scalar(node)
            if len(text) > MAX_NUMBER_CHARS:
                raise yaml.constructor.ConstructorError(
                    None, None, f"a number {len(text)} characters long ({text[:20]}...); at most "
                    f"{MAX_NUMBER_CHARS} are allowed", node.start_mark)
            return construct(loader, node)
        return number

    Loader.add_constructor("tag:yaml.org,2002:int", bounded(yaml.SafeLoader.construct_yaml_int))
    Loader.add_constructor("tag:yaml.org,2002:float", bounded(yaml.SafeLoader.construct_yaml_float))
    return Loader


def parse_text(text: str, filename: str = "") -> object:
    """A mission document from YAML or JSON text (JSON is YAML, but its errors read better).
    Whatever the syntax, a number that is not finite (YAML's ``.inf``, ``.nan``, ``1e400``; JSON's
    ``NaN``, ``Infinity``) or a string holding a lone surrogate is refused here, naming its field:
    no later check has to expect one, and no answer has to render one."""
    import yaml

    if filename.endswith(".json") or text.lstrip().startswith(("{", "[")):
        try:  # the limits of every JSON body (depth, number length), and its unusable values
            return check_json(text, "file", want_object=False)
        except JsonRefused as exc:
            if exc.field != "file":
                raise MissionInvalid([_problem(exc.field, exc.value, exc.msg)]) from None
            msg = f"not valid JSON: {exc.msg}" if exc.kind == "malformed" else exc.msg
            raise MissionInvalid([_problem("file", filename or None, msg)]) from None
    else:
        try:
            doc = yaml.load(text, Loader=_loader())  # a SafeLoader
        except RecursionError:
            raise MissionInvalid([_problem("file", filename or None, "nested too deep to be a mission")]) from None
        except yaml.YAMLError as exc:
            raise MissionInvalid([_problem("file", filename or None, f"not valid YAML: {exc}")]) from None
    try:
        refuse_unusable(doc, "mission")
    except JsonRefused as exc:
        raise MissionInvalid([_problem(exc.field, exc.value, exc.msg)]) from None
    return doc


def read_file(path: str | Path) -> object:
    p = Path(path)
    return parse_text(p.read_text(encoding="utf-8"), p.name)


def _where(loc: tuple, doc) -> tuple[str, str]:
    """(field, prefix) of a pydantic error location: ``steps[2].depth_m`` and 'step 3 (goto): '."""
    parts, prefix = [], ""
    loc = list(loc)
    if len(loc) >= 2 and loc[0] == "steps" and isinstance(loc[1], int):
        i = loc[1]
        kind = None
        if isinstance(doc, dict) and isinstance(doc.get("steps"), list) and i < len(doc["steps"]):
            s = doc["steps"][i]
            kind = s.get("type") if isinstance(s, dict) else None
        prefix = f"step {i + 1}" + (f" ({kind})" if isinstance(kind, str) else "") + ": "
        parts.append(f"steps[{i}]")
        loc = loc[2:]
        if loc and loc[0] in STEP_TYPES:  # the discriminated union's tag
            loc = loc[1:]
    for p in loc:
        if isinstance(p, int):
            parts[-1:] = [f"{parts[-1]}[{p}]"] if parts else [f"[{p}]"]
        else:
            parts.append(str(p))
    return ".".join(parts) or "mission", prefix


def _type_problems(exc: ValidationError, doc) -> list[dict]:
    out = []
    for e in exc.errors():
        field, prefix = _where(tuple(e.get("loc", ())), doc)
        value = e.get("input")
        if e.get("type") == "missing":
            value = None
        msg = e.get("msg", "invalid")
        if e.get("type") == "union_tag_invalid":
            msg = f"type must be one of {', '.join(STEP_TYPES)}"
        out.append(_problem(field, value, f"{prefix}{field}: {msg}"))
    return out


def parse(doc) -> Mission:
    """Types only; raises MissionInvalid naming each field."""
    try:
        return Mission.model_validate(doc)
    except ValidationError as exc:
        raise MissionInvalid(_type_problems(exc, doc)) from None


# --- the station's own limits ------------------------------------------------------------------


def step_duration(step) -> float | None:
    """Vehicle seconds a step takes by construction (None: until a condition holds)."""
    if isinstance(step, GotoStep):
        return step.duration_s or 0.0
    if isinstance(step, TrajectoryStep):
        return max((rows[-1][0] for rows in (step.depth_m, step.yaw_deg) if rows), default=0.0)
    if isinstance(step, HoldStep):
        return step.duration_s
    if isinstance(step, IdentifyStep):
        return step.duration_s if step.wait else 0.0
    if isinstance(step, (WaitSettledStep, GuidedTuningStep)):
        return None
    return 0.0


def goto_rows(step: GotoStep) -> dict:
    """A timed goto as trajectory rows: one minimum-jerk move from the present reference."""
    rows = {}
    if step.depth_m is not None:
        rows["depth_m"] = [[step.duration_s, step.depth_m]]
    if step.yaw_deg is not None:
        rows["yaw_deg"] = [[step.duration_s, step.yaw_deg]]
    return rows


def _check_step(core, step, *, simulated: bool) -> None:
    """Raise the RangeError the station would answer for this step's command."""
    from gcs.control.gains import AxisGains, preset
    from gcs.flight.commands import SetDisturbance

    if isinstance(step, GotoStep):
        if step.depth_m is None and step.yaw_deg is None:
            raise RangeError("depth_m", None, "a depth, a heading or both", "give depth_m, yaw_deg or both")
        if step.duration_s is None:
            core.set_setpoint(depth_m=step.depth_m, yaw_deg=step.yaw_deg)
        else:
            core.set_trajectory(**goto_rows(step))
    elif isinstance(step, TrajectoryStep):
        if step.depth_m is None and step.yaw_deg is None:
            raise RangeError("depth_m", None, "a depth, a heading or both", "give depth_m, yaw_deg or both")
        core.set_trajectory(depth_m=step.depth_m, yaw_deg=step.yaw_deg)
    elif isinstance(step, WaitSettledStep):
        if step.depth_tol_m is None and step.yaw_tol_deg is None:
            raise RangeError("depth_tol_m", None, "a tolerance on depth, heading or both",
                             "give depth_tol_m, yaw_tol_deg or both")
    elif isinstance(step, GainsStep):
        if step.depth is None and step.yaw is None:
            raise RangeError("depth", None, "gains for depth, yaw or both", "give depth, yaw or both")
        for axis in ("depth", "yaw"):
            g = getattr(step, axis)
            if g is not None:
                try:
                    AxisGains.from_json(g.model_dump())
                except RangeError as exc:
                    raise RangeError(f"{axis}.{exc.field}", exc.value, exc.allowed, str(exc)) from None
    elif isinstance(step, PresetStep):
        preset(step.name)
    elif isinstance(step, DisturbanceStep):
        if not simulated:
            raise RangeError("type", "disturbance", "the simulator",
                             "disturbances exist only on the simulator; this link is hardware")
        SetDisturbance(buoyancy_n=step.buoyancy_n, damping_scale=dict(step.damping_scale),
                       current_mps=tuple(step.current_mps)).environment()
    elif isinstance(step, IdentifyStep):
        _check_identify(core, step, simulated=simulated)
    elif isinstance(step, GuidedTuningStep):
        from gcs.tuning.guided_procedure import GuidedConfig

        given = step.model_dump(include=set(GuidedIn.model_fields) - {"axis", "setpoint"}, exclude_none=True)
        # without a set-point the session starts where the vehicle is: any legal one checks the rest
        GuidedConfig.defaults(step.axis, 0.0 if step.setpoint is None else step.setpoint,
                              **given).check(core.max_depth_m)
    length = step_duration(step)
    if step.timeout_s is not None and length is not None and step.timeout_s < length:
        raise RangeError("timeout_s", step.timeout_s, f"[{length:g}, inf) s",
                         f"timeout_s = {step.timeout_s:g} s is shorter than the step itself ({length:g} s)")


def _check_identify(core, step: IdentifyStep, *, simulated: bool) -> None:
    """The manoeuvre's plan as the station would draw it (its ranges, and its reach against
    the depth limit). Without a working depth it starts where the vehicle is: the depth is then
    only checked for a depth range that exists at all."""
    from gcs.identify import manoeuvre as mv
    from gcs.identify.command import axis_models, depth_limit

    limit = depth_limit(core.max_depth_m, simulated)
    heave, yaw = axis_models(core)
    depth = step.depth_m if step.depth_m is not None else (mv.SURFACE_MARGIN_M + limit) / 2.0
    try:
        mv.plan(axes=step.axes, depth_m=depth, yaw_deg=step.yaw_deg or 0.0,
                depth_amplitude_m=step.depth_amplitude_m, yaw_amplitude_deg=step.yaw_amplitude_deg,
                duration_s=step.duration_s, seed=step.seed, depth_limit_m=limit, heave=heave, yaw=yaw)
    except RangeError as exc:
        if step.depth_m is None and exc.field == "depth_m":
            raise RangeError("depth_amplitude_m", step.depth_amplitude_m, exc.allowed,
                             f"depth_amplitude_m = {step.depth_amplitude_m:g} m: no working depth "
                             f"within [{mv.SURFACE_MARGIN_M:g}, {limit:g}] m leaves room for it") from None
        raise


def validate(doc, *, vehicle=None, max_depth_m: float | None = None, simulated: bool = True,
             overlay: dict | None = None) -> Mission:
    """The whole mission checked: types, then every step against the station's own validators,
    on the nominal model the station flies (``overlay``: an identified one in use).
    Raises MissionInvalid listing every problem (all steps are checked, not only the first bad one)."""
    from gcs.flight.core import StationCore
    from sim.overlay import apply_overlay
    from sim.simulator import DEFAULT_FLOOR_M
    from sim.vehicle import load_vehicle

    mission = parse(doc)
    vehicle = vehicle or load_vehicle("l2rov")
    if overlay is not None:  # the station flies the vehicle with the overlay's parameters
        vehicle = apply_overlay(vehicle, overlay)
    problems = []
    for i, step in enumerate(mission.steps):
        core = StationCore(vehicle, max_depth_m=max_depth_m)  # a scratch core: nothing flies
        if simulated:  # the pool's floor, as the flight's own core has it
            core.floor_depth_m = DEFAULT_FLOOR_M
        try:
            _check_step(core, step, simulated=simulated)
        except RangeError as exc:
            field = f"steps[{i}].{exc.field}"
            problems.append(_problem(field, exc.value, f"step {i + 1} ({step.type}): {field}: {exc}"))
    if problems:
        raise MissionInvalid(problems)
    return mission


def describe_step(step) -> str:
    """One line for progress displays."""
    if step.label:
        return step.label
    if isinstance(step, GotoStep):
        what = " ".join(x for x in (f"{step.depth_m:g} m" if step.depth_m is not None else "",
                                    fmt_heading(step.yaw_deg) if step.yaw_deg is not None else "") if x)
        return f"go to {what}" + (f" in {step.duration_s:g} s" if step.duration_s else "")
    if isinstance(step, TrajectoryStep):
        return f"trajectory, {step_duration(step):g} s"
    if isinstance(step, HoldStep):
        return f"hold {step.duration_s:g} s"
    if isinstance(step, WaitSettledStep):
        tol = ", ".join(x for x in (f"±{step.depth_tol_m:g} m" if step.depth_tol_m else "",
                                    f"±{step.yaw_tol_deg:g}°" if step.yaw_tol_deg else "") if x)
        return f"wait settled ({tol}) for {step.for_s:g} s"
    if isinstance(step, GainsStep):
        return "gains: " + ", ".join(a for a in ("depth", "yaw") if getattr(step, a) is not None)
    if isinstance(step, PresetStep):
        return f"preset {step.name}"
    if isinstance(step, DisturbanceStep):
        return f"disturbance {step.buoyancy_n:g} N"
    if isinstance(step, IdentifyStep):
        return f"identification: {', '.join(step.axes)}, {step.duration_s:g} s" + ("" if step.wait else ", go on")
    if isinstance(step, IdentifyStopStep):
        return "stop the identification"
    if isinstance(step, GuidedTuningStep):
        where = "the present set-point" if step.setpoint is None else \
            (f"{step.setpoint:g} m" if step.axis == "depth" else fmt_heading(step.setpoint))
        return f"guided tuning of {step.axis} around {where}"
    return step.type
